"""The cascaded-PID baseline, structured as PX4's multicopter stack (issue 9 §5; docs/gnc.md §7).

Per control step (20 ms, like EMC; PX4 runs its rate loop at the gyro rate, see docs/gnc.md §7):

1. **position P** (L frame): ``v_sp = v_r + K_x (r_r − r̂)`` (``K_z`` vertically);
2. **velocity PID** with feed-forward: ``a_sp = a_r + K_v (v_sp − v̂) + I_v`` — the guidance
   reference acceleration ``a_r`` is the feed-forward; the integrator has PX4's anti-windup (conditional
   vertically, tracking back-calculation horizontally, Rundqwist 1990) and a clamp; no velocity D
   (PX4's acts on a noisy acceleration estimate);
3. **thrust vector → attitude setpoint**: ``F/m = a_sp + g e3`` with vertical priority within the
   thrust envelope of EMC (:func:`~borea_sim.control.emc.thrust_envelope`) and the tilt limit
   (``control.max_tilt_deg``); the desired body z is ``F/|F|``, the desired heading the reference yaw,
   the collective thrust ``m |F/m|``;
4. **attitude P on the quaternion error**, tilt-prioritised (Brescianini, Hehn & D'Andrea 2013, the form
   PX4's ``AttitudeControl`` uses): the reduced attitude that only tilts the current body z onto the
   desired one, blended with the full desired attitude by the yaw weight ``K_ψ/K_q``, error
   ``e = 2 sgn(q_e,w) vec(q_e)``, ``q_e = q̂⁻¹ ⊗ q_d``, rate setpoint ``ω_sp = K_q e`` (limited);
5. **body-rate PID**: ``ω̇_c = K_ω (ω_sp − ω̂) + I_ω − K_d d(ω̂)/dt`` (derivative on the measurement,
   low-passed; integrator frozen while the dispatch saturates, clamped); torque ``M = J ω̇_c``;
6. the **same dispatching, reaction-torque correction and rotor-command inversion** as EMC
   (:class:`~borea_sim.control.actuation.RotorActuation`).

Only navigation's estimate is read (position, velocity, attitude quaternion, body rate) — never truth,
and none of the EMC disturbance estimates: the integrators reject disturbances. To navigation it reports
what it commands in the embedded models' terms (:class:`~borea_sim.signals.EmcCommand`): ``a``,
``u_z = a cos φ cos θ − g``, and the tilt/spin accelerations its torque produces through (5), (7), (10).

Gains: :mod:`borea_sim.design.pid_design` — EMC's control eigenvalues plus the integrators'.

The whole step is one numba kernel, :func:`pid_step`, on floats and flat arrays (constants :data:`LAW`,
loop state :data:`STATE`); :class:`PidController` is its Python shell.
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import hypot, py_max, py_min
from borea_sim.config import ConfigError
from borea_sim.control.actuation import ACT, RotorActuation, actuate, rotor_momentum_of
from borea_sim.control.base import COMMAND, ESTIMATE, REFERENCE, emc_command, pack_estimate, pack_reference
from borea_sim.control.dispatch import WRENCH
from borea_sim.control.emc import thrust_envelope
from borea_sim.design.pid_design import PlacementError, place_horizontal, place_vertical, place_yaw
from borea_sim.gnc_params import ControlParams
from borea_sim.layout import Layout
from borea_sim.maths.arrays import V3, Vec
from borea_sim.maths.frames import euler123_of, quat_matrix_entries
from borea_sim.maths.kinematics import (
    acceleration_from_torque_of,
    euler_accelerations_from_body_of,
    euler_rates_of,
    tilt_accelerations_of,
)
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

__all__ = ["LAW", "STATE", "PidController", "attitude_error", "attitude_error_of", "attitude_from_thrust",
           "attitude_from_thrust_of", "pid_step"]

Q = tuple[float, float, float, float]

#: The law's constants (:attr:`PidController._law`): gravity, the thrust envelope, ``tan`` of the tilt
#: limit, the position and velocity gains (horizontal, vertical), the velocity integrators' gains, the
#: anti-windup gain and the integrator limit, the yaw weight, the attitude gain, the rate limits (B), the
#: derivative filter gain, the rate integrators' limit, the derivative gain, the rate and rate-integrator
#: gains (B), the jerk/snap feed-forward switch (1/0).
LAW = Layout("PidLaw", g=1, a_min=1, a_max=1, tan_tilt=1, k_x=1, k_xz=1, k_v=1, k_vz=1, k_iv=1, k_ivz=1,
             arw=1, vel_lim=1, yaw_weight=1, k_q=1, w_max=3, d_gain=1, rate_lim=1, rate_d=1, k_rate=3,
             k_irate=3, ff=1)
#: The loop state (:attr:`PidController._state`): velocity integrators (L), rate integrators (B), the
#: filtered rate derivative, the last body rate, whether there is one (1/0), whether the last dispatch
#: saturated (1/0).
STATE = Layout("PidState", i_vel=3, i_rate=3, d_rate=3, w_prev=3, has_prev=1, saturated=1)


@njit
def _qmul(a: Q, b: Q) -> Q:
    """Hamilton product ``a ⊗ b`` (same as :func:`borea_sim.maths.frames.quat_multiply`, on floats)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@njit
