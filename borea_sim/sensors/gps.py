"""GNSS receiver model (RTK fix): correlated + white position error, Doppler velocity, geodetic output,
latency.

Model, per ENU axis ``i`` of the antenna position (the antenna is assumed at the centre of mass):

``r_meas,i(t_v) = r_i(t_v) + g_i(t_v) + v_i(t_v)``

* ``g``: first-order Gauss–Markov error, correlation time ``T`` (multipath and residual
  atmospheric/ambiguity errors are slowly varying), stationary σ ``σ_g``;
* ``v``: white noise ``σ_v`` (carrier-phase tracking noise, mm level);
* ``σ_g² + σ_v² = σ²`` with the per-axis σ derived from the datasheet CEP:
  horizontal ``σ_h = CEP / √(2 ln 2)`` (CEP of a circular normal with per-axis σ is
  ``σ √(2 ln 2) ≈ 1.1774 σ``), vertical ``σ_v = ratio × σ_h``.

Velocity: every receiver also reports a Doppler (carrier-rate) velocity, far more accurate than its
position; per ENU axis ``v_meas,i(t_v) = v_i(t_v) + w_i`` with ``w`` white, per-axis σ derived from the
datasheet velocity accuracy as for the CEP (horizontal ``σ = acc / √(2 ln 2)``, vertical scaled by the
same ``vertical_to_horizontal``). Its noise has its own random stream (spawned from the receiver's), so
the position errors of a seed do not change with it.

The fix is valid at ``t_v`` (the sample's ``stamp_ns``, the receiver's time of validity) and is
handed over ``latency_s`` later by :class:`borea_sim.sensors.suite.SensorSuite`. Output is WGS-84
latitude/longitude/ellipsoidal height of the measured position about the home point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_sim.config import spec
from borea_sim.maths.arrays import Vec
from borea_sim.maths.geodesy import Home, ecef_to_geodetic, local_tangent_plane
from borea_sim.maths.stochastic import gauss_markov_phi, gauss_markov_series
from borea_sim.signals import GpsSample, GpsVelocitySample, Truth

__all__ = ["CEP_PER_SIGMA", "Gps", "GpsErrorProcess", "GpsParams"]


#: CEP (50 % radius) of a circular bivariate normal over its per-axis σ: √(2 ln 2).
CEP_PER_SIGMA = math.sqrt(2.0 * math.log(2.0))

#: Fixes pre-generated per block (1024 fixes = 102 s at 10 Hz).
BLOCK_FIXES = 1024


@dataclass(frozen=True)
class GpsParams:
    """GNSS parameters, SI units; see ``config/sensors.yaml`` (section ``gps``) for sources.

    ``horizontal_cep_m + horizontal_cep_ppm·1e-6·baseline_m`` is the datasheet CEP;
    ``vertical_to_horizontal`` scales σ for the Up axis; ``white_std_m`` is the horizontal white
    part (the vertical white part is scaled by the same ratio).
    """

    part: str
    rate_hz: float = spec(gt=0.0)
    latency_s: float = spec(ge=0.0, lt=1.0)
    horizontal_cep_m: float = spec(ge=0.0)
    horizontal_cep_ppm: float = spec(ge=0.0)
    baseline_m: float = spec(ge=0.0)
    vertical_to_horizontal: float = spec(gt=0.0)
    white_std_m: float = spec(ge=0.0)
    correlation_time_s: float = spec(gt=0.0)
    status: int = spec(ge=-1, le=2)
    #: datasheet velocity accuracy (horizontal, 50 % like the CEP), m/s
    velocity_accuracy_m_s: float = spec(ge=0.0)

    def __post_init__(self) -> None:
        if self.white_std_m > self.horizontal_std_m:
            raise ValueError(f"white_std_m {self.white_std_m} exceeds the total horizontal σ "
                             f"{self.horizontal_std_m:.6g} m")

    @property
    def horizontal_std_m(self) -> float:
        """Total 1-σ error per horizontal axis (East or North), m."""
        cep = self.horizontal_cep_m + self.horizontal_cep_ppm * 1e-6 * self.baseline_m
        return cep / CEP_PER_SIGMA

    @property
    def vertical_std_m(self) -> float:
        """Total 1-σ error of the Up axis, m."""
        return self.vertical_to_horizontal * self.horizontal_std_m

    @property
    def correlated_std_enu_m(self) -> Vec:
        """Stationary σ of the Gauss–Markov part per ENU axis."""
        h = math.sqrt(self.horizontal_std_m**2 - self.white_std_m**2)
        return np.array([h, h, self.vertical_to_horizontal * h])

    @property
    def white_std_enu_m(self) -> Vec:
        """σ of the white part per ENU axis."""
        w = self.white_std_m
        return np.array([w, w, self.vertical_to_horizontal * w])

    @property
    def velocity_std_m_s(self) -> tuple[float, float]:
        """1-σ per-axis error of the Doppler velocity, (horizontal, vertical), m/s."""
        h = self.velocity_accuracy_m_s / CEP_PER_SIGMA
        return h, self.vertical_to_horizontal * h

    def covariance_enu(self) -> Vec:
        """3×3 ENU position covariance of one fix (m²), diag(σ_h², σ_h², σ_v²)."""
        return np.diag([self.horizontal_std_m**2, self.horizontal_std_m**2, self.vertical_std_m**2])


class GpsErrorProcess:
    """ENU position error of successive fixes (GM + white), generated in blocks.

    ``rng`` draws the stationary GM initial state (3) then, per ``draw(n)``, GM drive (n×3) and
    white (n×3).
    """

    def __init__(self, params: GpsParams, rng: np.random.Generator) -> None:
        self._rng = rng
        self._gm_std = params.correlated_std_enu_m
        self._white_std = params.white_std_enu_m
        self._phi = gauss_markov_phi(params.correlation_time_s, 1.0 / params.rate_hz)
        self._gm = rng.standard_normal(3) * self._gm_std

    def draw(self, n: int) -> Vec:
        """The next ``n`` ENU errors, shape (n, 3), m."""
        w_gm = self._rng.standard_normal((n, 3))
        white = self._rng.standard_normal((n, 3))
        gm, self._gm = gauss_markov_series(w_gm, self._gm, self._phi, self._gm_std)
        return gm + white * self._white_std


class Gps:
    """GNSS receiver of :class:`GpsParams`; :meth:`measure` gives the fix valid at ``truth``.

    Parameters
    ----------
    params : GpsParams
    rng : numpy.random.Generator
        This sensor's own stream (see :class:`GpsErrorProcess`).
    home : (lat_deg, lon_deg, alt_m)
        Geodetic position of the origin O of L (``config/site.yaml``).
    ideal : bool
        Exact truth position (the reported σ stay the nominal ones).
    """

    def __init__(self, params: GpsParams, rng: np.random.Generator, home: Home,
                 ideal: bool = False) -> None:
        self.params = params
        self.ideal = ideal
        self.errors = GpsErrorProcess(params, rng)
        self._ltp = local_tangent_plane(tuple(float(v) for v in home))
        self._block = np.empty((0, 3))
        self._k = 0
        self._h_std = params.horizontal_std_m
        self._v_std = params.vertical_std_m
        self._vel_std = params.velocity_std_m_s
        self._vel_rng = rng.spawn(1)[0]  # its own stream: the position errors stay those of the seed
        self._vel_block = np.empty((0, 3))
        self._vk = 0

    @property
    def latency_ns(self) -> int:
        """Delay from the time of validity to delivery (0 when ideal)."""
        return 0 if self.ideal else round(self.params.latency_s * 1e9)

    def measure(self, truth: Truth) -> GpsSample:
        """The fix valid at ``truth.stamp_ns``."""
        e, n, u = truth.position_L.tolist()
        if not self.ideal:
            k = self._k
            if k >= self._block.shape[0]:
                self._block = self.errors.draw(BLOCK_FIXES)
                k = 0
            self._k = k + 1
            de, dn, du = self._block[k].tolist()
            e += de
            n += dn
            u += du
        lat, lon, alt = ecef_to_geodetic(*self._ltp.enu_to_ecef(e, n, u))
        return GpsSample(truth.stamp_ns, lat, lon, alt, self.params.status, self._h_std, self._v_std)

    def measure_velocity(self, truth: Truth) -> GpsVelocitySample:
        """The Doppler velocity valid at ``truth.stamp_ns`` (ENU, white error of ``velocity_std_m_s``)."""
        ve, vn, vu = truth.velocity_L.tolist()
        sh, sv = self._vel_std
        if not self.ideal:
            k = self._vk
            if k >= self._vel_block.shape[0]:
                self._vel_block = self._vel_rng.standard_normal((BLOCK_FIXES, 3))
                k = 0
            self._vk = k + 1
            we, wn, wu = self._vel_block[k].tolist()
            ve += sh * we
            vn += sh * wn
            vu += sv * wu
        return GpsVelocitySample(truth.stamp_ns, (ve, vn, vu), sh, sv)
