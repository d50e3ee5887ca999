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

Each relation is written once, as a numba kernel on floats (``*_of``: the control-step kernels of
:mod:`borea_sim.control.emc` and :mod:`borea_sim.control.pid` call them); the tuple functions are the
Python interface to the same kernels.
"""

from __future__ import annotations

import math

from borea_sim._compiled.jit import njit
from borea_sim.maths.arrays import V3

__all__ = [
    "acceleration_from_torque",
    "acceleration_from_torque_of",
    "body_angular_acceleration",
    "body_angular_acceleration_of",
    "euler_accelerations",
    "euler_accelerations_from_body",
    "euler_accelerations_from_body_of",
    "euler_accelerations_of",
    "euler_rates",
    "euler_rates_of",
    "tilt_accelerations",
    "tilt_accelerations_of",
    "tilt_from_euler",
    "tilt_rate_from_body_rate",
    "torque_from_acceleration",
    "torque_from_acceleration_of",
]


@njit
def euler_rates_of(theta: float, psi: float, wx: float, wy: float, wz: float) -> V3:
    """Eq. (5): ``(φ̇, θ̇, ψ̇) = A(θ) Z(ψ) ω`` with ``ω = (wx, wy, wz)``."""
    c, s = math.cos(psi), math.sin(psi)
    sx = c * wx - s * wy
    sy = s * wx + c * wy
    ct = math.cos(theta)
    return sx / ct, sy, wz - math.tan(theta) * sx


def euler_rates(theta: float, psi: float, omega_B: V3) -> V3:
    """Eq. (5): ``(φ̇, θ̇, ψ̇) = A(θ) Z(ψ) ω``."""
    return euler_rates_of(theta, psi, omega_B[0], omega_B[1], omega_B[2])  # type: ignore[no-any-return]


@njit
def tilt_from_euler(phi: float, theta: float) -> tuple[float, float]:
    """Eq. (10): ``(q_x, q_y) = (sin φ cos θ, sin θ)``."""
    return math.sin(phi) * math.cos(theta), math.sin(theta)


@njit
def tilt_rate_from_body_rate(phi: float, theta: float, psi: float, omega_B: V3) -> tuple[float, float]:
    """Eq. (14): ``(Ω_x, Ω_y) = [[cφ, −sφ sθ], [0, cθ]] Z(ψ) (ω_x, ω_y)``."""
    c, s = math.cos(psi), math.sin(psi)
    wx = c * omega_B[0] - s * omega_B[1]
    wy = s * omega_B[0] + c * omega_B[1]
    return math.cos(phi) * wx - math.sin(phi) * math.sin(theta) * wy, math.cos(theta) * wy


@njit
def euler_accelerations_of(phi: float, theta: float, dphi: float, dtheta: float, qx_dd: float, qy_dd: float,
                           yaw_acc: float) -> V3:
    """``(φ̈, θ̈, ψ̈)`` that realise the tilt accelerations ``(q̈_x, q̈_y)`` and the spin acceleration,
    at the Euler rates ``(φ̇, θ̇)``."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    ddtheta = (qy_dd + st * dtheta * dtheta) / ct
    ddphi = (qx_dd + sp * st * ddtheta + sp * ct * (dphi * dphi + dtheta * dtheta)
             + 2.0 * cp * st * dphi * dtheta) / (cp * ct)
    return ddphi, ddtheta, yaw_acc


def euler_accelerations(phi: float, theta: float, rates: V3, tilt_acc: tuple[float, float],
                        yaw_acc: float) -> V3:
    """``(φ̈, θ̈, ψ̈)`` that realise the tilt accelerations ``(q̈_x, q̈_y)`` and the spin acceleration."""
    return euler_accelerations_of(phi, theta, rates[0], rates[1], tilt_acc[0], tilt_acc[1],  # type: ignore[no-any-return]
                                  yaw_acc)


@njit
def body_angular_acceleration_of(theta: float, psi: float, dphi: float, dtheta: float, dpsi: float,
                                 ddphi: float, ddtheta: float, ddpsi: float) -> V3:
    """``ω̇`` from Euler-angle rates and accelerations (inverse of eq. 5, differentiated)."""
    st, ct = math.sin(theta), math.cos(theta)
    ws0, ws1 = ct * dphi, dtheta
    dws0 = ct * ddphi - st * dtheta * dphi
    dws1 = ddtheta
    dws2 = st * ddphi + ct * dtheta * dphi + ddpsi
    c, s = math.cos(psi), math.sin(psi)
    # ω = Zᵀ ω_s ; d(Zᵀ)/dt = ψ̇ [[-s, c, 0], [-c, -s, 0], [0, 0, 0]]
    return (c * dws0 + s * dws1 + dpsi * (-s * ws0 + c * ws1),
            -s * dws0 + c * dws1 + dpsi * (-c * ws0 - s * ws1),
            dws2)


def body_angular_acceleration(theta: float, psi: float, rates: V3, accels: V3) -> V3:
    """``ω̇`` from Euler-angle rates and accelerations (inverse of eq. 5, differentiated)."""
    return body_angular_acceleration_of(theta, psi, rates[0], rates[1], rates[2],  # type: ignore[no-any-return]
                                        accels[0], accels[1], accels[2])


