"""Steady-state estimation-error covariance of the EMC state predictors (23)–(26), for nav_msgs/Odometry.

The predictors are fixed-gain observers, so their error is a linear time-invariant system driven by the
measurement noise and by what the embedded model leaves out; its stationary covariance is the solution
of a discrete Lyapunov equation (derivation, eqs. C1–C13, in ``docs/gnc.md`` section 9 "Odometry
covariance"). Noise sources, all from config:

* position predictors (24)/(26): the GNSS error of ``config/sensors.yaml`` (white part + Gauss–Markov
  part, :class:`~borea_sim.sensors.gps.GpsParams`), and the unmodelled acceleration — the Dryden
  turbulence of ``config/environment.yaml`` through the rotor-drag rate GNC assumes
  (``gnc.yaml`` ``guidance.wind_envelope.drag_rate_per_s``), a Gauss–Markov acceleration (eq. C1);
* attitude predictors (25): the gyro white noise (``imu.gyro.noise_density``) on the rate measurement
  and the attitude filter's angle error on the angle measurement (gyro noise through the complementary
  filter's crossover, eqs. C8–C9), plus the filter's reference errors: the disturbance-estimate error
  in its gravity reference (C10; without GNSS velocity only — with it, the velocity noise, V2), the
  residual hard iron in its heading reference (C11), the
  accelerometer offset (C12) and the tilt error seen through the field inclination (C13).

Pure functions of the configuration: compute once per node (:func:`predictor_covariance`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from borea_sim.maths.arrays import Mat
from borea_sim.maths.pole_placement import (
    AttitudePredictorGains,
    PredictorGains,
    attitude_predictor_error_matrix,
    attitude_predictor_gains,
)

__all__ = ["OdometryCovariance", "attitude_error_covariance", "position_error_covariance",
           "predictor_covariance"]


@dataclass(frozen=True)
class OdometryCovariance:
    """Stationary error covariances of the navigation estimate, SI units.

    ``pose`` is over (x, y, z, roll, pitch, yaw) in L = ENU (m², rad²), ``twist_L`` over (v_x, v_y, v_z,
    ω_x, ω_y, ω_z) with the linear part in L (m²/s², rad²/s²); both 6×6, symmetric positive definite.
    """

    pose: Mat
    twist_L: Mat

    @cached_property
    def _pose_list(self) -> tuple[float, ...]:
        return tuple(self.pose.ravel().tolist())

    def pose_row_major(self) -> tuple[float, ...]:
        """``geometry_msgs/PoseWithCovariance.covariance`` (36 floats, row-major)."""
        return self._pose_list

    def twist_row_major(self, r_LB: Mat | None = None) -> tuple[float, ...]:
        """``TwistWithCovariance.covariance``; the linear block rotated into the body frame by ``R_LBᵀ``
        when the twist is expressed in ``base_link`` (nav_msgs/Odometry convention)."""
        c = self.twist_L
        if r_LB is not None:
            c = c.copy()
            c[:3, :3] = r_LB.T @ c[:3, :3] @ r_LB
        return tuple(c.ravel().tolist())


def _lyapunov(A: Mat, Q: Mat) -> Mat:
    from scipy.linalg import solve_discrete_lyapunov  # lazy: scipy.linalg is slow to import

    return solve_discrete_lyapunov(A, Q)  # type: ignore[no-any-return]


def _memo_matrix(name: str, args: tuple[object, ...], compute: Callable[[], Mat]) -> Mat:
    """``compute()`` (a matrix) through the disk cache (:mod:`borea_sim._compiled.disk_cache`), exactly."""
    from borea_sim._compiled.disk_cache import memo
    from borea_sim.maths import embedded_model, pole_placement

    sources = (__file__, pole_placement.__file__, embedded_model.__file__)
    return np.array(memo(name, args, lambda: compute().tolist(), sources=sources,
                         check=lambda v: np.asarray(v).dtype == np.float64))


def position_error_covariance(g: PredictorGains, n_steps: int, dt_s: float, *, white_std_m: float,
                              gm_std_m: float, gm_tau_s: float, accel_std_m_s2: float,
                              accel_tau_s: float, tilt_gain_rad_s: float = 0.0,
                              gravity_m_s2: float = 9.80665, latency_steps: int = 0,
                              velocity_std_m_s: float = 0.0) -> Mat:
    """Period-averaged error covariance of ``(position m, velocity m/s, tilt reference rad)`` of (24)/(26).

    Error state (model units, eq. C2) ``ξ = [ε_z, ε_v, ε_d, p, a, b]``: the predictor errors, the
    noise-estimator filter state ``p``, the unmodelled acceleration ``a`` (Gauss–Markov, ``a T²``) and
    the Gauss–Markov part ``b`` of the GNSS error; the measurement (every ``n_steps`` control steps)
    adds white noise. A seventh state (C10) is the attitude filter's tilt error caused by the
    disturbance error ``ε_d`` in its gravity reference, low-passed at its accelerometer crossover
    ``tilt_gain_rad_s`` (0: not modelled). A fix reaches the predictor ``latency_steps`` control steps
    after its time of validity (C7): the estimates published before that are open-loop predictions.
    With velocity-aided gains (``g.kv > 0``, docs/gnc.md §3.9) the measurement step is the aided one (D1)
    and the Doppler velocity adds white noise of σ ``velocity_std_m_s`` through ``kv, kd`` (D7).
    Returns the 3×3 covariance averaged over the ``n_steps`` phases of a period (memoised on disk: a
    pure function of its arguments, and scipy.linalg's import is a large part of ``borea sim``'s start-up).
    """
    if not 0 <= latency_steps <= n_steps:
        raise ValueError(f"latency_steps must be in [0, {n_steps}], got {latency_steps}")
    args = (g, n_steps, dt_s, white_std_m, gm_std_m, gm_tau_s, accel_std_m_s2, accel_tau_s, tilt_gain_rad_s,
            gravity_m_s2, latency_steps, velocity_std_m_s)
    return _memo_matrix("position_error_covariance", args, lambda: _position_error_covariance(*args))


def _position_error_covariance(g: PredictorGains, n_steps: int, dt_s: float, white_std_m: float,
                               gm_std_m: float, gm_tau_s: float, accel_std_m_s2: float, accel_tau_s: float,
                               tilt_gain_rad_s: float, gravity_m_s2: float, latency_steps: int,
                               velocity_std_m_s: float = 0.0) -> Mat:
    T = dt_s
    phi_a = math.exp(-T / accel_tau_s)
    q_a = (accel_std_m_s2 * T * T) ** 2 * (1.0 - phi_a * phi_a)
    phi_b = math.exp(-n_steps * T / gm_tau_s)
    q_b = gm_std_m ** 2 * (1.0 - phi_b * phi_b)
    # one control step without a measurement (C3): the embedded model open loop, p frozen
    F = np.eye(7)
    F[6, 6] = 1.0 - tilt_gain_rad_s * T if tilt_gain_rad_s > 0.0 else 0.0  # 0: the state stays 0
    F[6, 2] = tilt_gain_rad_s * T / (gravity_m_s2 * T * T)
    F[0, 1] = 1.0
    F[1, 2] = 1.0
    F[2, 4] = phi_a - 1.0
    F[4, 4] = phi_a
    # ... with the measurement e = ε_z + b + n (eqs. 23, C4)
    H = np.array([1.0, 0, 0, 0, 0, 1.0, 0])
    K = np.array([0.0, -g.l0, 0.0, 1.0, 0.0, 0.0, 0.0])   # where e enters: v̂ += l0 e, p += e
    Fm = F + np.outer(K, H)
    Fm[1, 3] -= g.m0
    Fm[2, 3] -= g.m1
    Fm[3, 3] = 1.0 - g.beta
    Fm[5, 5] = phi_b
    G = np.array([0.0, 0, 1.0, 0, 1.0, 0, 0])  # the acceleration drive enters a and ε_d = a − d̂
    Qa = q_a * np.outer(G, G)
    Qm = Qa + white_std_m ** 2 * np.outer(K, K)
    Qm[5, 5] += q_b
    if g.kv > 0.0:  # (D7) the velocity-aided step: ẑ += lz e, v̂ += kv e_v, d̂ += kd e_v, p = 0
        Kz = np.array([-g.lz, 0.0, 0, 0, 0, 0, 0])
        Kv = np.array([0.0, -g.kv, -g.kd, 0, 0, 0, 0])
        Fm = F.copy()
        Fm[0, 0] -= g.lz
        Fm[0, 5] = -g.lz
        Fm[1, 1] -= g.kv
        Fm[2, 1] = -g.kd
        Fm[3, :] = 0.0
        Fm[5, 5] = phi_b
        sv = velocity_std_m_s * T
        Qm = Qa + white_std_m ** 2 * np.outer(Kz, Kz) + sv * sv * np.outer(Kv, Kv)
        Qm[5, 5] += q_b
    # lifted over one period (C5): measurement step, then n−1 open-loop steps
    Phi, Q = Fm, Qm
    for _ in range(n_steps - 1):
        Phi, Q = F @ Phi, F @ Q @ F.T + Qa
    P = _lyapunov(Phi, Q)  # (C6), at the measurement step, before its correction
    S = np.diag([1.0, 1.0 / T, 1.0])
    idx = np.ix_((0, 1, 6), (0, 1, 6))
    acc = np.zeros((3, 3))
    # (C7): an estimate is published every step; k steps after a fix's time of validity it includes the
    # fix (rewind–replay) once k >= latency_steps (and the correction acts from the step after it)
    with_fix, open_loop = P, P
    for k in range(n_steps):
        Pk = with_fix if k >= max(latency_steps, 1) else open_loop
        acc += S @ Pk[idx] @ S
        with_fix = (Fm if k == 0 else F) @ with_fix @ (Fm if k == 0 else F).T + (Qm if k == 0 else Qa)
        open_loop = F @ open_loop @ F.T + Qa
    return 0.5 * (acc + acc.T) / n_steps


def attitude_error_covariance(g: AttitudePredictorGains, dt_s: float, *, angle_std: float,
                              rate_std_rad_s: float) -> Mat:
    """Error covariance of ``(angle, rate rad/s)`` of predictor (25), both measured every step (C8)."""
    args = (g, dt_s, angle_std, rate_std_rad_s)
    return _memo_matrix("attitude_error_covariance", args, lambda: _attitude_error_covariance(*args))


def _attitude_error_covariance(g: AttitudePredictorGains, dt_s: float, angle_std: float,
                               rate_std_rad_s: float) -> Mat:
    A = attitude_predictor_error_matrix(g)
    L = np.array([[0.0, 0.0], [g.m0, g.l0], [g.m1, 0.0]])
    R = np.diag([angle_std ** 2, (rate_std_rad_s * dt_s) ** 2])
    P = _lyapunov(A, L @ R @ L.T)
    S = np.diag([1.0, 1.0 / dt_s])
    return S @ P[:2, :2] @ S


def predictor_covariance(cfg) -> OdometryCovariance:
    """The odometry covariance of the navigation of ``cfg`` (a :class:`borea_sim.sim_config.SimConfig`)."""
    from borea_sim.plant.wind import turbulence_sigma_tau

    nav, T = cfg.gnc.navigation, cfg.gnc.timing.control_dt_s
    n = round(nav.position_measurement_period_s / T)
    gps = cfg.sensors.gps
    latency = min(n, math.ceil(gps.latency_s / T - 1e-9))  # control steps from validity to use
    gm = gps.correlated_std_enu_m
    white = gps.white_std_enu_m
    env = cfg.environment
    k_drag = cfg.gnc.guidance.wind_envelope.drag_rate_per_s
    if env.wind.enabled and env.wind.turbulence.enabled:
        sigma_w, tau_w = turbulence_sigma_tau(env.wind.turbulence)
    else:
        sigma_w, tau_w = np.zeros(3), np.ones(3)
    # (C1): in the rotor plane a = k v_turb (rotor drag); along the thrust axis only the parasitic drag
    # a = ρ C_dA |w| w / (2 m), whose std for a zero-mean Gaussian w is ρ C_dA √3 σ_w² / (2 m)
    sigma_w = np.asarray(sigma_w, dtype=float)
    veh = cfg.vehicle
    accel_std = np.array([k_drag * sigma_w[0], k_drag * sigma_w[1],
                          env.air_density_kg_m3 * veh.parasitic_drag_area_m2[2] * math.sqrt(3.0)
                          * sigma_w[2] ** 2 / (2.0 * veh.mass_kg)])
    from borea_sim.design.bandwidth import aided_gains, design_for_fix  # (B2) imports this module

    # the gains navigation flies: rule (B2) at the accuracy the receiver reports (docs/gnc.md §3.5), and the
    # velocity-aided ones where the receiver's Doppler velocity estimates the velocity better (§3.6)
    bound = nav.max_velocity_error_std_m_s
    flown = []
    for eig, fix_std, dop_std, vert in (
            (nav.horizontal_eigenvalues, gps.horizontal_std_m, gps.velocity_std_m_s[0], False),
            (nav.vertical_eigenvalues, gps.vertical_std_m, gps.velocity_std_m_s[1], True)):
        d = design_for_fix(tuple(eig), n, T, fix_std, bound)
        flown.append(aided_gains(d, d.gains, tuple(nav.velocity_aided_eigenvalues), n, T, fix_std, dop_std,
                                 nav.velocity_aided_min_position_rad_s,
                                 vert and not nav.velocity_aided_vertical_at_full_bandwidth)[0])
    gh, gz = flown
    gains = (gh, gh, gz)
    vel_std = (gps.velocity_std_m_s[0], gps.velocity_std_m_s[0], gps.velocity_std_m_s[1])
    ahrs = nav.ahrs
    # (C10) the tilt error from the predictors' disturbance error is the hover-gated fallback's; the receiver
    # gives Doppler velocity, so the filter's gravity reference is the GNSS velocity change (docs/gnc.md §3
    # item 6), whose white noise σ_v leaves a tilt error of σ ≈ k_a σ_v / g (V2)
    aided = gps.velocity_accuracy_m_s > 0.0
    pos = [position_error_covariance(gains[i], n, T, white_std_m=float(white[i]), gm_std_m=float(gm[i]),
                                     gm_tau_s=gps.correlation_time_s, accel_std_m_s2=float(accel_std[i]),
                                     accel_tau_s=float(tau_w[i]),
                                     tilt_gain_rad_s=ahrs.accel_gain_rad_s if i < 2 and not aided else 0.0,
                                     gravity_m_s2=env.gravity_m_s2, latency_steps=latency,
                                     velocity_std_m_s=float(vel_std[i]) if gains[i].kv > 0.0 else 0.0)
           for i in range(3)]
    imu = cfg.sensors.imu
    n_g = imu.gyro.noise_density
    rate_std = n_g / math.sqrt(T)  # the mean of the IMU samples of one step (C8)
    # (C9) complementary filter: angle error of gyro white noise under a first-order correction k
    tilt_std = n_g / math.sqrt(2.0 * ahrs.accel_gain_rad_s)
    yaw_std = n_g / math.sqrt(2.0 * ahrs.mag_gain_rad_s)
    att = attitude_error_covariance(attitude_predictor_gains(nav.attitude_eigenvalues), T,
                                    angle_std=tilt_std, rate_std_rad_s=rate_std)
    spin = attitude_error_covariance(attitude_predictor_gains(nav.spin_eigenvalues), T,
                                     angle_std=yaw_std, rate_std_rad_s=rate_std)
    # (C11) the heading reference's residual hard iron: a constant per flight, passed at DC gain 1
    site = cfg.site
    b_h = site.magnetic_intensity_T * math.cos(math.radians(site.magnetic_inclination_deg))
    yaw_bias_var = (cfg.sensors.magnetometer.hard_iron_std_T / b_h) ** 2
    pose = np.zeros((6, 6))
    twist = np.zeros((6, 6))
    for i in range(3):
        pose[i, i], twist[i, i] = pos[i][0, 0], pos[i][1, 1]
    # (C12) an accelerometer offset b tilts the gravity reference by b/g (unobservable in hover)
    tilt_bias_var = (imu.accel.turn_on_bias_std / env.gravity_m_s2) ** 2
    if aided:
        tilt_bias_var += (ahrs.accel_gain_rad_s * gps.velocity_std_m_s[0] / env.gravity_m_s2) ** 2  # (V2)
    # roll (about L x) follows the north axis' tilt reference, pitch the east axis' (C10)
    roll_var = att[0, 0] + pos[1][2, 2] + tilt_bias_var
    pitch_var = att[0, 0] + pos[0][2, 2] + tilt_bias_var
    # (C13) a tilt error δ turns the measured field's horizontal part by δ tan(I) (I: inclination)
    tan_i = math.tan(math.radians(site.magnetic_inclination_deg))
    yaw_var = spin[0, 0] + yaw_bias_var + tan_i ** 2 * 0.5 * (roll_var + pitch_var - 2.0 * att[0, 0])
    for i, var, c in ((3, roll_var, att), (4, pitch_var, att), (5, yaw_var, spin)):
        pose[i, i], twist[i, i] = var, c[1, 1]
    return OdometryCovariance(pose, twist)
