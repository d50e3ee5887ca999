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

Gains: :mod:`borea_sim.control.pid_design` — EMC's control eigenvalues plus the integrators'.
"""

from __future__ import annotations

import math

from borea_sim.config import ConfigError
from borea_sim.control.actuation import RotorActuation
from borea_sim.control.emc import thrust_envelope
from borea_sim.control.feedback_linearisation import (
    acceleration_from_torque,
    euler_accelerations_from_body,
    euler_rates,
    tilt_accelerations,
)
from borea_sim.control.pid_design import PlacementError, place_horizontal, place_vertical, place_yaw
from borea_sim.frames import quat_to_euler123
from borea_sim.gnc_params import ControlParams
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

__all__ = ["PidController", "attitude_error", "attitude_from_thrust"]

Q = tuple[float, float, float, float]
V3 = tuple[float, float, float]


def _qmul(a: Q, b: Q) -> Q:
    """Hamilton product ``a ⊗ b`` (same as :func:`borea_sim.frames.quat_multiply`, on floats)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def _qconj(q: Q) -> Q:
    return q[0], -q[1], -q[2], -q[3]


def _qnorm(q: Q) -> Q:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return q[0] / n, q[1] / n, q[2] / n, q[3] / n


def _body_z(q: Q) -> V3:
    """Third column of ``R_LB(q)``: the body thrust axis b3 in L."""
    w, x, y, z = q
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)


