"""Attitude filter: gyro integration with accelerometer and magnetometer corrections.

This is the sensor-fusion layer that feeds the attitude predictor (25) with an angle measurement (the
paper leaves fusion open; see ``docs/gnc.md``). It is a complementary filter on SO(3) (Mahony, Hamel &
Pflimlin, IEEE TAC 2008) with two specifics:

* the accelerometer of a multirotor measures thrust, not gravity, in flight (Martin & Salaün 2010): the
  gravity direction is recovered as ``f_B − R̂ᵀ a_L`` with ``a_L`` the translational acceleration the
  position predictors (24)/(26) estimate from GNSS (command plus estimated disturbance), so the
  correction is valid in manoeuvres and not only in hover;
* the correction is gated to near-hover (estimated horizontal acceleration below a threshold): "when
  hovering the attitude is obtained using lateral accelerometers" (section 5.1); in manoeuvres the
  filter integrates the gyros;
* the magnetometer (lower rate, multi-rate) corrects heading only: its error is projected on the
  local vertical so that magnetic disturbances never tilt the estimate.

A gyro-bias integral state removes slow gyro bias. Gains are rad/s (inverse time constants) from
``config/gnc.yaml``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from borea_sim.config import spec
from borea_sim.navigation.initialisation import initial_attitude, mag_reference_heading

__all__ = ["Ahrs", "AhrsParams"]

Vec = NDArray[np.float64]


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


def _floats3(v: Vec | tuple[float, float, float]) -> tuple[float, float, float] | list[float]:
    """The three components of a vector as Python floats (cheap for arrays and tuples)."""
    if type(v) is np.ndarray:
        return v.tolist()  # type: ignore[no-any-return]
    a, b, c = v
    return float(a), float(b), float(c)


def _rot(q: tuple[float, float, float, float]) -> tuple[tuple[float, ...], ...]:
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


class Ahrs:
    """Body-to-L attitude estimate ``quat`` (w, x, y, z) and gyro bias ``bias_B``."""

    def __init__(self, params: AhrsParams, gravity_m_s2: float, mag_declination_rad: float) -> None:
        self.params = params
        self.g = gravity_m_s2
        # ENU heading of the horizontal Earth field (north rotated east by the declination)
        self.mag_ref_heading = mag_reference_heading(mag_declination_rad)
        self.quat = (1.0, 0.0, 0.0, 0.0)
        self.bias_B = [0.0, 0.0, 0.0]
        self.initialised = False
        self._corr_B = (0.0, 0.0, 0.0)
        self._err_B = (0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ initialisation
    def initialise(self, accel_B: Vec, mag_B: Vec | None) -> None:
        """Attitude at rest by TRIAD (:func:`borea_sim.navigation.initialisation.initial_attitude`)."""
        self.quat = initial_attitude(accel_B, mag_B, self.mag_ref_heading)
        self.initialised = True

    def _heading_of(self, mag_B: Vec) -> float:
        R = _rot(self.quat)
        mx, my, mz = _floats3(mag_B)
        e = R[0][0] * mx + R[0][1] * my + R[0][2] * mz
        n = R[1][0] * mx + R[1][1] * my + R[1][2] * mz
        return math.atan2(n, e)

    # ------------------------------------------------------------------ corrections
    def correct(self, accel_B: Vec, accel_L: Vec, mag_B: Vec | None) -> None:
        """Set the correction rate from a mean specific force and (optionally) a magnetometer sample.

        ``accel_L`` is the estimated translational acceleration in L (from the position predictors).
        """
        p = self.params
        R = _rot(self.quat)
        bx, by, bz = _floats3(accel_B)
        lx, ly, lz = accel_L
        # gravity ("up") direction measured in B: f_B - R^T a_L
        fx = bx - (R[0][0] * lx + R[1][0] * ly + R[2][0] * lz)
        fy = by - (R[0][1] * lx + R[1][1] * ly + R[2][1] * lz)
        fz = bz - (R[0][2] * lx + R[1][2] * ly + R[2][2] * lz)
        n = math.sqrt(fx * fx + fy * fy + fz * fz)
        cx = cy = cz = 0.0   # correction rate k_a e_acc + k_m e_mag (rad/s)
        ex = ey = ez = 0.0   # rotation error e_acc + e_mag (dimensionless), drives the bias integral
        hover = math.hypot(lx, ly) < p.accel_gate_m_s2
        if hover and n > 0.0 and abs(n - self.g) < p.accel_reject_m_s2:
            mx_, my_, mz_ = fx / n, fy / n, fz / n
            ux, uy, uz = R[2][0], R[2][1], R[2][2]  # predicted up in B = R^T e3
            # measured × predicted: the rotation that turns the estimate toward the measurement
            ax_ = my_ * uz - mz_ * uy
            ay_ = mz_ * ux - mx_ * uz
            az_ = mx_ * uy - my_ * ux
            k = p.accel_gain_rad_s
            cx, cy, cz = k * ax_, k * ay_, k * az_
            ex, ey, ez = ax_, ay_, az_
        if mag_B is not None and p.mag_gain_rad_s > 0.0:
            err = _wrap(self.mag_ref_heading - self._heading_of(mag_B))
            # heading correction about the local vertical (R^T e3 in B): never tilts the estimate
            k = p.mag_gain_rad_s * err
            cx += k * R[2][0]
            cy += k * R[2][1]
            cz += k * R[2][2]
            ex += err * R[2][0]
            ey += err * R[2][1]
            ez += err * R[2][2]
        self._corr_B = (cx, cy, cz)
        self._err_B = (ex, ey, ez)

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
        cx, cy, cz = self._corr_B
        ex, ey, ez = self._err_B
        b = self.bias_B
        p = self.params
        rest_max2 = p.rest_gyro_max_rad_s * p.rest_gyro_max_rad_s
        kb = p.bias_gain_rad_s2
        w, x, y, z = self.quat
        sx = sy = sz = 0.0
        wx = wy = wz = 0.0
        for gyro_B, dt_s in zip(gyros, dts, strict=True):
            gx, gy, gz = gyro_B.tolist() if type(gyro_B) is np.ndarray else _floats3(gyro_B)
            if at_rest and gx * gx + gy * gy + gz * gz < rest_max2:
                k = min(1.0, p.rest_bias_gain_rad_s * dt_s)
                b0 = b[0] + k * (gx - b[0])
                b1 = b[1] + k * (gy - b[1])
                b2 = b[2] + k * (gz - b[2])
            else:
                # bias integral driven by the rotation error (Mahony's k_I term)
                b0 = b[0] - kb * ex * dt_s
                b1 = b[1] - kb * ey * dt_s
                b2 = b[2] - kb * ez * dt_s
            b[0], b[1], b[2] = b0, b1, b2
            wx = gx - b0
            wy = gy - b1
            wz = gz - b2
            ox, oy, oz = wx + cx, wy + cy, wz + cz
            ang = math.sqrt(ox * ox + oy * oy + oz * oz) * dt_s
            if ang > 0.0:
                sn = math.sin(0.5 * ang) / (ang / dt_s)
                a0, a1, a2, a3 = math.cos(0.5 * ang), ox * sn, oy * sn, oz * sn
                q0 = w * a0 - x * a1 - y * a2 - z * a3
                q1 = w * a1 + x * a0 + y * a3 - z * a2
                q2 = w * a2 - x * a3 + y * a0 + z * a1
                q3 = w * a3 + x * a2 - y * a1 + z * a0
                nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
                w, x, y, z = q0 / nq, q1 / nq, q2 / nq, q3 / nq
                self.quat = (w, x, y, z)
            sx += wx
            sy += wy
            sz += wz
        return (sx, sy, sz), (wx, wy, wz)

    def euler123(self) -> tuple[float, float, float]:
        """``(phi, theta, psi)`` of the estimate (eq. 1)."""
        w, x, y, z = self.quat   # the five entries of _rot(quat) that are needed
        theta = math.asin(max(-1.0, min(1.0, 2 * (x * z + w * y))))
        return (math.atan2(-(2 * (y * z - w * x)), 1 - 2 * (x * x + y * y)), theta,
                math.atan2(-(2 * (x * y - w * z)), 1 - 2 * (y * y + z * z)))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi

