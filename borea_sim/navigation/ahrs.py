"""Attitude filter: gyro integration with accelerometer and magnetometer corrections.

This is the sensor-fusion layer that feeds the attitude predictor (25) with an angle measurement (the
paper leaves fusion open; see ``docs/gnc.md``). It is a complementary filter on SO(3) (Mahony, Hamel &
Pflimlin, IEEE TAC 2008) with two specifics:

* the accelerometer of a multirotor measures thrust, not gravity, in flight (Martin & Salaün 2010): the
  gravity direction is recovered as ``f_B − R̂ᵀ a_L`` with ``a_L`` the translational acceleration the
  position predictors (24)/(26) estimate from GNSS (command plus estimated disturbance), so the
  correction is valid in manoeuvres and not only in hover;
* with GNSS velocity (the INS-style, velocity-aided correction; docs/gnc.md "Velocity-aided attitude")
  the navigation compares the specific force integrated in L with the GNSS velocity change over the
  same interval and hands the filter the resulting tilt error in L (:func:`ahrs_set_aided`); that
  correction holds in manoeuvres, sustained acceleration and downwind runs. Without a fresh one the
  correction falls back to the hover gate: near-hover only (estimated horizontal acceleration below a
  threshold: "when hovering the attitude is obtained using lateral accelerometers", section 5.1),
  the gyros alone in manoeuvres;
* the magnetometer (lower rate, multi-rate) corrects heading only: its error is projected on the
  local vertical so that magnetic disturbances never tilt the estimate; its heading bias (hard-iron
  residual seen at the flown attitude) is learned from GNSS in manoeuvres by the navigation
  (:func:`ahrs_set_mag_bias`) and taken off every heading error, so a tilted hover in wind does not
  lean the estimate by tilt × heading error.

A gyro-bias integral state removes slow gyro bias. Gains are rad/s (inverse time constants) from
``config/gnc.yaml``.

The filter's state and gains live in one flat ``float64`` array (layout :data:`AHRS`), worked on by the numba
kernels :func:`ahrs_correct`, :func:`ahrs_propagate` and :func:`ahrs_euler`, which the navigation kernel
(:mod:`borea_sim.navigation.fusion`) calls directly; :class:`Ahrs` is the Python view of one such array.
The kernels use the same operations in the same order as the scalar Python they replace (logs are
byte-identical; ``tests/test_nav_kernels.py``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import hypot
from borea_sim.config import spec
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.navigation.initialisation import initial_attitude, mag_reference_heading

__all__ = ["AHRS", "Ahrs", "AhrsParams", "ahrs_correct", "ahrs_euler", "ahrs_propagate", "ahrs_set_aided",
           "ahrs_set_mag_bias"]


@dataclass(frozen=True)
class AhrsParams:
    """Complementary-filter gains (see config/gnc.yaml)."""

    accel_gain_rad_s: float = spec(ge=0.0)
    mag_gain_rad_s: float = spec(ge=0.0)
    bias_gain_rad_s2: float = spec(ge=0.0)
    accel_reject_m_s2: float = spec(gt=0.0)  # skip accelerometer correction when | |f−a| − g | exceeds this
    accel_gate_m_s2: float = spec(gt=0.0)    # ... or when the estimated horizontal acceleration exceeds this
    rest_bias_gain_rad_s: float = spec(ge=0.0)   # gyro-bias learning rate at rest on the ground
    rest_gyro_max_rad_s: float = spec(gt=0.0)    # a reading above this is motion, not bias


# layout of the state array: quaternion (w, x, y, z) body → L, gyro bias, correction rate, rotation error,
# then the gains and constants (written from ``params``, ``g`` and the heading reference) and the
# initialised flag, then the velocity-aided tilt error (L) and how many more corrections it serves, then
# the magnetometer's heading bias estimate and its last raw heading error (GNSS-aided heading)
AHRS = Layout("AhrsState", q=4, b=3, c=3, e=3, k_a=1, k_m=1, k_b=1, reject=1, gate=1, k_rest=1, rest=1, g=1,
              mag_ref=1, init=1, aid=3, aid_n=1, mag_bias=1, mag_err=1)


def _floats3(v: Vec | tuple[float, float, float]) -> tuple[float, float, float] | list[float]:
    """The three components of a vector as Python floats (cheap for arrays and tuples)."""
    if type(v) is np.ndarray:
        return v.tolist()  # type: ignore[no-any-return]
    a, b, c = v
    return float(a), float(b), float(c)


@njit
def _rot(q: tuple[float, float, float, float]) -> tuple[tuple[float, float, float], ...]:
    """Rotation matrix (body → L) of a unit quaternion ``(w, x, y, z)``, as nested tuples."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


