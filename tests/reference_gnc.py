"""The per-step GNC arithmetic as it was written before the numba kernels (main 8fe2d08), kept as the
reference the kernels are tested against bit for bit (tests/test_control_kernels.py).

Pure Python, standard library only: each function is the former code with ``self`` replaced by the
constants it read from the controller (``c``) and explicit state. Not used by the product.
"""

from __future__ import annotations

import math

__all__ = [
    "acceleration_from_torque",
    "body_angular_acceleration",
    "euler_accelerations",
    "euler_accelerations_from_body",
    "euler_rates",
    "tilt_accelerations",
    "tilt_from_euler",
    "tilt_rate_from_body_rate",
    "torque_from_acceleration",
]

V3 = tuple[float, float, float]
Q = tuple[float, float, float, float]


def euler_rates(theta: float, psi: float, omega_B: V3) -> V3:
    """Eq. (5): ``(φ̇, θ̇, ψ̇) = A(θ) Z(ψ) ω``."""
    c, s = math.cos(psi), math.sin(psi)
    wx = c * omega_B[0] - s * omega_B[1]
    wy = s * omega_B[0] + c * omega_B[1]
    ct = math.cos(theta)
    return wx / ct, wy, omega_B[2] - math.tan(theta) * wx


def tilt_from_euler(phi: float, theta: float) -> tuple[float, float]:
    """Eq. (10): ``(q_x, q_y) = (sin φ cos θ, sin θ)``."""
    return math.sin(phi) * math.cos(theta), math.sin(theta)


def tilt_rate_from_body_rate(phi: float, theta: float, psi: float, omega_B: V3) -> tuple[float, float]:
    """Eq. (14): ``(Ω_x, Ω_y) = [[cφ, −sφ sθ], [0, cθ]] Z(ψ) (ω_x, ω_y)``."""
    c, s = math.cos(psi), math.sin(psi)
    wx = c * omega_B[0] - s * omega_B[1]
    wy = s * omega_B[0] + c * omega_B[1]
    return math.cos(phi) * wx - math.sin(phi) * math.sin(theta) * wy, math.cos(theta) * wy


def euler_accelerations(phi: float, theta: float, rates: V3, tilt_acc: tuple[float, float],
                        yaw_acc: float) -> V3:
    """``(φ̈, θ̈, ψ̈)`` that realise the tilt accelerations ``(q̈_x, q̈_y)`` and the spin acceleration."""
    dphi, dtheta, _ = rates
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    ddtheta = (tilt_acc[1] + st * dtheta * dtheta) / ct
    ddphi = (tilt_acc[0] + sp * st * ddtheta + sp * ct * (dphi * dphi + dtheta * dtheta)
             + 2.0 * cp * st * dphi * dtheta) / (cp * ct)
    return ddphi, ddtheta, yaw_acc


def body_angular_acceleration(theta: float, psi: float, rates: V3, accels: V3) -> V3:
    """``ω̇`` from Euler-angle rates and accelerations (inverse of eq. 5, differentiated)."""
    dphi, dtheta, dpsi = rates
    ddphi, ddtheta, ddpsi = accels
    st, ct = math.sin(theta), math.cos(theta)
    ws = (ct * dphi, dtheta, st * dphi + dpsi)
    dws = (ct * ddphi - st * dtheta * dphi, ddtheta, st * ddphi + ct * dtheta * dphi + ddpsi)
    c, s = math.cos(psi), math.sin(psi)
    # ω = Zᵀ ω_s ; d(Zᵀ)/dt = ψ̇ [[-s, c, 0], [-c, -s, 0], [0, 0, 0]]
    return (c * dws[0] + s * dws[1] + dpsi * (-s * ws[0] + c * ws[1]),
            -s * dws[0] + c * dws[1] + dpsi * (-c * ws[0] - s * ws[1]),
            dws[2])


def torque_from_acceleration(inertia: V3, omega_B: V3, omega_dot_B: V3, rotor_momentum_z: float) -> V3:
    """Euler's equation (7) solved for the torque: ``M = J ω̇ + ω × (J ω + h_r b3)``."""
    Jx, Jy, Jz = inertia
    wx, wy, wz = omega_B
    hx, hy, hz = Jx * wx, Jy * wy, Jz * wz + rotor_momentum_z
    return (Jx * omega_dot_B[0] + wy * hz - wz * hy,
            Jy * omega_dot_B[1] + wz * hx - wx * hz,
            Jz * omega_dot_B[2] + wx * hy - wy * hx)


# ---------------------------------------------------------------------------------- forward direction
# What a law that commands torque directly (the PID baseline) reports to navigation: the tilt and spin
# accelerations its torque produces, i.e. the inverses of the three functions above.

def acceleration_from_torque(inertia: V3, omega_B: V3, torque_B: V3, rotor_momentum_z: float) -> V3:
    """Euler's equation (7), ``ω̇ = J⁻¹ (M − ω × (J ω + h_r b3))``: the inverse of
    :func:`torque_from_acceleration`."""
    Jx, Jy, Jz = inertia
    wx, wy, wz = omega_B
    hx, hy, hz = Jx * wx, Jy * wy, Jz * wz + rotor_momentum_z
    return ((torque_B[0] - (wy * hz - wz * hy)) / Jx,
            (torque_B[1] - (wz * hx - wx * hz)) / Jy,
            (torque_B[2] - (wx * hy - wy * hx)) / Jz)


def euler_accelerations_from_body(theta: float, psi: float, rates: V3, omega_dot_B: V3) -> V3:
    """``(φ̈, θ̈, ψ̈)`` from the body angular acceleration (inverse of :func:`body_angular_acceleration`)."""
    dphi, dtheta, dpsi = rates
    st, ct = math.sin(theta), math.cos(theta)
    ws0, ws1 = ct * dphi, dtheta
    c, s = math.cos(psi), math.sin(psi)
    # ω̇ = Zᵀ ω̇_s + ψ̇ (dZᵀ/dψ) ω_s  ⇒  ω̇_s = Z (ω̇ − ψ̇ (dZᵀ/dψ) ω_s)
    r0 = omega_dot_B[0] - dpsi * (-s * ws0 + c * ws1)
    r1 = omega_dot_B[1] - dpsi * (-c * ws0 - s * ws1)
    dws0, dws1, dws2 = c * r0 - s * r1, s * r0 + c * r1, omega_dot_B[2]
    ddtheta = dws1
    ddphi = (dws0 + st * dtheta * dphi) / ct
    return ddphi, ddtheta, dws2 - st * ddphi - ct * dtheta * dphi


def tilt_accelerations(phi: float, theta: float, rates: V3, accels: V3) -> tuple[float, float]:
    """``(q̈_x, q̈_y)`` of (10) from Euler rates and accelerations (inverse of :func:`euler_accelerations`)."""
    dphi, dtheta, _ = rates
    ddphi, ddtheta, _ = accels
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return (cp * ct * ddphi - sp * st * ddtheta - sp * ct * (dphi * dphi + dtheta * dtheta)
            - 2.0 * cp * st * dphi * dtheta,
            ct * ddtheta - st * dtheta * dtheta)


# ----------------------------------------------------------------------------------- frames (unchanged)
def quat_to_euler123(q):
    w, x, y, z = q
    s_theta = min(1.0, max(-1.0, float(2 * (x * z + w * y))))
    return (math.atan2(-float(2 * (y * z - w * x)), float(1 - 2 * (x * x + y * y))), math.asin(s_theta),
            math.atan2(-float(2 * (x * y - w * z)), float(1 - 2 * (y * y + z * z))))


# ----------------------------------------------------------------------------------- dispatch
_EPS = 1e-12


def _max_fraction(base: list[float], direction: list[float], lo: float, hi: float) -> float:
    """Largest ``alpha`` in [0, 1] with ``lo <= base + alpha direction <= hi`` (``base`` feasible)."""
    alpha = 1.0
    for b, d in zip(base, direction, strict=True):
        if d > _EPS:
            alpha = min(alpha, (hi - b) / d)
        elif d < -_EPS:
            alpha = min(alpha, (lo - b) / d)
    return max(0.0, alpha)



def _clip(v, lo, hi):
    return hi if v > hi else (lo if v < lo else v)