def attitude_from_thrust(z_d: V3, yaw: float) -> Q:
    """Body-to-L quaternion with body z along the unit vector ``z_d`` and heading ``yaw`` (ENU, about l3).

    ``x_d = normalise(y_c × z_d)``, ``y_d = z_d × x_d`` with ``y_c = (−sin ψ, cos ψ, 0)``; the matrix
    ``[x_d y_d z_d]`` → quaternion (Shepperd), ``w ≥ 0``.
    """
    yc = (-math.sin(yaw), math.cos(yaw), 0.0)
    zx, zy, zz = z_d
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
    authority (Brescianini et al. 2013). ``yaw_weight = 1`` gives the plain quaternion error.
    """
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
    mw = min(1.0, max(-1.0, m[0]))
    mz = min(1.0, max(-1.0, m[3]))
    q_yaw = (math.cos(yaw_weight * math.acos(mw)), 0.0, 0.0, math.sin(yaw_weight * math.asin(mz)))
    q_mixed = _qmul(q_red, q_yaw)
    e = _qmul(_qconj(q), q_mixed)
    s = 2.0 if e[0] >= 0.0 else -2.0
    return s * e[1], s * e[2], s * e[3]


class PidController(RotorActuation):
    """Cascaded-PID control unit of one vehicle (satisfies :class:`borea_sim.control.base.Controller`)."""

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
        self._reset_loops()

    def _reset_loops(self) -> None:
        self.i_vel = [0.0, 0.0, 0.0]     # velocity integrators, m/s², L
        self.i_rate = [0.0, 0.0, 0.0]    # rate integrators, rad/s², B
        self.d_rate = [0.0, 0.0, 0.0]    # low-passed d(ω̂)/dt, rad/s²
        self._w_prev: V3 | None = None
        self._saturated = False

    def reset(self) -> None:
        super().reset()
        self._reset_loops()

    def _on_idle(self) -> None:
        self._reset_loops()          # landed: PX4 resets its integrators too

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """One armed, flying control step at ``nav.stamp_ns`` (idle: :meth:`RotorActuation.update`)."""
        T, g = self.T, self.g
        stamp = nav.stamp_ns
        h, v, pid = self.h, self.v, self.pid
        # 1.-2. position P, velocity PI with acceleration feed-forward (L frame)
        k_pos = (h.k_x, h.k_x, v.k_p_outer)
        k_vel = (h.k_v, h.k_v, v.k_p)
        k_ivel = (h.k_iv, h.k_iv, v.k_i)
        e_v = [0.0, 0.0, 0.0]
        a_sp = [0.0, 0.0, 0.0]
        for i in range(3):
            v_sp = ref.velocity_m_s[i] + k_pos[i] * (ref.position_m[i] - nav.position_m[i])
            e_v[i] = v_sp - nav.velocity_m_s[i]
            a_sp[i] = ref.acceleration_m_s2[i] + k_vel[i] * e_v[i] + self.i_vel[i]
        # 3. thrust vector: vertical priority, tilt limit, thrust envelope
        f_z_raw = a_sp[2] + g
        f_z = min(max(f_z_raw, self.a_min), self.a_max)
        h_max = min(f_z * self.tan_tilt, math.sqrt(max(self.a_max * self.a_max - f_z * f_z, 0.0)))
        n_h = math.hypot(a_sp[0], a_sp[1])
        scale = h_max / n_h if n_h > h_max else 1.0
        f_x, f_y = a_sp[0] * scale, a_sp[1] * scale
        # anti-windup: vertical conditional integration, horizontal tracking (gain 2/K_v, as PX4)
        if (f_z_raw > self.a_max and e_v[2] > 0.0) or (f_z_raw < self.a_min and e_v[2] < 0.0):
            e_v[2] = 0.0
        arw = 2.0 / h.k_v
        e_v[0] -= arw * (a_sp[0] - f_x)
        e_v[1] -= arw * (a_sp[1] - f_y)
        lim = pid.velocity_integrator_limit_m_s2
        for i in range(3):
            self.i_vel[i] = min(max(self.i_vel[i] + k_ivel[i] * e_v[i] * T, -lim), lim)
        a = math.sqrt(f_x * f_x + f_y * f_y + f_z * f_z)
        q_d = attitude_from_thrust((f_x / a, f_y / a, f_z / a), ref.yaw_rad)
        # 4. attitude P on the tilt-prioritised quaternion error
        q = tuple(float(c) for c in nav.orientation_wxyz)
        e_q = attitude_error(q, q_d, self.yaw_weight)  # type: ignore[arg-type]
        w_max = pid.max_rate_rad_s
        w_sp = [min(max(h.k_q * e_q[i], -w_max[i]), w_max[i]) for i in range(3)]
        # 5. body-rate PID, derivative on the measurement, integrator frozen while saturated
        w = tuple(float(c) for c in nav.angular_velocity_rad_s)
        if self._w_prev is not None:
            for i in range(3):
                self.d_rate[i] += self._d_gain * ((w[i] - self._w_prev[i]) / T - self.d_rate[i])
        self._w_prev = w  # type: ignore[assignment]
        lim = pid.rate_integrator_limit_rad_s2
        wdot_c = [0.0, 0.0, 0.0]
        for i in range(3):
            e_w = w_sp[i] - w[i]
            wdot_c[i] = self.k_rate[i] * e_w + self.i_rate[i] - pid.rate_d * self.d_rate[i]
            if not self._saturated:
                self.i_rate[i] = min(max(self.i_rate[i] + self.ki_rate[i] * e_w * T, -lim), lim)
        J = self.inertia
        torque = (J[0] * wdot_c[0], J[1] * wdot_c[1], J[2] * wdot_c[2])
        # 6. the same dispatching and rotor-command inversion as EMC
        omega = self.omega_model.tolist()
        h_r = self.rotor_momentum(omega)
        n_sat = self.saturated_steps
        cmd = self._actuate(stamp, self.vehicle.mass_kg * a, torque, omega)
        self._saturated = self.saturated_steps > n_sat
        # what this command does in the embedded models' terms (navigation's propagation input)
        phi, theta, psi = quat_to_euler123(q)
        rates = euler_rates(theta, psi, w)  # type: ignore[arg-type]
        wdot = acceleration_from_torque(J, w, torque, h_r)  # type: ignore[arg-type]
        accels = euler_accelerations_from_body(theta, psi, rates, wdot)
        tilt_acc = tilt_accelerations(phi, theta, rates, accels)
        return cmd, EmcCommand(stamp, a, a * math.cos(phi) * math.cos(theta) - g, tilt_acc, accels[2])
