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

Pure functions of the configuration; the odometry covariance of a configuration, computed once per node, is
:func:`borea_sim.design.odometry.predictor_covariance`.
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
)

__all__ = ["OdometryCovariance", "attitude_error_covariance", "position_error_covariance"]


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