@njit
def _wrap(a: float) -> float:
    """``a`` wrapped to ``[−π, π)`` (Python's float ``%``, which numba implements as CPython does)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit
def ahrs_correct(x: NDArray[np.float64], bx: float, by: float, bz: float, lx: float, ly: float, lz: float,
                 has_mag: bool, mx: float, my: float, mz: float) -> None:
    """Correction rate ``k_a e_acc + k_m e_mag`` and rotation error ``e_acc + e_mag`` (:meth:`Ahrs.correct`).

    ``(bx, by, bz)`` mean specific force (B), ``(lx, ly, lz)`` estimated translational acceleration (L),
    ``(mx, my, mz)`` the magnetometer sample (used if ``has_mag``). While a velocity-aided tilt error is
    fresh (:func:`ahrs_set_aided`) it is the accelerometer correction, turned into B; otherwise the
    correction is gated to near-hover: ``hypot(lx, ly)`` below the gate
    (:func:`borea_sim._compiled.pymath.hypot`, CPython's ``math.hypot`` bit for bit).
    """
    hover = hypot(lx, ly) < x[AHRS.gate]
    R = _rot((x[AHRS.q], x[AHRS.q + 1], x[AHRS.q + 2], x[AHRS.q + 3]))
    aided = x[AHRS.aid_n] > 0.0
    # gravity ("up") direction measured in B: f_B - R^T a_L
    fx = bx - (R[0][0] * lx + R[1][0] * ly + R[2][0] * lz)
    fy = by - (R[0][1] * lx + R[1][1] * ly + R[2][1] * lz)
    fz = bz - (R[0][2] * lx + R[1][2] * ly + R[2][2] * lz)
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    cx = cy = cz = 0.0   # correction rate k_a e_acc + k_m e_mag (rad/s)
    ex = ey = ez = 0.0   # rotation error e_acc + e_mag (dimensionless), drives the bias integral
    if aided:
        x[AHRS.aid_n] -= 1.0
        # the tilt error e_L of the velocity comparison, in B: R^T e_L
        e0, e1, e2 = x[AHRS.aid], x[AHRS.aid + 1], x[AHRS.aid + 2]
        ax_ = R[0][0] * e0 + R[1][0] * e1 + R[2][0] * e2
        ay_ = R[0][1] * e0 + R[1][1] * e1 + R[2][1] * e2
        az_ = R[0][2] * e0 + R[1][2] * e1 + R[2][2] * e2
        k = x[AHRS.k_a]
        cx, cy, cz = k * ax_, k * ay_, k * az_
        ex, ey, ez = ax_, ay_, az_
    elif hover and n > 0.0 and abs(n - x[AHRS.g]) < x[AHRS.reject]:
        mx_, my_, mz_ = fx / n, fy / n, fz / n
        ux, uy, uz = R[2][0], R[2][1], R[2][2]  # predicted up in B = R^T e3
        # measured × predicted: the rotation that turns the estimate toward the measurement
        ax_ = my_ * uz - mz_ * uy
        ay_ = mz_ * ux - mx_ * uz
        az_ = mx_ * uy - my_ * ux
        k = x[AHRS.k_a]
        cx, cy, cz = k * ax_, k * ay_, k * az_
        ex, ey, ez = ax_, ay_, az_
    if has_mag and x[AHRS.k_m] > 0.0:
        east = R[0][0] * mx + R[0][1] * my + R[0][2] * mz
        north = R[1][0] * mx + R[1][1] * my + R[1][2] * mz
        raw = _wrap(x[AHRS.mag_ref] - math.atan2(north, east))
        x[AHRS.mag_err] = raw
        # minus the magnetometer's own heading bias, learned from GNSS (ahrs_set_mag_bias)
        err = _wrap(raw - x[AHRS.mag_bias])
        # heading correction about the local vertical (R^T e3 in B): never tilts the estimate
        k = x[AHRS.k_m] * err
        cx += k * R[2][0]
        cy += k * R[2][1]
        cz += k * R[2][2]
        ex += err * R[2][0]
        ey += err * R[2][1]
        ez += err * R[2][2]
    x[AHRS.c] = cx
    x[AHRS.c + 1] = cy
    x[AHRS.c + 2] = cz
    x[AHRS.e] = ex
    x[AHRS.e + 1] = ey
    x[AHRS.e + 2] = ez


@njit
def ahrs_set_aided(x: NDArray[np.float64], ex: float, ey: float, ez: float, corrections: float) -> None:
    """The velocity-aided tilt error ``(ex, ey, ez)`` (L, rad: the rotation that turns the estimate toward
    the measurement) for the next ``corrections`` calls of :func:`ahrs_correct`."""
    x[AHRS.aid] = ex
    x[AHRS.aid + 1] = ey
    x[AHRS.aid + 2] = ez
    x[AHRS.aid_n] = corrections


@njit
def ahrs_set_mag_bias(x: NDArray[np.float64], bias_rad: float) -> None:
    """The magnetometer's heading bias (rad: how far its heading leads the truth), subtracted from every
    magnetometer heading error of :func:`ahrs_correct` (docs/gnc.md "GNSS-aided heading")."""
    x[AHRS.mag_bias] = bias_rad


@njit
def ahrs_propagate(x: NDArray[np.float64], g: NDArray[np.float64], off: int, stride: int,
                   dts: NDArray[np.float64], n: int, at_rest: bool
                   ) -> tuple[float, float, float, float, float, float]:
    """Integrate ``n`` gyro samples ``g[off + stride k : off + stride k + 3]`` over ``dts[k]`` in turn
    (:meth:`Ahrs.propagate_samples`); returns the sum of the bias-corrected rates (added in sample order
    from 0.0) and the last sample's rate."""
    cx, cy, cz = x[AHRS.c], x[AHRS.c + 1], x[AHRS.c + 2]
    ex, ey, ez = x[AHRS.e], x[AHRS.e + 1], x[AHRS.e + 2]
    b0, b1, b2 = x[AHRS.b], x[AHRS.b + 1], x[AHRS.b + 2]
    rest_max2 = x[AHRS.rest] * x[AHRS.rest]
    kb = x[AHRS.k_b]
    k_rest = x[AHRS.k_rest]
    w, qx, qy, qz = x[AHRS.q], x[AHRS.q + 1], x[AHRS.q + 2], x[AHRS.q + 3]
    sx = sy = sz = 0.0
    wx = wy = wz = 0.0
    for i in range(n):
        j = off + stride * i
        gx, gy, gz = g[j], g[j + 1], g[j + 2]
        dt_s = dts[i]
        if at_rest and gx * gx + gy * gy + gz * gz < rest_max2:
            k = k_rest * dt_s
            if not k < 1.0:  # Python's min(1.0, k)
                k = 1.0
            b0 = b0 + k * (gx - b0)
            b1 = b1 + k * (gy - b1)
            b2 = b2 + k * (gz - b2)
        else:
            # bias integral driven by the rotation error (Mahony's k_I term)
            b0 = b0 - kb * ex * dt_s
            b1 = b1 - kb * ey * dt_s
            b2 = b2 - kb * ez * dt_s
        wx = gx - b0
        wy = gy - b1
        wz = gz - b2
        ox, oy, oz = wx + cx, wy + cy, wz + cz
        ang = math.sqrt(ox * ox + oy * oy + oz * oz) * dt_s
        if ang > 0.0:
            sn = math.sin(0.5 * ang) / (ang / dt_s)
            a0, a1, a2, a3 = math.cos(0.5 * ang), ox * sn, oy * sn, oz * sn
            q0 = w * a0 - qx * a1 - qy * a2 - qz * a3
            q1 = w * a1 + qx * a0 + qy * a3 - qz * a2
            q2 = w * a2 - qx * a3 + qy * a0 + qz * a1
            q3 = w * a3 + qx * a2 - qy * a1 + qz * a0
            nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
            w, qx, qy, qz = q0 / nq, q1 / nq, q2 / nq, q3 / nq
        sx += wx
        sy += wy
        sz += wz
    x[AHRS.q] = w
    x[AHRS.q + 1] = qx
    x[AHRS.q + 2] = qy
    x[AHRS.q + 3] = qz
    x[AHRS.b] = b0
    x[AHRS.b + 1] = b1
    x[AHRS.b + 2] = b2
    return sx, sy, sz, wx, wy, wz


@njit
def ahrs_euler(x: NDArray[np.float64]) -> tuple[float, float, float]:
    """``(phi, theta, psi)`` (eq. 1) of the estimate, from the five entries of ``_rot`` that are needed."""
    w, qx, qy, qz = x[AHRS.q], x[AHRS.q + 1], x[AHRS.q + 2], x[AHRS.q + 3]
    s = 2 * (qx * qz + w * qy)
    if not s < 1.0:  # Python's max(-1.0, min(1.0, s))
        s = 1.0
    if not s > -1.0:
        s = -1.0
    theta = math.asin(s)
    return (math.atan2(-(2 * (qy * qz - w * qx)), 1 - 2 * (qx * qx + qy * qy)), theta,
            math.atan2(-(2 * (qx * qy - w * qz)), 1 - 2 * (qy * qy + qz * qz)))


def _scalar(i: int, doc: str) -> property:
    return property(lambda self: self._x.item(i), lambda self, v: self._x.__setitem__(i, float(v)), doc=doc)


class Ahrs:
    """Body-to-L attitude estimate ``quat`` (w, x, y, z) and gyro bias ``bias_B``.

    ``state`` (optional): the ``AHRS.size`` float64 array to keep the state in (a view into the
    navigation's state vector); a new one by default.
    """

    g = _scalar(AHRS.g, "gravity (m/s²)")
    mag_ref_heading = _scalar(AHRS.mag_ref, "ENU heading of the horizontal Earth field (rad)")

    def __init__(self, params: AhrsParams, gravity_m_s2: float, mag_declination_rad: float,
                 state: NDArray[np.float64] | None = None) -> None:
        self._x = np.zeros(AHRS.size) if state is None else state
        if self._x.shape != (AHRS.size,) or self._x.dtype != np.float64:
            raise ValueError(f"state must be a float64 array of shape ({AHRS.size},)")
        self._x[:] = 0.0
        self.params = params
        self.g = gravity_m_s2
        # ENU heading of the horizontal Earth field (north rotated east by the declination)
        self.mag_ref_heading = mag_reference_heading(mag_declination_rad)
        self.quat = (1.0, 0.0, 0.0, 0.0)

    @property
    def params(self) -> AhrsParams:
        return self._params

    @params.setter
    def params(self, p: AhrsParams) -> None:
        self._params = p
        self._x[AHRS.k_a:AHRS.rest + 1] = (p.accel_gain_rad_s, p.mag_gain_rad_s, p.bias_gain_rad_s2,
                                    p.accel_reject_m_s2, p.accel_gate_m_s2, p.rest_bias_gain_rad_s,
                                    p.rest_gyro_max_rad_s)

    @property
    def quat(self) -> tuple[float, float, float, float]:
        """The attitude estimate, body → L, ``(w, x, y, z)``."""
        w, x, y, z = self._x[AHRS.q:AHRS.q + 4].tolist()
        return w, x, y, z

    @quat.setter
    def quat(self, q: Sequence[float]) -> None:
        w, x, y, z = _floats4(q)
        self._x[AHRS.q:AHRS.q + 4] = (w, x, y, z)

    @property
    def bias_B(self) -> list[float]:
        """The gyro bias estimate (rad/s, B; a copy)."""
        return self._x[AHRS.b:AHRS.b + 3].tolist()  # type: ignore[no-any-return]

    @bias_B.setter
    def bias_B(self, b: Sequence[float]) -> None:
        self._x[AHRS.b:AHRS.b + 3] = _floats3(b)

    @property
    def initialised(self) -> bool:
        """Whether the attitude has been initialised (:meth:`initialise`)."""
        return self._x.item(AHRS.init) != 0.0

    @initialised.setter
    def initialised(self, v: bool) -> None:
        self._x[AHRS.init] = 1.0 if v else 0.0

    # ------------------------------------------------------------------ initialisation
    def initialise(self, accel_B: Vec, mag_B: Vec | None) -> None:
        """Attitude at rest by TRIAD (:func:`borea_sim.navigation.initialisation.initial_attitude`)."""
        self.quat = initial_attitude(accel_B, mag_B, self.mag_ref_heading)
        self.initialised = True

    # ------------------------------------------------------------------ corrections
    def correct(self, accel_B: Vec, accel_L: Vec, mag_B: Vec | None) -> None:
        """Set the correction rate from a mean specific force and (optionally) a magnetometer sample.

        ``accel_L`` is the estimated translational acceleration in L (from the position predictors).
        """
        bx, by, bz = _floats3(accel_B)
        lx, ly, lz = _floats3(accel_L)
        if mag_B is None:
            ahrs_correct(self._x, bx, by, bz, lx, ly, lz, False, 0.0, 0.0, 0.0)
        else:
            mx, my, mz = _floats3(mag_B)
            ahrs_correct(self._x, bx, by, bz, lx, ly, lz, True, mx, my, mz)

    # ------------------------------------------------------------------ propagation
    def propagate(self, gyro_B: Vec, dt_s: float, at_rest: bool = False) -> tuple[float, float, float]:
        """Integrate one gyro sample; returns the bias-corrected body rate (rad/s).

        ``at_rest`` (rotors idle on the ground): a gyro reading below ``rest_gyro_max_rad_s`` *is* the
        bias, which is then learned directly with the fast ``rest_bias_gain_rad_s`` (the stationary gyro
        calibration autopilots do before take-off) instead of through the slow Mahony integral.
        """
        return self.propagate_samples((gyro_B,), (dt_s,), at_rest)[1]

    def propagate_samples(self, gyros: Sequence[Vec], dts: Sequence[float], at_rest: bool = False
                          ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """:meth:`propagate` each gyro sample of ``gyros`` over its ``dts`` in turn; returns the sum of
        the bias-corrected rates (added in sample order from 0.0) and the last sample's rate."""
        n = len(gyros)
        if len(dts) != n:
            raise ValueError(f"{n} gyro samples but {len(dts)} time steps")
        g = np.array([_floats3(v) for v in gyros], dtype=np.float64).reshape(3 * n)
        sx, sy, sz, wx, wy, wz = ahrs_propagate(self._x, g, 0, 3, np.array(dts, dtype=np.float64), n,
                                                bool(at_rest))
        return (sx, sy, sz), (wx, wy, wz)

    def euler123(self) -> tuple[float, float, float]:
        """``(phi, theta, psi)`` of the estimate (eq. 1)."""
        return ahrs_euler(self._x)  # type: ignore[no-any-return]


def _floats4(q: Sequence[float]) -> tuple[float, float, float, float]:
    w, x, y, z = q
    return float(w), float(x), float(y), float(z)