def thrust_list(d, thrust_N, torque_x, torque_y, torque_z):
    """``Dispatcher.thrust_list`` of the dispatcher ``d`` (its ``B_inv``, ``f_min_N``, ``f_max_N``)."""
    rows = tuple(tuple(float(v) for v in row) for row in d.B_inv)
    if not (math.isfinite(thrust_N) and math.isfinite(torque_x) and math.isfinite(torque_y)
            and math.isfinite(torque_z)):
        raise ValueError("need a finite thrust and a finite torque of 3 elements")
    lo, hi = d.f_min_N, d.f_max_N
    f = [(r0 * thrust_N + r2 * torque_y) + (r1 * torque_x + r3 * torque_z) for r0, r1, r2, r3 in rows]
    if min(f) >= lo - _EPS and max(f) <= hi + _EPS:
        return [_clip(v, lo, hi) for v in f], False
    f_thrust = [r[0] * thrust_N for r in rows]
    f_rp = [r[1] * torque_x + r[2] * torque_y for r in rows]
    f_yaw = [r[3] * torque_z for r in rows]
    # since issue 17: roll/pitch first (scaled only if their spread exceeds the range), the collective
    # shifted to make room, yaw last (PX4's mixer desaturation)
    rp_lo, rp_hi = min(f_rp), max(f_rp)
    beta = (hi - lo) / (rp_hi - rp_lo) if rp_hi - rp_lo > hi - lo else 1.0
    base = [_clip(t, lo - beta * rp_lo, hi - beta * rp_hi) + beta * r
            for t, r in zip(f_thrust, f_rp, strict=True)]
    alpha = _max_fraction(base, f_yaw, lo, hi)
    return [_clip(b + alpha * d_, lo, hi) for b, d_ in zip(base, f_yaw, strict=True)], True


# ----------------------------------------------------------------------------------- actuation
class Actuation:
    """``RotorActuation``'s former per-step methods on the constants of the controller ``c``."""

    def __init__(self, c):
        self.c = c
        self.omega_model = [0.0, 0.0, 0.0, 0.0]
        self.saturated_steps = 0

    def rotor_momentum(self, omega):
        s0, s1, s2, s3 = (float(v) for v in self.c.sigma)
        return self.c.vehicle.rotor.J_r * (s0 * omega[0] + s1 * omega[1] + s2 * omega[2] + s3 * omega[3])

    def with_reaction(self, torque, omega):
        c = self.c
        rotor = c.vehicle.rotor
        w_min = 0.25 * c.w_hover
        k2, T, c_f, J_r = 2.0 * rotor.c_f, c.T, rotor.c_f, rotor.J_r
        c_sum = 0.0
        cf_sum = 0.0
        for w, s in zip(omega, (-float(v) for v in c.sigma), strict=True):
            cc = J_r / (k2 * max(w, w_min) * T)
            c_sum += cc
            cf_sum += s * cc * (c_f * (w * w))
        kappa = rotor.kappa_m
        kappa_eff = kappa + c_sum / 4.0
        m_z = (torque[2] + cf_sum) * kappa / kappa_eff
        return torque[0], torque[1], m_z

    def rotor_command(self, f):
        """``(target, normalized)``; advances :attr:`omega_model`."""
        rotor = self.c.vehicle.rotor
        c_f, b, v_max = rotor.c_f, rotor.b_rad_per_s_per_V, rotor.v_max_V
        decay = math.exp(-rotor.q_per_s * self.c.T)
        den = b * (1.0 - decay)
        target, normalized, omega_next = [], [], []
        for fk, wk in zip(f, self.omega_model, strict=True):
            tk = math.sqrt(max(fk, 0.0) / c_f)
            v = (tk - wk * decay) / den
            if v != v or v < 0.0:
                v = 0.0
            elif v > v_max:
                v = v_max
            bv = b * v
            target.append(tk)
            normalized.append(v / v_max)
            omega_next.append(bv + (wk - bv) * decay)
        self.omega_model = omega_next
        return target, normalized

    def actuate(self, thrust_N, torque, omega):
        """``(target, normalized, collective)``: the collective is the dispatched ``Σ f`` when saturated."""
        tx, ty, tz = self.with_reaction(torque, omega)
        f, saturated = thrust_list(self.c.dispatcher, thrust_N, tx, ty, tz)
        if saturated:
            self.saturated_steps += 1
            thrust_N = f[0] + f[1] + f[2] + f[3]
        return (*self.rotor_command(f), thrust_N)