def _qconj(q: Q) -> Q:
    return q[0], -q[1], -q[2], -q[3]


@njit
def _qnorm(q: Q) -> Q:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return q[0] / n, q[1] / n, q[2] / n, q[3] / n


@njit
def _body_z(q: Q) -> V3:
    """Third column of ``R_LB(q)``: the body thrust axis b3 in L."""
    w, x, y, z = q
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)


def attitude_from_thrust(z_d: V3, yaw: float) -> Q:
    """Body-to-L quaternion with body z along the unit vector ``z_d`` and heading ``yaw`` (ENU, about l3).

    ``x_d = normalise(y_c × z_d)``, ``y_d = z_d × x_d`` with ``y_c = (−sin ψ, cos ψ, 0)``; the matrix
    ``[x_d y_d z_d]`` → quaternion (Shepperd), ``w ≥ 0`` (:func:`attitude_from_thrust_of`).
    """
    return attitude_from_thrust_of(z_d[0], z_d[1], z_d[2], yaw)  # type: ignore[no-any-return]


@njit
def attitude_from_thrust_of(zx: float, zy: float, zz: float, yaw: float) -> Q:
    """:func:`attitude_from_thrust` of ``z_d = (zx, zy, zz)`` on floats."""
    yc = (-math.sin(yaw), math.cos(yaw), 0.0)
    xx, xy, xz = yc[1] * zz - yc[2] * zy, yc[2] * zx - yc[0] * zz, yc[0] * zy - yc[1] * zx
    n = math.sqrt(xx * xx + xy * xy + xz * xz)
    xx, xy, xz = xx / n, xy / n, xz / n
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    # R = [[xx, yx, zx], [xy, yy, zy], [xz, yz, zz]]
    tr = xx + yy + zz
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (yz - zy) / s, (zx - xz) / s, (xy - yx) / s)
    elif xx > yy and xx > zz:
        s = 2.0 * math.sqrt(1.0 + xx - yy - zz)
        q = ((yz - zy) / s, 0.25 * s, (yx + xy) / s, (zx + xz) / s)
    elif yy > zz:
        s = 2.0 * math.sqrt(1.0 + yy - xx - zz)
        q = ((zx - xz) / s, (yx + xy) / s, 0.25 * s, (zy + yz) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + zz - xx - yy)
        q = ((xy - yx) / s, (zx + xz) / s, (zy + yz) / s, 0.25 * s)
    q = _qnorm(q)
    return q if q[0] >= 0.0 else (-q[0], -q[1], -q[2], -q[3])