@njit
def torque_from_acceleration_of(Jx: float, Jy: float, Jz: float, wx: float, wy: float, wz: float,
                                wdx: float, wdy: float, wdz: float, rotor_momentum_z: float) -> V3:
    """Euler's equation (7) solved for the torque: ``M = J ω̇ + ω × (J ω + h_r b3)``."""
    hx, hy, hz = Jx * wx, Jy * wy, Jz * wz + rotor_momentum_z
    return (Jx * wdx + wy * hz - wz * hy,
            Jy * wdy + wz * hx - wx * hz,
            Jz * wdz + wx * hy - wy * hx)


def torque_from_acceleration(inertia: V3, omega_B: V3, omega_dot_B: V3, rotor_momentum_z: float) -> V3:
    """Euler's equation (7) solved for the torque: ``M = J ω̇ + ω × (J ω + h_r b3)``."""
    return torque_from_acceleration_of(inertia[0], inertia[1], inertia[2],  # type: ignore[no-any-return]
                                       omega_B[0], omega_B[1], omega_B[2],
                                       omega_dot_B[0], omega_dot_B[1], omega_dot_B[2], rotor_momentum_z)


# ---------------------------------------------------------------------------------- forward direction
# What a law that commands torque directly (the PID baseline) reports to navigation: the tilt and spin
# accelerations its torque produces, i.e. the inverses of the three functions above.

@njit
def acceleration_from_torque_of(Jx: float, Jy: float, Jz: float, wx: float, wy: float, wz: float,
                                mx: float, my: float, mz: float, rotor_momentum_z: float) -> V3:
    """Euler's equation (7), ``ω̇ = J⁻¹ (M − ω × (J ω + h_r b3))``."""
    hx, hy, hz = Jx * wx, Jy * wy, Jz * wz + rotor_momentum_z
    return ((mx - (wy * hz - wz * hy)) / Jx,
            (my - (wz * hx - wx * hz)) / Jy,
            (mz - (wx * hy - wy * hx)) / Jz)


def acceleration_from_torque(inertia: V3, omega_B: V3, torque_B: V3, rotor_momentum_z: float) -> V3:
    """Euler's equation (7), ``ω̇ = J⁻¹ (M − ω × (J ω + h_r b3))``: the inverse of
    :func:`torque_from_acceleration`."""
    return acceleration_from_torque_of(inertia[0], inertia[1], inertia[2],  # type: ignore[no-any-return]
                                       omega_B[0], omega_B[1], omega_B[2],
                                       torque_B[0], torque_B[1], torque_B[2], rotor_momentum_z)


@njit
def euler_accelerations_from_body_of(theta: float, psi: float, dphi: float, dtheta: float, dpsi: float,
                                     wdx: float, wdy: float, wdz: float) -> V3:
    """``(φ̈, θ̈, ψ̈)`` from the body angular acceleration (inverse of :func:`body_angular_acceleration_of`)."""
    st, ct = math.sin(theta), math.cos(theta)
    ws0, ws1 = ct * dphi, dtheta
    c, s = math.cos(psi), math.sin(psi)
    # ω̇ = Zᵀ ω̇_s + ψ̇ (dZᵀ/dψ) ω_s  ⇒  ω̇_s = Z (ω̇ − ψ̇ (dZᵀ/dψ) ω_s)
    r0 = wdx - dpsi * (-s * ws0 + c * ws1)
    r1 = wdy - dpsi * (-c * ws0 - s * ws1)
    dws0, dws1, dws2 = c * r0 - s * r1, s * r0 + c * r1, wdz
    ddtheta = dws1
    ddphi = (dws0 + st * dtheta * dphi) / ct
    return ddphi, ddtheta, dws2 - st * ddphi - ct * dtheta * dphi


def euler_accelerations_from_body(theta: float, psi: float, rates: V3, omega_dot_B: V3) -> V3:
    """``(φ̈, θ̈, ψ̈)`` from the body angular acceleration (inverse of :func:`body_angular_acceleration`)."""
    return euler_accelerations_from_body_of(theta, psi, rates[0], rates[1], rates[2],  # type: ignore[no-any-return]
                                            omega_dot_B[0], omega_dot_B[1], omega_dot_B[2])


@njit
def tilt_accelerations_of(phi: float, theta: float, dphi: float, dtheta: float, ddphi: float,
                          ddtheta: float) -> tuple[float, float]:
    """``(q̈_x, q̈_y)`` of (10) from Euler rates and accelerations (inverse of
    :func:`euler_accelerations_of`)."""
    sp, cp, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return (cp * ct * ddphi - sp * st * ddtheta - sp * ct * (dphi * dphi + dtheta * dtheta)
            - 2.0 * cp * st * dphi * dtheta,
            ct * ddtheta - st * dtheta * dtheta)


def tilt_accelerations(phi: float, theta: float, rates: V3, accels: V3) -> tuple[float, float]:
    """``(q̈_x, q̈_y)`` of (10) from Euler rates and accelerations (inverse of :func:`euler_accelerations`)."""
    return tilt_accelerations_of(phi, theta, rates[0], rates[1], accels[0], accels[1])  # type: ignore[no-any-return]