# ----------------------------------------------------------------------------------- EMC
def vertical_law(ref_z, ref_vz, ref_az, z, vz, dz, gains, T):
    k_z, k_v = gains
    u = ref_az * T * T + k_z * (ref_z - z) + k_v * (ref_vz - vz) * T - dz * T * T
    return u / (T * T)


def horizontal_command(law, ref, nav, a, T):
    """``HorizontalLaw.command`` of ``law`` (its ``c``, ``q_max``, ``limit_total_tilt``, ``dq_max``):
    ``((q̈_x, q̈_y), tilt_limited)``."""
    c1, c2, c3, c4 = law.c
    alpha = a * T * T
    kx, kv, kq, kw = c4 / alpha, c3 / alpha, c2, c1
    q_max = law.q_max
    # W11 (added with the thrust-headroom tilt limit, issue 17): the collective cap balances the weight
    # and the vertical disturbance only up to cos = (g - d_z)/a_c
    c_w = (law.g - nav.accel_disturbance_m_s2[2]) / law.a_cap
    if c_w > 0.0 and math.isfinite(c_w):
        q_max = min(q_max, math.sqrt(max(0.0, 1.0 - c_w * c_w)))
    terms = []
    q_d = []
    for axis in (0, 1):
        # paper x = -r_y (L index 1, sign -1); paper y = r_x (L index 0, sign +1)
        li, sg = (1, -1.0) if axis == 0 else (0, 1.0)
        x_r = sg * ref.position_m[li]
        v_r = sg * ref.velocity_m_s[li]
        a_r = sg * ref.acceleration_m_s2[li]
        j_r = sg * ref.jerk_m_s3[li]
        s_r = sg * ref.snap_m_s4[li]
        x_h = sg * nav.position_m[li]
        v_h = sg * nav.velocity_m_s[li]
        d_h = sg * nav.accel_disturbance_m_s2[li]
        q_t = max(-q_max, min(q_max, (a_r - d_h) / a))
        terms.append((s_r, x_r - x_h, v_r - v_h, q_t, j_r))
        q_d.append(q_t + (kx * (x_r - x_h) + kv * (v_r - v_h) * T) / kq)
    # bound on the tilt demand (vector: |q| = sin of the total tilt)
    scale = 1.0
    n = math.hypot(q_d[0], q_d[1])
    limited = law.limit_total_tilt and n > q_max
    if limited:
        scale = q_max / n
    dq = (scale * q_d[0] - nav.tilt[0], scale * q_d[1] - nav.tilt[1])
    if law.dq_max is not None:
        ne = math.hypot(dq[0], dq[1])
        if ne > law.dq_max:
            dq = (dq[0] * law.dq_max / ne, dq[1] * law.dq_max / ne)
            limited = True
    tilt_limited = limited
    out = []
    for axis in (0, 1):
        s_r, ex, ev, q_t, j_r = terms[axis]
        rate = kw * (j_r / a - nav.tilt_rate_1_s[axis]) * T
        dist = nav.tilt_disturbance_1_s2[axis] * T * T
        if limited:
            # the clipped demand is not the reference: its jerk/snap feed-forward would carry the
            # tilt past the demand limit (0.6 deg in a clipped manoeuvre, docs/gnc.md §8 "Demand
            # and safety limits"), so only the tilt-error and rate damping terms act (W10)
            u = kq * dq[axis] - kw * nav.tilt_rate_1_s[axis] * T - dist
        else:
            u = (s_r / a * T * T
                 + kx * ex
                 + kv * ev * T
                 + kq * (q_t - nav.tilt[axis])
                 + rate
                 - dist)
        out.append(u / (T * T))
    return (out[0], out[1]), tilt_limited