def attitude_error(q: Q, q_d: Q, yaw_weight: float) -> V3:
    """Tilt-prioritised attitude error in B, ``2 sgn(w) vec(q_e)`` (≈ the rotation vector q → q_d).

    The reduced desired attitude ``q_red`` tilts the current body z onto the desired one by the
    shortest rotation (no yaw); the yaw part ``q_mix = q_red⁻¹ ⊗ q_d`` (a rotation about the desired
    body z) is applied only by the fraction ``yaw_weight`` of its angle, so a yaw error never costs tilt
    authority (Brescianini et al. 2013). ``yaw_weight = 1`` gives the plain quaternion error
    (:func:`attitude_error_of`).
    """
    return attitude_error_of(q[0], q[1], q[2], q[3], q_d[0], q_d[1], q_d[2], q_d[3],  # type: ignore[no-any-return]
                             yaw_weight)


@njit
def attitude_error_of(qw: float, qx: float, qy: float, qz: float, dw: float, dx: float, dy: float, dz: float,
                      yaw_weight: float) -> V3:
    """:func:`attitude_error` of ``q = (qw, qx, qy, qz)`` and ``q_d = (dw, dx, dy, dz)`` on floats."""
    q = (qw, qx, qy, qz)
    q_d = (dw, dx, dy, dz)
    e_z, e_zd = _body_z(q), _body_z(q_d)
    c = e_z[0] * e_zd[0] + e_z[1] * e_zd[1] + e_z[2] * e_zd[2]
    ax = e_z[1] * e_zd[2] - e_z[2] * e_zd[1]
    ay = e_z[2] * e_zd[0] - e_z[0] * e_zd[2]
    az = e_z[0] * e_zd[1] - e_z[1] * e_zd[0]
    # half-way quaternion of the shortest rotation e_z → e_zd, applied in L; thrust axis opposite to
    # the desired one: full attitude control
    q_red = q_d if 1.0 + c < 1e-9 else _qmul(_qnorm((1.0 + c, ax, ay, az)), q)
    m = _qmul(_qconj(q_red), q_d)
    if m[0] < 0.0:
        m = (-m[0], -m[1], -m[2], -m[3])
    mw = py_min(1.0, py_max(-1.0, m[0]))
    mz = py_min(1.0, py_max(-1.0, m[3]))
    q_yaw = (math.cos(yaw_weight * math.acos(mw)), 0.0, 0.0, math.sin(yaw_weight * math.asin(mz)))
    q_mixed = _qmul(q_red, q_yaw)
    e = _qmul(_qconj(q), q_mixed)
    s = 2.0 if e[0] >= 0.0 else -2.0
    return s * e[1], s * e[2], s * e[3]


