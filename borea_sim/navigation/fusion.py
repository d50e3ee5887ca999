"""Navigation (section 5): sensor fusion around the EMC state predictors (23)–(26).

Fusion design (the paper leaves it open; the derivation and the alternatives are in ``docs/gnc.md``):

* **Attitude** — the IMU is integrated at its own rate by the attitude filter (:mod:`ahrs`), corrected
  by the accelerometer (gravity direction after removing the translational acceleration estimated by
  the position predictors) and, at its lower rate, by the magnetometer (heading only). Its tilt
  ``q = (sin φ cos θ, sin θ)`` and the gyro rate through (14) are the measurements of the attitude
  predictors (25), which estimate the angular disturbances ``x_q, y_q``; the spin channel uses the same
  predictor on ``(ψ, ψ̇)``.
* **Position** — GNSS positions (converted from WGS-84 to L about the home) and, near the ground, the
  ultrasound altitude (beam geometry with the estimated tilt) are the measurements of the position
  predictors (24) (vertical, driven by ``u_z``) and (26) (per horizontal axis, driven by ``α q`` with
  the attitude filter's tilt ``q``). They
  are slower than control and late: every measurement is applied at its time of validity by the
  predictors' rewind–replay, with gains of the lifted (measurement-rate) eigenvalue design. When both
  GNSS and ultrasound altitude are valid at the same instant they are fused by inverse variance.

Call order per control step ``i``: :meth:`Navigation.ingest` for every sample delivered since the last
step, :meth:`update` (propagates the predictors with the command of step ``i−1``, then forms the model
errors of step ``i``) and, once control has run, :meth:`set_command` with the command of step ``i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from borea_sim.control.feedback_linearisation import euler_rates, tilt_from_euler, tilt_rate_from_body_rate
from borea_sim.geodesy import geodetic_to_enu
from borea_sim.gnc_params import NavigationParams, TimingParams
from borea_sim.navigation.ahrs import Ahrs, _floats3
from borea_sim.navigation.attitude_predictor import AttitudePredictor
from borea_sim.navigation.bandwidth import PredictorDesign, design_for_fix
from borea_sim.navigation.initialisation import below_minimum_height, fuse_heights
from borea_sim.navigation.position_predictor import PositionPredictor
from borea_sim.pole_placement import attitude_predictor_gains, lifted_predictor_gains
from borea_sim.signals import (
    EmcCommand,
    GpsSample,
    ImuSample,
    MagSample,
    NavEstimate,
    RangeSample,
    SensorSample,
)

__all__ = ["Navigation"]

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
        self._aligned_tick = 0  # the estimate is valid from this tick (at-rest alignment, docs/gnc.md)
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
        self.counters = {"gnss_applied": 0, "gnss_dropped": 0, "altitude_applied": 0, "altitude_dropped": 0}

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
        self._attitude_step()
        self._position_step(tick)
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
            self.ahrs.initialised and self.position_initialised and tick >= self._aligned_tick)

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
        bound = p.max_velocity_error_std_m_s
        hd = design_for_fix(tuple(p.horizontal_eigenvalues), self._n_fix, self.T, h_std, bound)
        vd = design_for_fix(tuple(p.vertical_eigenvalues), self._n_fix, self.T, v_std, bound)
        self.designs = {"horizontal": hd, "vertical": vd}
        gh, gz = self._nominal_gains  # s = 1: exactly the configured design
        self.horiz[0].gains = self.horiz[1].gains = hd.gains if hd.scale < 1.0 else gh
        self.vertical.gains = vd.gains if vd.scale < 1.0 else gz
        at_rest = self._cmd.thrust_accel_m_s2 == 0.0
        if at_rest and min(hd.scale, vd.scale) < 1.0:
            self._aligned_tick = tick + round(p.alignment_s / self.T)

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