class Emc(Actuation):
    """``EmcController._step`` as it was, on the constants of the controller ``c``."""

    def step(self, nav, ref):
        """``(target, normalized, EmcCommand fields, tilt_limited)``."""
        c = self.c
        T, g = c.T, c.g
        phi, theta, psi = quat_to_euler123(nav.orientation_wxyz)
        u_z = vertical_law(ref.position_m[2], ref.velocity_m_s[2], ref.acceleration_m_s2[2],
                           nav.position_m[2], nav.velocity_m_s[2], nav.accel_disturbance_m_s2[2],
                           c.k_vertical, T)
        cc = math.cos(phi) * math.cos(theta)
        a = min(max((g + u_z) / cc, c.a_min), c.a_max)
        tilt_acc, limited = horizontal_command(c.horizontal, ref, nav, a, T)
        k_psi, k_r = c.k_spin
        e_psi = math.remainder(ref.yaw_rad - nav.yaw_rad, 2.0 * math.pi)
        u_psi = (k_psi * e_psi - k_r * nav.yaw_rate_rad_s * T) / (T * T) - nav.yaw_disturbance_rad_s2
        w = nav.angular_velocity_rad_s
        rates = euler_rates(theta, psi, w)
        accels = euler_accelerations(phi, theta, rates, tilt_acc, u_psi)
        wdot = body_angular_acceleration(theta, psi, rates, accels)
        omega = list(self.omega_model)
        torque = torque_from_acceleration(c.inertia, w, wdot, self.rotor_momentum(omega))
        n_sat = self.saturated_steps
        target, normalized, thrust = self.actuate(c.vehicle.mass_kg * a, torque, omega)
        if self.saturated_steps > n_sat:
            a = thrust / c.vehicle.mass_kg
        return target, normalized, (a, a * cc - g, tilt_acc, u_psi), limited


# ----------------------------------------------------------------------------------- PID
def _qmul(a: Q, b: Q) -> Q:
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



class Pid(Actuation):
    """``PidController._step`` as it was, on the constants of the controller ``c``; own loop state."""

    def __init__(self, c):
        super().__init__(c)
        self.i_vel = [0.0, 0.0, 0.0]
        self.i_rate = [0.0, 0.0, 0.0]
        self.d_rate = [0.0, 0.0, 0.0]
        self._w_prev = None
        self._saturated = False

    def step(self, nav, ref):
        """``(target, normalized, EmcCommand fields)``."""
        c = self.c
        T, g = c.T, c.g
        h, v, pid = c.h, c.v, c.pid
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
        f_z = min(max(f_z_raw, c.a_min), c.a_max)
        h_max = min(f_z * c.tan_tilt, math.sqrt(max(c.a_max * c.a_max - f_z * f_z, 0.0)))
        n_h = math.hypot(a_sp[0], a_sp[1])
        scale = h_max / n_h if n_h > h_max else 1.0
        f_x, f_y = a_sp[0] * scale, a_sp[1] * scale
        # anti-windup: vertical conditional integration, horizontal tracking (gain 2/K_v, as PX4)
        if (f_z_raw > c.a_max and e_v[2] > 0.0) or (f_z_raw < c.a_min and e_v[2] < 0.0):
            e_v[2] = 0.0
        arw = 2.0 / h.k_v
        e_v[0] -= arw * (a_sp[0] - f_x)
        e_v[1] -= arw * (a_sp[1] - f_y)
        lim = pid.velocity_integrator_limit_m_s2
        for i in range(3):
            self.i_vel[i] = min(max(self.i_vel[i] + k_ivel[i] * e_v[i] * T, -lim), lim)
        a = math.sqrt(f_x * f_x + f_y * f_y + f_z * f_z)
        n = (f_x / a, f_y / a, f_z / a)
        q_d = attitude_from_thrust(n, ref.yaw_rad)
        # 4. attitude P on the tilt-prioritised quaternion error
        q = tuple(float(x) for x in nav.orientation_wxyz)
        e_q = attitude_error(q, q_d, c.yaw_weight)
        # jerk/snap feed-forward (issue 17: added to the kernel and here alike): n x j/a, n x s/a in L,
        # into B by R_LB^T of the estimate; off while the thrust vector is clipped
        w_ff, wd_ff = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        if pid.jerk_snap_feedforward and scale == 1.0 and f_z == f_z_raw:
            w_, x_, y_, z_ = q
            R = ((1.0 - 2.0 * (y_ * y_ + z_ * z_), 2.0 * (x_ * y_ - w_ * z_), 2.0 * (x_ * z_ + w_ * y_)),
                 (2.0 * (x_ * y_ + w_ * z_), 1.0 - 2.0 * (x_ * x_ + z_ * z_), 2.0 * (y_ * z_ - w_ * x_)),
                 (2.0 * (x_ * z_ - w_ * y_), 2.0 * (y_ * z_ + w_ * x_), 1.0 - 2.0 * (x_ * x_ + y_ * y_)))
            for (vx_, vy_), out in ((ref.jerk_m_s3[:2], w_ff), (ref.snap_m_s4[:2], wd_ff)):
                o = (-n[2] * vy_ / a, n[2] * vx_ / a, (n[0] * vy_ - n[1] * vx_) / a)
                for i in range(3):
                    out[i] = R[0][i] * o[0] + R[1][i] * o[1] + R[2][i] * o[2]
        w_max = pid.max_rate_rad_s
        w_sp = [min(max(h.k_q * e_q[i] + w_ff[i], -w_max[i]), w_max[i]) for i in range(3)]
        # 5. body-rate PID, derivative on the measurement, integrator frozen while saturated
        w = tuple(float(x) for x in nav.angular_velocity_rad_s)
        if self._w_prev is not None:
            for i in range(3):
                self.d_rate[i] += c._d_gain * ((w[i] - self._w_prev[i]) / T - self.d_rate[i])
        self._w_prev = w
        lim = pid.rate_integrator_limit_rad_s2
        wdot_c = [0.0, 0.0, 0.0]
        for i in range(3):
            e_w = w_sp[i] - w[i]
            wdot_c[i] = c.k_rate[i] * e_w + self.i_rate[i] - pid.rate_d * self.d_rate[i] + wd_ff[i]
            if not self._saturated:
                self.i_rate[i] = min(max(self.i_rate[i] + c.ki_rate[i] * e_w * T, -lim), lim)
        J = c.inertia
        torque = (J[0] * wdot_c[0], J[1] * wdot_c[1], J[2] * wdot_c[2])
        # 6. the same dispatching and rotor-command inversion as EMC
        omega = list(self.omega_model)
        h_r = self.rotor_momentum(omega)
        n_sat = self.saturated_steps
        target, normalized, thrust = self.actuate(c.vehicle.mass_kg * a, torque, omega)
        self._saturated = self.saturated_steps > n_sat
        if self._saturated:
            a = thrust / c.vehicle.mass_kg
        phi, theta, psi = quat_to_euler123(q)
        rates = euler_rates(theta, psi, w)
        wdot = acceleration_from_torque(J, w, torque, h_r)
        accels = euler_accelerations_from_body(theta, psi, rates, wdot)
        tilt_acc = tilt_accelerations(phi, theta, rates, accels)
        return target, normalized, (a, a * math.cos(phi) * math.cos(theta) - g, tilt_acc, accels[2])