@njit
def pid_step(law: Vec, act: Vec, state: Vec, est: Vec, ref: Vec, omega: Vec, omega_next: Vec, target: Vec,
             normalized: Vec, demand: Vec, out: Vec) -> int:
    """One armed, flying PID step (steps 1–6 of the module docstring).

    ``law`` the constants (:data:`LAW`), ``act`` the actuation's
    (:data:`~borea_sim.control.actuation.ACT`), ``state`` the loop state (:data:`STATE`, updated in
    place), the estimate ``est`` and the reference ``ref`` (:data:`~borea_sim.control.base.ESTIMATE`,
    :data:`~borea_sim.control.base.REFERENCE`: L frame; the reference's horizontal jerk and snap are the
    feed-forward of step 4), ``omega`` the rotor-speed model. Outputs as
    :func:`~borea_sim.control.emc.emc_step`: ``omega_next``, ``target``, ``normalized``, ``demand``
    and ``out`` (:data:`~borea_sim.control.base.COMMAND`, without ``tilt_limited``).
    Returns :func:`~borea_sim.control.actuation.actuate`'s status (−1: non-finite demand).
    """
    E, R, S, C = ESTIMATE, REFERENCE, STATE, COMMAND
    T, g = act[ACT.T], law[LAW.g]
    a_min, a_max = law[LAW.a_min], law[LAW.a_max]
    qw, qx, qy, qz = est[E.quat], est[E.quat + 1], est[E.quat + 2], est[E.quat + 3]
    wx, wy, wz = est[E.omega], est[E.omega + 1], est[E.omega + 2]
    ref_jx, ref_jy = ref[R.jerk_xy], ref[R.jerk_xy + 1]
    ref_sx, ref_sy = ref[R.snap_xy], ref[R.snap_xy + 1]
    # 1.-2. position P, velocity PI with acceleration feed-forward (L frame)
    k_pos = (law[LAW.k_x], law[LAW.k_x], law[LAW.k_xz])
    k_vel = (law[LAW.k_v], law[LAW.k_v], law[LAW.k_vz])
    k_ivel = (law[LAW.k_iv], law[LAW.k_iv], law[LAW.k_ivz])
    e_v = np.empty(3)
    a_sp = np.empty(3)
    for i in range(3):
        v_sp = ref[R.velocity + i] + k_pos[i] * (ref[R.position + i] - est[E.position + i])
        e_v[i] = v_sp - est[E.velocity + i]
        a_sp[i] = ref[R.acceleration + i] + k_vel[i] * e_v[i] + state[S.i_vel + i]
    # 3. thrust vector: vertical priority, tilt limit, thrust envelope
    f_z_raw = a_sp[2] + g
    f_z = py_min(py_max(f_z_raw, a_min), a_max)
    h_max = py_min(f_z * law[LAW.tan_tilt], math.sqrt(py_max(a_max * a_max - f_z * f_z, 0.0)))
    n_h = hypot(a_sp[0], a_sp[1])
    scale = h_max / n_h if n_h > h_max else 1.0
    f_x, f_y = a_sp[0] * scale, a_sp[1] * scale
    # anti-windup: vertical conditional integration, horizontal tracking (gain 2/K_v, as PX4)
    if (f_z_raw > a_max and e_v[2] > 0.0) or (f_z_raw < a_min and e_v[2] < 0.0):
        e_v[2] = 0.0
    arw = law[LAW.arw]
    e_v[0] -= arw * (a_sp[0] - f_x)
    e_v[1] -= arw * (a_sp[1] - f_y)
    lim = law[LAW.vel_lim]
    for i in range(3):
        state[S.i_vel + i] = py_min(py_max(state[S.i_vel + i] + k_ivel[i] * e_v[i] * T, -lim), lim)
    a = math.sqrt(f_x * f_x + f_y * f_y + f_z * f_z)
    n_x, n_y, n_z = f_x / a, f_y / a, f_z / a
    dw, dx, dy, dz = attitude_from_thrust_of(n_x, n_y, n_z, ref[R.yaw])
    # 4. attitude P on the tilt-prioritised quaternion error, with EMC's jerk/snap feed-forward (P1-P2):
    # the thrust axis n = F/|F| turns at n x j/|F| and accelerates at n x s/|F| (L), read in B through
    # the estimate's R_LB^T; dropped while the thrust vector is clipped, as EMC drops it (W10)
    e_q = attitude_error_of(qw, qx, qy, qz, dw, dx, dy, dz, law[LAW.yaw_weight])
    k_q = law[LAW.k_q]
    w = (wx, wy, wz)
    w_ff = np.zeros(3)
    wd_ff = np.zeros(3)
    if law[LAW.ff] != 0.0 and scale == 1.0 and f_z == f_z_raw:
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_matrix_entries(qw, qx, qy, qz)
        ox, oy, oz = -n_z * ref_jy / a, n_z * ref_jx / a, (n_x * ref_jy - n_y * ref_jx) / a
        w_ff[0] = r00 * ox + r10 * oy + r20 * oz
        w_ff[1] = r01 * ox + r11 * oy + r21 * oz
        w_ff[2] = r02 * ox + r12 * oy + r22 * oz
        ox, oy, oz = -n_z * ref_sy / a, n_z * ref_sx / a, (n_x * ref_sy - n_y * ref_sx) / a
        wd_ff[0] = r00 * ox + r10 * oy + r20 * oz
        wd_ff[1] = r01 * ox + r11 * oy + r21 * oz
        wd_ff[2] = r02 * ox + r12 * oy + r22 * oz
    # 5. body-rate PID, derivative on the measurement, integrator frozen while saturated
    if state[S.has_prev] != 0.0:
        d_gain = law[LAW.d_gain]
        for i in range(3):
            state[S.d_rate + i] += d_gain * ((w[i] - state[S.w_prev + i]) / T - state[S.d_rate + i])
    state[S.w_prev] = wx
    state[S.w_prev + 1] = wy
    state[S.w_prev + 2] = wz
    state[S.has_prev] = 1.0
    lim = law[LAW.rate_lim]
    rate_d = law[LAW.rate_d]
    frozen = state[S.saturated] != 0.0
    torque = np.empty(3)
    for i in range(3):
        w_max = law[LAW.w_max + i]
        w_sp = py_min(py_max(k_q * e_q[i] + w_ff[i], -w_max), w_max)
        e_w = w_sp - w[i]
        wdot_c = law[LAW.k_rate + i] * e_w + state[S.i_rate + i] - rate_d * state[S.d_rate + i] + wd_ff[i]
        if not frozen:
            state[S.i_rate + i] = py_min(py_max(state[S.i_rate + i] + law[LAW.k_irate + i] * e_w * T, -lim),
                                         lim)
        torque[i] = act[ACT.J + i] * wdot_c
    # 6. the same dispatching and rotor-command inversion as EMC
    h_r = rotor_momentum_of(act, omega)
    status = actuate(act, act[ACT.mass] * a, torque[0], torque[1], torque[2], omega, omega_next, target,
                     normalized, demand)
    if status < 0:
        return status
    state[S.saturated] = 1.0 if status > 0 else 0.0
    if status > 0:  # desaturated: the embedded models integrate the collective the rotors were given
        a = demand[WRENCH.thrust] / act[ACT.mass]
    # what this command does in the embedded models' terms (navigation's propagation input)
    phi, theta, psi = euler123_of(qw, qx, qy, qz)
    dphi, dtheta, dpsi = euler_rates_of(theta, psi, wx, wy, wz)
    wdx, wdy, wdz = acceleration_from_torque_of(act[ACT.J], act[ACT.J + 1], act[ACT.J + 2], wx, wy, wz,
                                                torque[0], torque[1], torque[2], h_r)
    ddphi, ddtheta, ddpsi = euler_accelerations_from_body_of(theta, psi, dphi, dtheta, dpsi, wdx, wdy, wdz)
    q_ddx, q_ddy = tilt_accelerations_of(phi, theta, dphi, dtheta, ddphi, ddtheta)
    out[C.a] = a
    out[C.u_z] = a * math.cos(phi) * math.cos(theta) - g
    out[C.tilt_accel] = q_ddx
    out[C.tilt_accel + 1] = q_ddy
    out[C.spin_accel] = ddpsi
    return status


