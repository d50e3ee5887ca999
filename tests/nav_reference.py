"""The navigation classes as they were before the numba kernels (main 8fe2d08), kept verbatim as the
reference the kernels are checked against bit for bit (tests/test_nav_kernels.py). Test code only.

Behaviour added since, written here in the same plain form (issue 17): the velocity-aided attitude
correction (``Ahrs.set_aided``, ``Navigation._velocity_step``, the specific-force integral) and the
pre-flight alignment at rest (``Navigation._align_step``, ``NavEstimate.aligned``)."""
# ruff: noqa
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from borea_sim.maths.kinematics import euler_rates, tilt_from_euler, tilt_rate_from_body_rate
from borea_sim.maths.geodesy import geodetic_to_enu
from borea_sim.gnc_params import NavigationParams, TimingParams
from borea_sim.navigation.ahrs import AhrsParams
from borea_sim.design.bandwidth import PredictorDesign, design_for_fix, velocity_aided_design
from borea_sim.navigation.initialisation import (below_minimum_height, fuse_heights, initial_attitude,
                                                  mag_reference_heading)
from borea_sim.maths.pole_placement import (AttitudePredictorGains, PredictorGains, attitude_predictor_gains,
                                      lifted_predictor_gains)
from borea_sim.signals import (EmcCommand, GpsSample, GpsVelocitySample, ImuSample, MagSample, NavEstimate,
                               RangeSample, SensorSample)

Vec = NDArray[np.float64]



# ---- ahrs.py
Vec = NDArray[np.float64]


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
        self._aided_L = (0.0, 0.0, 0.0)  # velocity-aided tilt error (L) ...
        self._aided_n = 0.0              # ... for this many more corrections
        self.mag_bias = 0.0              # the magnetometer's heading bias (GNSS-aided heading)
        self.mag_error = 0.0             # its last raw heading error

    def set_aided(self, e_L: tuple[float, float, float], corrections: float) -> None:
        """The velocity-aided tilt error ``e_L`` for the next ``corrections`` calls of :meth:`correct`."""
        self._aided_L = e_L
        self._aided_n = corrections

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
        if self._aided_n > 0.0:
            self._aided_n -= 1.0
            e0, e1, e2 = self._aided_L  # turned into B: R^T e_L
            ax_ = R[0][0] * e0 + R[1][0] * e1 + R[2][0] * e2
            ay_ = R[0][1] * e0 + R[1][1] * e1 + R[2][1] * e2
            az_ = R[0][2] * e0 + R[1][2] * e1 + R[2][2] * e2
            k = p.accel_gain_rad_s
            cx, cy, cz = k * ax_, k * ay_, k * az_
            ex, ey, ez = ax_, ay_, az_
        elif hover and n > 0.0 and abs(n - self.g) < p.accel_reject_m_s2:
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
            raw = _wrap(self.mag_ref_heading - self._heading_of(mag_B))
            self.mag_error = raw
            err = _wrap(raw - self.mag_bias)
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


# ---- attitude_predictor.py
class AttitudePredictor:
    """Predictor (25); call :meth:`measure` then :meth:`propagate` once per control step."""

    def __init__(self, gains: AttitudePredictorGains) -> None:
        self.gains = gains
        self.q = 0.0
        self.w = 0.0
        self.d = 0.0
        self._eq = 0.0
        self._ew = 0.0

    def reset(self, q: float = 0.0, w: float = 0.0, d: float = 0.0) -> None:
        self.q, self.w, self.d = q, w, d
        self._eq = self._ew = 0.0

    def measure(self, y_q: float, y_w: float) -> tuple[float, float]:
        """Model errors of the current step (used by the next :meth:`propagate`)."""
        self._eq = y_q - self.q
        self._ew = y_w - self.w
        return self._eq, self._ew

    def propagate(self, u: float) -> None:
        """Advance one control step with the command ``u`` (model units) of the current step."""
        g = self.gains
        q, w, d = self.q, self.w, self.d
        self.q = q + w
        self.w = w + d + u + g.m0 * self._eq + g.l0 * self._ew
        self.d = d + g.m1 * self._eq
        self._eq = self._ew = 0.0


# ---- position_predictor.py
@dataclass(slots=True)
class PredictorState:
    """Predictor state at one control step (model units)."""

    z: float = 0.0
    v: float = 0.0
    d: float = 0.0
    p: float = 0.0


