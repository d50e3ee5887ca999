"""From commanded tilt/spin accelerations to body torques: the exact form of (12)–(14).

The horizontal embedded model (16) is driven by the tilt accelerations ``q̈ = (q̈_x, q̈_y)`` with
``q_x = sin φ cos θ``, ``q_y = sin θ`` (eq. 10), and spin by ``ψ̈``. Differentiating twice,

    q̈_y = cθ θ̈ − sθ θ̇²
    q̈_x = cφ cθ φ̈ − sφ sθ θ̈ − sφ cθ (φ̇² + θ̇²) − 2 cφ sθ φ̇ θ̇

which is solved for ``(φ̈, θ̈)``. With the de-spun rate ``ω_s = Z(ψ) ω = (cθ φ̇, θ̇, sθ φ̇ + ψ̇)`` (eq. 5)
the body angular acceleration is ``ω̇ = Zᵀ ω̇_s + (dZᵀ/dt) ω_s`` and the torque follows from Euler's
equation (7): ``M = J ω̇ + ω × (J ω + h_r)``, ``h_r`` the rotors' angular momentum. Linearised about
hover this is ``Ω̇ = P(θ) J⁻¹ M_xy`` of (13); the exact form removes the known couplings so that only
truly unknown ones are left to the disturbance states.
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