class PidController(RotorActuation):
    """Cascaded-PID control unit of one vehicle (satisfies :class:`borea_sim.control.base.Controller`).

    The step's constants are packed for :func:`pid_step` at construction: build a new unit to change them.
    """

    def __init__(self, params: ControlParams, vehicle: VehicleParams, gravity_m_s2: float,
                 control_dt_s: float) -> None:
        super().__init__(vehicle, control_dt_s)
        pid = params.pid
        if pid is None:
            raise ConfigError("gnc.yaml: control.pid section missing (the pid control law needs it)")
        T, g = control_dt_s, gravity_m_s2
        self.params, self.pid, self.g = params, pid, g
        try:
            self.h = place_horizontal(params.horizontal_eigenvalues,
                                      (pid.velocity_integrator_eigenvalue, pid.rate_integrator_eigenvalue),
                                      None, T, g)
            self.v = place_vertical(params.vertical_eigenvalues, pid.velocity_integrator_eigenvalue, T)
            self.yaw = place_yaw(params.spin_eigenvalues, pid.yaw_rate_integrator_eigenvalue, None, T)
        except PlacementError as exc:
            raise ConfigError(f"gnc.yaml: control.pid: {exc}") from None
        self.yaw_weight = min(1.0, self.yaw.k_p_outer / self.h.k_q)
        self.a_min, self.a_max = thrust_envelope(params, vehicle)
        self.tan_tilt = math.tan(math.radians(params.max_tilt_deg))
        # roll/pitch rate gain: the placed K_ω scaled for margin against the actuator's delay, which the
        # design model leaves out (docs/gnc.md §5.1, eq. R6; config control.pid.rate_gain_scale)
        k_w = self.h.k_w * pid.rate_gain_scale
        self.k_rate = (k_w, k_w, self.yaw.k_p)
        self.ki_rate = (self.h.k_iw, self.h.k_iw, self.yaw.k_i)
        self._d_gain = 1.0 - math.exp(-2.0 * math.pi * pid.rate_d_cutoff_hz * T)
        #: constants of :func:`pid_step` (:data:`LAW`), fixed at construction
        self._law = np.zeros(LAW.size)
        law = self._law
        law[LAW.g], law[LAW.a_min], law[LAW.a_max] = g, self.a_min, self.a_max
        law[LAW.tan_tilt] = self.tan_tilt
        law[LAW.k_x], law[LAW.k_xz] = self.h.k_x, self.v.k_p_outer
        law[LAW.k_v], law[LAW.k_vz] = self.h.k_v, self.v.k_p
        law[LAW.k_iv], law[LAW.k_ivz], law[LAW.arw] = self.h.k_iv, self.v.k_i, 2.0 / self.h.k_v
        law[LAW.vel_lim], law[LAW.yaw_weight] = pid.velocity_integrator_limit_m_s2, self.yaw_weight
        law[LAW.k_q] = self.h.k_q
        law[LAW.slice("w_max")] = pid.max_rate_rad_s
        law[LAW.d_gain], law[LAW.rate_lim] = self._d_gain, pid.rate_integrator_limit_rad_s2
        law[LAW.rate_d] = pid.rate_d
        law[LAW.ff] = 1.0 if pid.jerk_snap_feedforward else 0.0
        law[LAW.slice("k_rate")] = self.k_rate
        law[LAW.slice("k_irate")] = self.ki_rate
        self._state = np.zeros(STATE.size)
        self._est = np.zeros(ESTIMATE.size)
        self._ref = np.zeros(REFERENCE.size)
        self._out = np.zeros(COMMAND.size)

    # the loop state as lists (views of the kernel's state vector)
    @property
    def i_vel(self) -> list[float]:
        """Velocity integrators, m/s², L."""
        return self._state[STATE.slice("i_vel")].tolist()  # type: ignore[no-any-return]

    @property
    def i_rate(self) -> list[float]:
        """Rate integrators, rad/s², B."""
        return self._state[STATE.slice("i_rate")].tolist()  # type: ignore[no-any-return]

    @property
    def d_rate(self) -> list[float]:
        """Low-passed ``d(ω̂)/dt``, rad/s²."""
        return self._state[STATE.slice("d_rate")].tolist()  # type: ignore[no-any-return]

    def _reset_loops(self) -> None:
        self._state[:] = 0.0   # integrators, derivative filter, no previous rate, not saturated

    def reset(self) -> None:
        super().reset()
        self._reset_loops()

    def _on_idle(self) -> None:
        self._reset_loops()          # landed: PX4 resets its integrators too

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """One armed, flying control step at ``nav.stamp_ns`` (idle: :meth:`RotorActuation.update`):
        :func:`pid_step`."""
        old = self.omega_model
        new, target, normalized = np.empty(4), np.empty(4), np.empty(4)
        est, rf = pack_estimate(nav, self._est), pack_reference(ref, self._ref)
        status = pid_step(self._law, self._act, self._state, est, rf, old, new, target, normalized,
                          self._demand, self._out)
        cmd = self._commit(nav.stamp_ns, status, old, new, target, normalized)
        return cmd, emc_command(nav.stamp_ns, self._out)