class PositionPredictor:
    """Multi-rate, latency-compensating implementation of (24)/(26).

    Parameters
    ----------
    gains : PredictorGains
        Noise-estimator gains (lifted design for the measurement period).
    history_steps : int
        How many past steps a late measurement may reach back.
    """

    def __init__(self, gains: PredictorGains, history_steps: int = 16) -> None:
        if history_steps < 1:
            raise ValueError(f"history_steps must be >= 1, got {history_steps}")
        self.gains = gains
        self.history_steps = history_steps
        self.tick = 0
        self.state = PredictorState()
        # per past tick: (state at that tick, input applied at that tick, measurement error or None,
        # velocity model error or None)
        self._hist: dict[int, tuple[PredictorState, float, float | None, float | None]] = {}
        self._pending: float | None = None  # model error measured at the current tick
        self._pending_v: float | None = None  # velocity model error measured at the current tick
        self.last_error = 0.0

    def reset(self, z: float, v: float = 0.0, d: float = 0.0, tick: int = 0) -> None:
        """Restart at ``tick`` with the given state and an empty history."""
        self.tick = tick
        self.state = PredictorState(z, v, d, 0.0)
        self._hist.clear()
        self._pending = None
        self._pending_v = None
        self.last_error = 0.0

    def _advance(self, s: PredictorState, u: float, e: float | None, ev: float | None = None) -> PredictorState:
        g = self.gains
        if ev is not None:  # velocity-aided: v, d from the velocity error, z from its own
            return PredictorState(s.z + s.v + g.lz * e if e is not None else s.z + s.v,
                                  s.v + s.d + u + g.kv * ev, s.d + g.kd * ev, 0.0)
        if e is None:
            return PredictorState(s.z + s.v, s.v + s.d + u, s.d, s.p)
        return PredictorState(
            s.z + s.v,
            s.v + s.d + u + g.l0 * e + g.m0 * s.p,
            s.d + g.m1 * s.p,
            (1.0 - g.beta) * s.p + e,
        )

    def propagate(self, u: float) -> None:
        """Advance from the current step to the next with the input ``u`` of the current step."""
        e, ev = self._pending, self._pending_v
        self._hist[self.tick] = (self.state, u, e, ev)
        self._hist.pop(self.tick - self.history_steps, None)
        self.state = self._advance(self.state, u, e, ev)
        self._pending = self._pending_v = None
        self.tick += 1

    def measure(self, tick: int, y: float) -> float | None:
        """Use a position measurement valid at ``tick`` (≤ current); returns the model error (23).

        A measurement older than the history, or a second one for a step already corrected, is
        ignored (returns None).
        """
        if tick > self.tick:
            raise ValueError(f"measurement from the future: tick {tick} > current {self.tick}")
        if tick == self.tick:
            if self._pending is not None:
                return None
            e = y - self.state.z
            self._pending = e
            self.last_error = e
            return e
        entry = self._hist.get(tick)
        if entry is None or entry[2] is not None:
            return None
        s, u, _, ev = entry
        e = y - s.z
        self._hist[tick] = (s, u, e, ev)
        self._replay(tick)
        self.last_error = e
        return e

    def _replay(self, tick: int) -> None:
        """From the corrected step at ``tick`` to now."""
        s, u, e, ev = self._hist[tick]
        state = self._advance(s, u, e, ev)
        for k in range(tick + 1, self.tick):
            _, u_k, e_k, ev_k = self._hist[k]
            self._hist[k] = (state, u_k, e_k, ev_k)
            state = self._advance(state, u_k, e_k, ev_k)
        self.state = state

    def measure_velocity(self, tick: int, yv: float) -> float | None:
        """A velocity measurement (m/step) valid at ``tick``: its model error, or None when ignored."""
        if tick == self.tick:
            if self._pending_v is not None:
                return None
            self._pending_v = yv - self.state.v
            return self._pending_v
        entry = self._hist.get(tick)
        if tick > self.tick or entry is None or entry[3] is not None:
            return None
        s, u, e, _ = entry
        ev = yv - s.v
        self._hist[tick] = (s, u, e, ev)
        self._replay(tick)
        return ev


# ---- fusion.py


_MIN_VARIANCE = 1e-8  # m², floor for inverse-variance weights (ideal sensors report 0)


@dataclass
class _PositionFix:
    gps: tuple[float, float, float, float] | None = None   # paper x, paper y, z, var_z
    h_std: float = 0.0  # reported horizontal σ of the fix (m)
    alt: list[tuple[float, float]] = field(default_factory=list)  # (z, var) from the ultrasound