# ----------------------------------------------------------------------------------- guidance
def profile_evaluate(p, t):
    """``MinimumTimeProfile.evaluate`` of the profile ``p``."""
    tau = t - p.t0
    z, v = p.z0, p.v0
    if tau <= 0.0:
        return z, v, 0.0
    for s in p.segments:
        if tau < s.duration:
            return z + v * tau + 0.5 * s.accel * tau * tau, v + s.accel * tau, s.accel
        z += v * s.duration + 0.5 * s.accel * s.duration ** 2
        v += s.accel * s.duration
        tau -= s.duration
    return p.target, 0.0, 0.0


class EnvelopeMonitor:
    """``WindEnvelopeMonitor.update`` as it was (its constants from the monitor ``m``)."""

    def __init__(self, m):
        self.m = m
        self.ratio = 0.0
        self.status = 0
        self._above_s = 0.0

    def update(self, nav, flying, tracking_error_m=math.inf):
        m, p = self.m, self.m.params
        if not p.enabled or not nav.valid:
            return self.status
        if not flying:
            self.ratio, self.status, self._above_s = 0.0, 0, 0.0
            return self.status
        k = p.drag_rate_per_s
        d, v = nav.accel_disturbance_m_s2, nav.velocity_m_s
        ax, ay = d[0] + k * v[0], d[1] + k * v[1]
        rho = math.hypot(ax, ay) / m.authority
        self.ratio += m._k_lp * (rho - self.ratio)
        if self.status == 2:
            return self.status
        if self.ratio >= p.exceeded_ratio and tracking_error_m >= p.drift_m:
            self._above_s += m.dt
            if self._above_s >= p.hold_s:
                self.status = 2
                return self.status
        else:
            self._above_s = 0.0
        self.status = 1 if self.ratio >= p.limited_ratio else 0
        return self.status
