"""Exact WGS-84 geodetic ↔ ECEF ↔ local ENU conversions about a home point.

Conventions: latitude/longitude in degrees, altitude ``h`` in metres above the WGS-84 ellipsoid
(what sensor_msgs/NavSatFix and a GNSS receiver report). The local frame L is ENU with its origin
at the home point (REP-105 ``map``/``odom`` style), which is the landing point O of the paper.

* geodetic → ECEF: closed form (NIMA TR8350.2, eq. 4-14).
* ECEF → geodetic: Heikkinen's exact closed form (Heikkinen 1982, as given by Zhu, IEEE TAES
  30(3), 1994), refined by one Newton step on the latitude so the round trip is at the 1e-9 m level.
* ECEF → ENU: the rotation ``R_EN`` of the local tangent plane at the home point.

The ellipsoid constants below are the *defining* constants of WGS-84 (NIMA TR8350.2, Table 3.1),
not tunable parameters, so they live here rather than in a YAML file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "WGS84_A_M",
    "WGS84_F",
    "LocalTangentPlane",
    "ecef_to_geodetic",
    "enu_to_geodetic",
    "geodetic_to_ecef",
    "geodetic_to_enu",
    "local_tangent_plane",
]

#: WGS-84 semi-major axis a (m) and flattening f (NIMA TR8350.2, Table 3.1).
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
_B = WGS84_A_M * (1.0 - WGS84_F)          # semi-minor axis
_E2 = WGS84_F * (2.0 - WGS84_F)           # first eccentricity squared
_EP2 = _E2 / (1.0 - _E2)                  # second eccentricity squared

Home = tuple[float, float, float]


def _check_latlon(lat_deg: float, lon_deg: float) -> None:
    if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
        raise ValueError(f"latitude must be in [-90, 90] deg, got {lat_deg!r}")
    if not math.isfinite(lon_deg):
        raise ValueError(f"longitude must be finite, got {lon_deg!r}")


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
    """ECEF coordinates (m) of a WGS-84 geodetic point."""
    _check_latlon(lat_deg, lon_deg)
    lat = math.radians(lat_deg)
    lon = math.radians(lon_deg)
    sl, cl = math.sin(lat), math.cos(lat)
    n = WGS84_A_M / math.sqrt(1.0 - _E2 * sl * sl)
    r = (n + alt_m) * cl
    return r * math.cos(lon), r * math.sin(lon), (n * (1.0 - _E2) + alt_m) * sl


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """WGS-84 geodetic ``(lat_deg, lon_deg, alt_m)`` of an ECEF point (exact, closed form).

    Raises
    ------
    ValueError
        For points within 50 km of the Earth's centre, where the closed form is ill-conditioned
        (irrelevant for a vehicle near the surface).
    """
    p = math.hypot(x, y)
    if math.hypot(p, z) < 5.0e4:
        raise ValueError("ECEF point too close to the Earth's centre for geodetic conversion")
    a = WGS84_A_M
    lon = math.atan2(y, x)
    if p < 1e-9:  # on the polar axis
        lat = math.copysign(math.pi / 2.0, z)
        return math.degrees(lat), math.degrees(lon), abs(z) - _B
    # Heikkinen (1982).
    zz = z * z
    f_ = 54.0 * _B * _B * zz
    g = p * p + (1.0 - _E2) * zz - _E2 * (a * a - _B * _B)
    c = _E2 * _E2 * f_ * p * p / (g * g * g)
    s = (1.0 + c + math.sqrt(c * c + 2.0 * c)) ** (1.0 / 3.0)
    k = s + 1.0 / s + 1.0
    pp = f_ / (3.0 * k * k * g * g)
    q = math.sqrt(1.0 + 2.0 * _E2 * _E2 * pp)
    r0 = (-(pp * _E2 * p) / (1.0 + q)
          + math.sqrt(max(0.0, 0.5 * a * a * (1.0 + 1.0 / q)
                          - pp * (1.0 - _E2) * zz / (q * (1.0 + q)) - 0.5 * pp * p * p)))
    t = p - _E2 * r0
    v = math.sqrt(t * t + (1.0 - _E2) * zz)
    z0 = _B * _B * z / (a * v)
    lat = math.atan2(z + _EP2 * z0, p)
    # One Newton step on lat for the residual of  p·sin(lat) − z·cos(lat) = e²N sin(lat)cos(lat).
    sl, cl = math.sin(lat), math.cos(lat)
    w = math.sqrt(1.0 - _E2 * sl * sl)
    n = a / w
    fval = p * sl - z * cl - _E2 * n * sl * cl
    dn = a * _E2 * sl * cl / (w * w * w)
    dfval = p * cl + z * sl - _E2 * (dn * sl * cl + n * (cl * cl - sl * sl))
    lat -= fval / dfval
    sl, cl = math.sin(lat), math.cos(lat)
    n = a / math.sqrt(1.0 - _E2 * sl * sl)
    # Height: the better-conditioned of the two projections.
    h = p / cl - n if abs(cl) > abs(sl) else z / sl - n * (1.0 - _E2)
    return math.degrees(lat), math.degrees(lon), h


@dataclass(frozen=True, slots=True)
class LocalTangentPlane:
    """The ENU frame at a home point: ``enu = R_EN (ecef − ecef0)``."""

    home: Home
    ecef0: tuple[float, float, float]
    R_EN: tuple[tuple[float, float, float], ...]

    def ecef_to_enu(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        dx, dy, dz = x - self.ecef0[0], y - self.ecef0[1], z - self.ecef0[2]
        (e0, e1, e2), (n0, n1, n2), (u0, u1, u2) = self.R_EN
        return (e0 * dx + e1 * dy + e2 * dz, n0 * dx + n1 * dy + n2 * dz, u0 * dx + u1 * dy + u2 * dz)

    def enu_to_ecef(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        (e0, e1, e2), (n0, n1, n2), (u0, u1, u2) = self.R_EN
        x0, y0, z0 = self.ecef0
        return (x0 + e0 * e + n0 * n + u0 * u, y0 + e1 * e + n1 * n + u1 * u, z0 + e2 * e + n2 * n + u2 * u)


@lru_cache(maxsize=16)
def local_tangent_plane(home: Home) -> LocalTangentPlane:
    """The (cached) ENU frame at ``home = (lat_deg, lon_deg, alt_m)``."""
    lat_deg, lon_deg, alt_m = (float(v) for v in home)
    ecef0 = geodetic_to_ecef(lat_deg, lon_deg, alt_m)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    R = ((-so, co, 0.0), (-sl * co, -sl * so, cl), (cl * co, cl * so, sl))
    return LocalTangentPlane((lat_deg, lon_deg, alt_m), ecef0, R)


def _home(home: Home) -> LocalTangentPlane:
    if len(home) != 3:
        raise ValueError(f"home must be (lat_deg, lon_deg, alt_m), got {home!r}")
    return local_tangent_plane(tuple(float(v) for v in home))


def geodetic_to_enu(lat_deg: float, lon_deg: float, alt_m: float, home: Home) -> NDArray[np.float64]:
    """ENU position (m) about ``home`` of a WGS-84 geodetic point.

    Parameters
    ----------
    lat_deg, lon_deg, alt_m : the point (degrees, degrees, metres above the ellipsoid).
    home : (lat_deg, lon_deg, alt_m) of the ENU origin.

    Returns
    -------
    (3,) array ``[east, north, up]`` in metres.

    Raises
    ------
    ValueError
        Latitude outside [-90, 90] or non-finite input.
    """
    ltp = _home(home)
    return np.array(ltp.ecef_to_enu(*geodetic_to_ecef(lat_deg, lon_deg, alt_m)))


def enu_to_geodetic(enu: NDArray[np.float64], home: Home) -> tuple[float, float, float]:
    """WGS-84 geodetic ``(lat_deg, lon_deg, alt_m)`` of an ENU position about ``home``.

    Raises
    ------
    ValueError
        ``enu`` not 3 finite numbers.
    """
    e, n, u = (float(v) for v in enu)
    if not (math.isfinite(e) and math.isfinite(n) and math.isfinite(u)):
        raise ValueError(f"enu must be finite, got {enu!r}")
    return ecef_to_geodetic(*_home(home).enu_to_ecef(e, n, u))