class Navigation:
    """The navigation unit of one vehicle."""

    def __init__(self, params: NavigationParams, timing: TimingParams, gravity_m_s2: float,
                 home: tuple[float, float, float], mag_declination_rad: float) -> None:
        self.params = params
        self.T = timing.control_dt_s
        self.dt_ns = timing.control_dt_ns
        ratio = params.position_measurement_period_s / timing.control_dt_s
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9:
            raise ValueError("position_measurement_period_s must be a multiple of control_dt_s")
        hist = max(8, math.ceil(params.max_latency_s / timing.control_dt_s) + 2)
        self._n_fix = n
        gz = lifted_predictor_gains(params.vertical_eigenvalues, n)
        gh = lifted_predictor_gains(params.horizontal_eigenvalues, n)
        self.vertical = PositionPredictor(gz, hist)
        self._nominal_gains = (gh, gz)
        self.horiz = (PositionPredictor(gh, hist), PositionPredictor(gh, hist))  # paper x, paper y
        ga = attitude_predictor_gains(params.attitude_eigenvalues)
        self.tilt = (AttitudePredictor(ga), AttitudePredictor(ga))
        #: the attitude filter's tilt of the last step: the known input ``α q`` of the horizontal
        #: predictors (26) (docs/gnc.md section 5.1, R5); None until the filter has a first estimate
        self._tilt_meas: tuple[float, float] | None = None
        self.spin = AttitudePredictor(attitude_predictor_gains(params.spin_eigenvalues))
        self.ahrs = Ahrs(params.ahrs, gravity_m_s2, mag_declination_rad)
        self.g = gravity_m_s2
        self.home = home
        self.tick = 0
        self._started = False
        #: position predictors initialised from a first GNSS fix (until then the estimate is not valid)
        self.position_initialised = False
        #: predictor designs chosen from the first fix's reported accuracy (bandwidth rule B2, docs/gnc.md)
        self.designs: dict[str, PredictorDesign] = {}
        self.aligned = False
        self._in_flight_start = False
        self._align: list[float] | None = None
        self._vels: dict[int, tuple[tuple[float, float, float], bool]] = {}
        self._pvels: dict[int, tuple[float, float, float, bool, float, float]] = {}
        self._aided = (False, False)
        self._aided_chosen = False
        self._acc_mean = (0.0, 0.0, 0.0)
        self._hd_hist: list = []
        self._hd_sums = [0.0, 0.0, -1]
        self._hd_tilt2 = math.sin(math.radians(params.heading_aiding_max_tilt_error_deg)) ** 2
        self._vel_base = None
        self._vins = [0.0, 0.0, 0.0]           # specific force integrated in L
        self._vins_at: dict[int, list[float]] = {}  # ... at the end of each tick
        self._imu: list[ImuSample] = []
        self._mag: MagSample | None = None
        self._fixes: dict[int, _PositionFix] = {}
        self._cmd = EmcCommand(0, 0.0, 0.0, (0.0, 0.0), 0.0)  # idle until control says otherwise
        self._model_error = [0.0, 0.0, 0.0]  # L axes
        self._last_imu_ns: int | None = None
        self._gyro_mean = (0.0, 0.0, 0.0)
        self._yaw_unwrapped = 0.0
        # accelerometer disturbance channel (complementary to the predictors' disturbance states)
        self._a_model = (0.0, 0.0, 0.0)   # paper x, paper y, vertical: model acceleration of the step
        self._d_raw_lp = [0.0, 0.0, 0.0]
        self._d_fast = [0.0, 0.0, 0.0]
        self._lp_gain = 1.0 - math.exp(-self.T / params.accel_disturbance_crossover_s)
        # GNSS height offset from the ultrasound (height reference, docs/gnc.md)
        period = params.position_measurement_period_s
        self._z_offset, self._z_offset_n = 0.0, 0
        self._z_offset_gain = 1.0 - math.exp(-period / params.gnss_height_offset_average_s)
        self._z_offset_decay = math.exp(-period / params.gnss_height_offset_correlation_s)
        #: position measurements applied / ignored by the predictors (older than their history, or a
        #: second one for an instant already corrected): a live graph's timing health, on /borea/status
        self.counters = {"gnss_applied": 0, "gnss_dropped": 0, "altitude_applied": 0, "altitude_dropped": 0,
                         "velocity_applied": 0, "velocity_dropped": 0, "predictor_velocity_applied": 0,
                         "predictor_velocity_dropped": 0, "ground_contact_steps": 0}

    # ------------------------------------------------------------------ inputs
    def ingest(self, sample: SensorSample) -> None:
        """Queue one sensor sample (any order within a step)."""
        if isinstance(sample, ImuSample):
            self._imu.append(sample)
        elif isinstance(sample, MagSample):
            self._mag = sample
        elif isinstance(sample, GpsSample):
            if sample.status < 0:
                return
            enu = geodetic_to_enu(sample.latitude_deg, sample.longitude_deg, sample.altitude_m, self.home)
            fix = self._fixes.setdefault(sample.stamp_ns // self.dt_ns, _PositionFix())
            fix.gps = (-float(enu[1]), float(enu[0]), float(enu[2]), max(sample.v_std_m ** 2, _MIN_VARIANCE))
            fix.h_std = float(sample.h_std_m)
        elif isinstance(sample, GpsVelocitySample):
            ve, vn, vu = (float(c) for c in sample.velocity_L_m_s)
            if not (math.isfinite(ve) and math.isfinite(vn) and math.isfinite(sample.h_std_m_s)):
                self.counters["velocity_dropped"] += 1
                return
            has_up = math.isfinite(vu) and math.isfinite(sample.v_std_m_s)
            j = sample.stamp_ns // self.dt_ns
            self._vels[j] = ((ve, vn, vu if has_up else 0.0), has_up)
            self._pvels[j] = (ve, vn, vu, has_up, float(sample.h_std_m_s), float(sample.v_std_m_s))
        elif isinstance(sample, RangeSample):
            self._ingest_range(sample)

    def _ingest_range(self, s: RangeSample) -> None:
        if s.range_m < s.min_range_m:  # REP-117 -inf: closer than min_range to the ground, at any tilt
            fix = self._fixes.setdefault(s.stamp_ns // self.dt_ns, _PositionFix())
            fix.alt.append(below_minimum_height(s.min_range_m))
            return
        if not s.valid or not self.ahrs.initialised:
            return
        q = self.ahrs.quat
        cos_tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])  # R[2,2]
        tilt = math.acos(max(-1.0, min(1.0, cos_tilt)))
        if tilt > math.radians(self.params.ultrasound_max_tilt_deg):
            return
        half = 0.5 * s.field_of_view_rad
        z = s.range_m if tilt <= half else s.range_m * math.cos(tilt - half)
        if z > self.params.ultrasound_max_altitude_m:
            return
        fix = self._fixes.setdefault(s.stamp_ns // self.dt_ns, _PositionFix())
        fix.alt.append((z, max(s.variance_m2, _MIN_VARIANCE)))

    def set_command(self, cmd: EmcCommand) -> None:
        """The command of the current step, used to propagate the embedded models to the next."""
        self._cmd = cmd
        a = cmd.thrust_accel_m_s2
        self._a_model = (a * self.tilt[0].q, a * self.tilt[1].q, cmd.u_z_m_s2)

    # ------------------------------------------------------------------ step
    def update(self, stamp_ns: int) -> NavEstimate:
        """Estimate at ``stamp_ns`` (a multiple of the control step)."""
        T = self.T
        tick = stamp_ns // self.dt_ns
        cmd = self._cmd
        if self._started:
            while self.tick < tick:
                self._propagate(cmd)
        else:
            self.tick = tick
        if not self.position_initialised:
            for p in (self.vertical, *self.horiz):  # held (at O) until the first fix initialises them
                p.reset(0.0, tick=tick)
        imu, mag = self._imu, self._mag
        self._attitude_step()
        self._position_step(tick)
        self._predictor_velocity_step(tick)
        if self.position_initialised and imu and tick % self._n_fix == 0:
            p = self.params
            ax, ay, az = self._acc_mean
            if (self._cmd.thrust_accel_m_s2 < p.ground_contact_thrust_ratio * self.g
                    and abs(math.sqrt(ax * ax + ay * ay + az * az) - self.g) < p.alignment_accel_tolerance_m_s2):
                for pr in (self.vertical, *self.horiz):  # the ground-contact constraint: velocity 0
                    pr.measure_velocity(tick, 0.0)
                self.counters["ground_contact_steps"] += 1
        self._velocity_step(tick)
        if not self.aligned:
            self._align_step(imu, mag)
        self._started = True

        s = self.vertical.state
        hx, hy = self.horiz[0].state, self.horiz[1].state
        # paper axes → L: r_x = y, r_y = -x
        pos = (hy.z, -hx.z, s.z)
        vel = (hy.v / T, -hx.v / T, s.v / T)
        f = self._d_fast
        dist = (hy.d / (T * T) + f[1], -hx.d / (T * T) - f[0], s.d / (T * T) + f[2])
        tx, ty = self.tilt
        return NavEstimate(
            stamp_ns, pos, vel, dist, (tx.q, ty.q), (tx.w / T, ty.w / T),
            (tx.d / (T * T), ty.d / (T * T)), self.spin.q, self.spin.w / T, self.spin.d / (T * T),
            self.ahrs.quat, self._gyro_mean, tuple(self._model_error),
            self.ahrs.initialised and self.position_initialised and (self.aligned or self._in_flight_start),
            self.aligned)

    def restart(self) -> None:
        """Forget the state: the next measurements initialise navigation again, as at power-up.

        For a vehicle handed back after an outage (at rest): attitude from the accelerometer and the
        magnetometer, position from the next GNSS fix (:mod:`borea_sim.navigation.initialisation`).
        """
        self.ahrs.initialised = False
        self.position_initialised = False
        self._fixes.clear()
        self._model_error = [0.0, 0.0, 0.0]
        self._z_offset, self._z_offset_n = 0.0, 0
        self._tilt_meas = None
        self.aligned = self._in_flight_start = False
        self._align = None
        self._vels.clear()
        self._pvels.clear()
        self._aided = (False, False)
        self._aided_chosen = False
        self._vel_base = None
        self.ahrs.set_aided((0.0, 0.0, 0.0), 0.0)
        self._hd_hist.clear()
        self._hd_sums = [0.0, 0.0, -1]
        self.ahrs.mag_bias = 0.0

    def _align_step(self, imu: list[ImuSample], mag: MagSample | None) -> None:
        """Pre-flight alignment: ``alignment_s`` of still steps at rest, then level and heading by TRIAD of
        their mean specific force and field; started with the rotors running: no alignment."""
        if not (self.ahrs.initialised and self.position_initialised):
            return
        p = self.params
        rest = self._cmd.thrust_accel_m_s2 == 0.0
        if self._align is None:
            if not rest:
                self._in_flight_start = True
                return
            self._align = [0.0] * 8
        a = self._align
        still = False
        if rest and imu:
            n = len(imu)
            ax, ay, az = _floats3(imu[0].accel_B)
            for k in range(1, n):
                bx, by, bz = _floats3(imu[k].accel_B)
                ax += bx
                ay += by
                az += bz
            ax, ay, az = ax / n, ay / n, az / n
            still = abs(math.sqrt(ax * ax + ay * ay + az * az) - self.g) < p.alignment_accel_tolerance_m_s2
            g2 = p.ahrs.rest_gyro_max_rad_s * p.ahrs.rest_gyro_max_rad_s
            still = still and all(float(s.gyro_B[0]) ** 2 + float(s.gyro_B[1]) ** 2 + float(s.gyro_B[2]) ** 2
                                  < g2 for s in imu)
        if not still:
            self._align = [0.0] * 8
            return
        a[0] += 1.0
        a[1] += ax
        a[2] += ay
        a[3] += az
        if mag is not None:
            a[4] += 1.0
            a[5] += float(mag.field_B[0])
            a[6] += float(mag.field_B[1])
            a[7] += float(mag.field_B[2])
        if a[0] < round(p.alignment_s / self.T):
            return
        if a[4] > 0.0:
            k, m = a[0], a[4]
            self.ahrs.quat = initial_attitude((a[1] / k, a[2] / k, a[3] / k), (a[5] / m, a[6] / m, a[7] / m),
                                              self.ahrs.mag_ref_heading)
            phi, theta, psi = self.ahrs.euler123()
            qx, qy = tilt_from_euler(phi, theta)
            self.tilt[0].reset(qx)
            self.tilt[1].reset(qy)
            self.spin.reset(psi)
            self._yaw_unwrapped = psi
            self._tilt_meas = (qx, qy)
            self.ahrs.set_aided((0.0, 0.0, 0.0), 0.0)
            self._vel_base = None
        self.aligned = True

    def _velocity_step(self, tick: int) -> None:
        """Velocity-aided tilt error: GNSS velocity change against the integrated specific force."""
        p = self.params
        for j in sorted(self._vels):
            if j > tick:
                continue
            v, has_up = self._vels.pop(j)
            s = self._vins_at.get(j)
            base = self._vel_base
            if s is None or (base is not None and j <= base[0]):
                self.counters["velocity_dropped"] += 1
                continue
            self._vel_base = (j, v, has_up, s)
            self._heading_step(j, v, s)
            if base is None or j - base[0] > round(p.velocity_aiding_max_interval_s / self.T):
                continue
            j0, v0, has_up0, s0 = base
            dt = (j - j0) * self.T
            g = self.g
            b = ((s[0] - s0[0]) / dt, (s[1] - s0[1]) / dt, (s[2] - s0[2]) / dt + g)   # IMU: R f
            a = [(v[0] - v0[0]) / dt, (v[1] - v0[1]) / dt, (v[2] - v0[2]) / dt + g]   # GNSS: dv/dt + g
            if not (has_up and has_up0):
                a[2] = b[2]
            na = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            nb = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
            if not (na > 0.5 * g and nb > 0.0):
                self.counters["velocity_dropped"] += 1
                continue
            d = na * nb
            e = ((b[1] * a[2] - b[2] * a[1]) / d, (b[2] * a[0] - b[0] * a[2]) / d, 0.0)  # b x a, tilt part
            self.ahrs.set_aided(e, float(round(p.velocity_aiding_timeout_s / self.T)))
            self.counters["velocity_applied"] += 1

    def _heading_step(self, j: int, v: tuple[float, float, float], s: list[float]) -> None:
        """GNSS-aided heading: least-squares magnetometer heading bias, β |b_h|² ≈ e_m |b_h|² − (b_h × a_h)_z."""
        p = self.params
        hist = self._hd_hist
        hist.append((j, v, s))
        win = round(p.heading_aiding_interval_s / self.T)
        while j - hist[0][0] > win:
            hist.pop(0)
        j0, v0, s0 = hist[0]
        if 2 * (j - j0) < win:
            return
        bx, by = s[0] - s0[0], s[1] - s0[1]
        ax, ay = v[0] - v0[0], v[1] - v0[1]
        bb = bx * bx + by * by
        # the window's tilt error (b × a with gravity, horizontal part): a magnetometer read through a
        # wrong tilt is off by the vertical field's leak, not biased -- learn only with the tilt right
        gdt = self.g * (j - j0) * self.T
        bz, az = s[2] - s0[2] + gdt, v[2] - v0[2] + gdt
        ex, ey = by * az - bz * ay, bz * ax - bx * az
        if ex * ex + ey * ey > self._hd_tilt2 * (bx * bx + by * by + bz * bz) * (ax * ax + ay * ay + az * az):
            return
        sums = self._hd_sums
        lam = 1.0 if sums[2] < 0 else math.exp(-(j - sums[2]) * self.T / p.heading_aiding_memory_s)
        sums[0] = lam * sums[0] + self.ahrs.mag_error * bb - (bx * ay - by * ax)
        sums[1] = lam * sums[1] + bb
        sums[2] = j
        self.ahrs.mag_bias = sums[0] / (sums[1] + p.heading_aiding_prior_m2_s2)

    def _predictor_velocity_step(self, tick: int) -> None:
        """GNSS velocities as measurements of the position predictors (velocity-aided correction)."""
        if not self.position_initialised:
            self._pvels = {j: v for j, v in self._pvels.items() if j > tick}
            return
        T = self.T
        p = self.params
        for j in sorted(self._pvels):
            if j > tick:
                continue
            ve, vn, vu, has_up, sh, sv = self._pvels.pop(j)
            if not self._aided_chosen:
                self._aided_chosen = True
                out = []
                for k, (sd, name) in enumerate(((sh, "horizontal"), (sv if has_up else math.inf, "vertical"))):
                    d = self.designs.get(name)
                    if d is None or not (math.isfinite(sd) and sd > 0.0):
                        out.append(False)
                        continue
                    va = velocity_aided_design(tuple(p.velocity_aided_eigenvalues), self._n_fix, self.T,
                                               self._fix_std[k], sd, p.velocity_aided_min_position_rad_s)
                    use = va.velocity_error_std_m_s < d.velocity_error_std_m_s and not (
                        k == 1 and not p.velocity_aided_vertical_at_full_bandwidth and d.scale >= 1.0)
                    if use:
                        preds = self.horiz if k == 0 else (self.vertical,)
                        g = dataclasses.replace(preds[0].gains, lz=va.lz, kv=va.kv, kd=va.kd)
                        for pr in preds:
                            pr.gains = g
                    out.append(use)
                self._aided = (out[0], out[1])
            used = True
            if self._aided[0]:
                used &= self.horiz[0].measure_velocity(j, -vn * T) is not None
                used &= self.horiz[1].measure_velocity(j, ve * T) is not None
            if self._aided[1] and has_up:
                used &= self.vertical.measure_velocity(j, vu * T) is not None
            self.counters["predictor_velocity_applied" if used else "predictor_velocity_dropped"] += 1

    def _propagate(self, cmd: EmcCommand) -> None:
        T2 = self.T * self.T
        alpha = cmd.thrust_accel_m_s2 * T2
        self.vertical.propagate(cmd.u_z_m_s2 * T2)
        for k in (0, 1):
            # the input α q of (26) from the measured tilt, not the predictor (25)'s state: (25) is slow
            # (4-6 rad/s, robustness of the tilt loop, docs/gnc.md R5) and lags the tilt under model error
            q = self.tilt[k].q if self._tilt_meas is None else self._tilt_meas[k]
            self.horiz[k].propagate(alpha * q)
            self.tilt[k].propagate(cmd.u_tilt_1_s2[k] * T2)
        self.spin.propagate(cmd.u_yaw_rad_s2 * T2)
        self.tick += 1

    def _attitude_step(self) -> None:
        imu, self._imu = self._imu, []
        mag, self._mag = self._mag, None
        T = self.T
        if not imu:
            return
        n = len(imu)
        # mean specific force, summed in sample order (as numpy's sum over axis 0 does)
        ax, ay, az = _floats3(imu[0].accel_B)
        for k in range(1, n):
            bx, by, bz = _floats3(imu[k].accel_B)
            ax += bx
            ay += by
            az += bz
        acc = (ax / n, ay / n, az / n)
        self._acc_mean = acc
        first = not self.ahrs.initialised
        if first:
            if mag is None:
                return  # heading comes from the magnetometer: wait for its first sample
            self.ahrs.initialise(acc, mag.field_B)
            self._last_imu_ns = imu[-1].stamp_ns
            mag = None
        self.ahrs.correct(acc, self._accel_L(), None if mag is None else mag.field_B)
        at_rest = self._cmd.thrust_accel_m_s2 == 0.0  # rotors idle: resting on the ground
        dts = []
        last = self._last_imu_ns
        for s in imu:
            dts.append(T / n if last is None or s.stamp_ns <= last else (s.stamp_ns - last) * 1e-9)
            last = s.stamp_ns
        self._last_imu_ns = last
        (sx, sy, sz), _ = self.ahrs.propagate_samples([s.gyro_B for s in imu], dts, at_rest)
        w = (sx / n, sy / n, sz / n)
        self._gyro_mean = w
        self._accel_disturbance(acc)
        R = _rot3(self.ahrs.quat)  # the specific force integrated in L, kept per tick
        T = self.T
        self._vins[0] += (R[0][0] * acc[0] + R[0][1] * acc[1] + R[0][2] * acc[2]) * T
        self._vins[1] += (R[1][0] * acc[0] + R[1][1] * acc[1] + R[1][2] * acc[2]) * T
        self._vins[2] += (R[2][0] * acc[0] + R[2][1] * acc[1] + R[2][2] * acc[2] - self.g) * T
        self._vins_at[self.tick] = list(self._vins)
        self._vins_at.pop(self.tick - 64, None)
        phi, theta, psi = self.ahrs.euler123()
        qx, qy = tilt_from_euler(phi, theta)
        Wx, Wy = tilt_rate_from_body_rate(phi, theta, psi, w)
        if first:  # the attitude predictors start at the measured attitude, at rest
            self.tilt[0].reset(qx)
            self.tilt[1].reset(qy)
            self.spin.reset(psi)
            self._yaw_unwrapped = psi
        self._tilt_meas = (qx, qy)
        self.tilt[0].measure(qx, Wx * T)
        self.tilt[1].measure(qy, Wy * T)
        # spin: keep ψ continuous across ±π so the predictor never sees a 2π jump
        dpsi = math.remainder(psi - self._yaw_unwrapped, 2.0 * math.pi)
        self._yaw_unwrapped += dpsi
        self.spin.measure(self._yaw_unwrapped, euler_rates(theta, psi, w)[2] * T)

    def _accel_disturbance(self, acc_B: np.ndarray | tuple[float, float, float]) -> None:
        """High-pass accelerometer disturbance: measured minus model acceleration of the last step.

        ``r = (R̂ f̄_B − g e3) − a_model``; its low-frequency part (including accelerometer bias, which
        the GNSS-driven disturbance states already carry unbiased) is removed by a first-order
        complementary split with crossover ``accel_disturbance_crossover_s``. A tilt error enters both
        ``R̂ f̄_B`` and ``a q̂`` with the same sign and cancels.
        """
        if not self._started:
            return
        q = self.ahrs.quat
        R = _rot3(q)
        ax, ay, az = _floats3(acc_B)
        aL = (R[0][0] * ax + R[0][1] * ay + R[0][2] * az,
              R[1][0] * ax + R[1][1] * ay + R[1][2] * az,
              R[2][0] * ax + R[2][1] * ay + R[2][2] * az - self.g)
        meas = (-aL[1], aL[0], aL[2])  # paper x, paper y, vertical
        k = self._lp_gain
        for i in range(3):
            r = meas[i] - self._a_model[i]
            self._d_raw_lp[i] += k * (r - self._d_raw_lp[i])
            self._d_fast[i] = r - self._d_raw_lp[i]

    def _accel_L(self) -> tuple[float, float, float]:
        """Translational acceleration estimate in L (command + disturbance), for the attitude filter."""
        T2 = self.T * self.T
        cmd = self._cmd
        ax = cmd.thrust_accel_m_s2 * self.tilt[0].q + self.horiz[0].state.d / T2
        ay = cmd.thrust_accel_m_s2 * self.tilt[1].q + self.horiz[1].state.d / T2
        az = cmd.u_z_m_s2 + self.vertical.state.d / T2
        return ay, -ax, az

    def _position_step(self, tick: int) -> None:
        max_late = math.ceil(self.params.max_latency_s / self.T)
        for j in sorted(self._fixes):
            fix = self._fixes[j]
            if j > tick:
                continue
            if fix.gps is None and tick - j <= max_late:
                continue  # GNSS for this instant may still arrive
            del self._fixes[j]
            zs = list(fix.alt)
            if not self.position_initialised:
                if fix.gps is not None and self.ahrs.initialised:
                    self._initialise_position(tick, fix.gps, zs, fix.h_std)
                continue
            if fix.gps is not None:
                x, y, z, var = fix.gps
                z = self._gnss_height(z, zs)
                ex = self.horiz[0].measure(j, x)
                ey = self.horiz[1].measure(j, y)
                if ex is not None and ey is not None:
                    self._model_error[0], self._model_error[1] = ey, -ex
                self.counters["gnss_dropped" if ex is None or ey is None else "gnss_applied"] += 1
                zs.append((z, var))
            if zs:
                w = sum(1.0 / v for _, v in zs)
                z = sum(zz / v for zz, v in zs) / w
                ez = self.vertical.measure(j, z)
                if ez is not None:
                    self._model_error[2] = ez
                self.counters["altitude_dropped" if ez is None else "altitude_applied"] += 1


    def _initialise_position(self, tick: int, gps: tuple[float, float, float, float],
                             heights: list[tuple[float, float]], h_std: float) -> None:
        """Start the position predictors at rest at the first fix (paper axes), height fused with the
        ultrasound of the same instant (:func:`~borea_sim.navigation.initialisation.fuse_heights`).

        The predictor gains follow from the fix's reported accuracy (:func:`design_for_fix`, B2). When
        they are slower than configured and the vehicle is at rest, the estimate is not valid (guidance
        keeps the vehicle on the ground) for ``alignment_s``: the gyro offset is learned at rest and the
        slow predictors settle before take-off (docs/gnc.md §3.5).
        """
        x, y, z, var = gps
        self._choose_gains(tick, h_std, math.sqrt(var))
        z, _ = fuse_heights([(self._gnss_height(z, heights), var), *heights])
        self.horiz[0].reset(x, tick=tick)
        self.horiz[1].reset(y, tick=tick)
        self.vertical.reset(z, tick=tick)
        self.position_initialised = True
        self.counters["gnss_applied"] += 1


    def _choose_gains(self, tick: int, h_std: float, v_std: float) -> None:
        p = self.params
        self._fix_std = (h_std, v_std)
        bound = p.max_velocity_error_std_m_s
        hd = design_for_fix(tuple(p.horizontal_eigenvalues), self._n_fix, self.T, h_std, bound)
        vd = design_for_fix(tuple(p.vertical_eigenvalues), self._n_fix, self.T, v_std, bound)
        self.designs = {"horizontal": hd, "vertical": vd}
        gh, gz = self._nominal_gains  # s = 1: exactly the configured design
        gh = hd.gains if hd.scale < 1.0 else gh
        gz = vd.gains if vd.scale < 1.0 else gz
        for g, std, preds in ((gh, h_std, self.horiz), (gz, v_std, (self.vertical,))):
            va = velocity_aided_design(tuple(p.velocity_aided_eigenvalues), self._n_fix, self.T, std,
                                       p.ground_contact_velocity_std_m_s, p.velocity_aided_min_position_rad_s)
            for pr in preds:
                pr.gains = dataclasses.replace(g, lz=va.lz, kv=va.kv, kd=va.kd)

    def _gnss_height(self, z_gnss: float, heights: list[tuple[float, float]]) -> float:
        """The GNSS height on the ultrasound's reference: minus the averaged GNSS−ultrasound offset.

        While the ultrasound sees the ground (``heights`` of the same instant, below-minimum returns
        included) the offset is a running mean (gain ``max(1/n, T_fix/τ_avg)``); without it the offset's
        expected value decays with the GNSS error's correlation time (first-order Gauss–Markov), so the
        height measurement has no step where the ultrasound's range ends.
        """
        if heights:
            h, _ = fuse_heights(heights)
            self._z_offset_n += 1
            k = max(1.0 / self._z_offset_n, self._z_offset_gain)
            self._z_offset += k * ((z_gnss - h) - self._z_offset)
        else:
            self._z_offset *= self._z_offset_decay
        return z_gnss - self._z_offset


def _rot3(q: tuple[float, float, float, float]) -> tuple[tuple[float, float, float], ...]:
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )
