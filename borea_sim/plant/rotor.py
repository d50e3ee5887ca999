"""Rotor maths: propeller coefficients, DC-motor linearisation and the first-order speed model (6).

Derivation (see ``docs/plant.md`` for the numbers):

* Propeller, standard definitions with ``n`` in rev/s: ``T = C_T rho n^2 D^4``,
  ``Q = P / (2 pi n) = C_P rho n^2 D^5 / (2 pi)``. With ``omega = 2 pi n``:
  ``f = c_f omega^2``, ``c_f = C_T rho D^4 / (2 pi)^2`` and ``m = c_m omega^2``,
  ``c_m = C_P rho D^5 / (2 pi)^3`` (eq. 2, 4).
* Motor (brushless DC, per-phase-equivalent): ``K_e = K_t = 60 / (2 pi KV)`` (SI),
  ``J_r omega' = K_t (i - i_0) - c_m omega^2``, ``i = (V - K_e omega) / R``.
* Linearised at hover ``omega_h`` (``4 c_f omega_h^2 = m g``):
  ``q = (K_t K_e / R + 2 c_m omega_h) / J_r`` (pole of (6)) and ``b = omega_h / V_h`` (secant gain),
  ``V_h = K_e omega_h + R (c_m omega_h^2 / K_t + i_0)``, so the hover voltage of (6) is exact.

Solutions of (6) ``omega' = -q omega + q b V`` with the voltage held over ``h``:
``omega(h) = b V + (omega_0 - b V) e^{-q h}`` (:func:`propagate_speed`) and its inverse
(:func:`voltage_for_speed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from borea_sim._compiled.jit import njit
from borea_sim.maths.arrays import Vec

__all__ = [
    "RotorModel",
    "dc_motor_steady_speed",
    "hover_speed",
    "hover_voltage",
    "moment_coefficient",
    "motor_constant",
    "motor_pole",
    "propagate_speed",
    "rotor_inertia",
    "speed_for_thrust",
    "speed_rate",
    "thrust_coefficient",
    "thrust_for_speed",
    "voltage_for_speed",
]


@dataclass(frozen=True)
class RotorModel:
    """Derived rotor coefficients, SI (identical for the four rotors)."""

    c_f: float                  #: thrust coefficient, N/(rad/s)^2
    c_m: float                  #: drag-moment coefficient, N m/(rad/s)^2
    kappa_m: float              #: c_m / c_f, m
    J_r: float                  #: rotor (prop + bell) spin inertia, kg m^2
    q_per_s: float              #: pole q of (6), 1/s
    b_rad_per_s_per_V: float    #: gain b of (6), rad/s per V
    v_max_V: float              #: command saturation
    omega_max_rad_s: float      #: b * v_max
    drag_coeff: float           #: rotor drag c_w, N/((rad/s)(m/s))

    @property
    def time_constant_s(self) -> float:
        """``1/q``: 63 % rise time of (6)."""
        return 1.0 / self.q_per_s

    @property
    def thrust_max_N(self) -> float:
        """Thrust at ``omega_max``."""
        return self.c_f * self.omega_max_rad_s**2


def thrust_coefficient(c_t: float, rho_kg_m3: float, diameter_m: float) -> float:
    """``c_f = C_T rho D^4 / (2 pi)^2`` in N/(rad/s)^2 (``T = C_T rho n^2 D^4``, ``n = omega / 2 pi``)."""
    return c_t * rho_kg_m3 * diameter_m**4 / (2.0 * math.pi) ** 2


def moment_coefficient(c_p: float, rho_kg_m3: float, diameter_m: float) -> float:
    """``c_m = C_P rho D^5 / (2 pi)^3`` in N m/(rad/s)^2 (``Q = C_P rho n^2 D^5 / (2 pi)``)."""
    return c_p * rho_kg_m3 * diameter_m**5 / (2.0 * math.pi) ** 3


def rotor_inertia(prop_mass_kg: float, diameter_m: float, bell_mass_kg: float, bell_radius_m: float) -> float:
    """Spin-axis inertia of propeller (uniform slender bar, ``m D^2 / 12``) plus motor bell (thin shell)."""
    return prop_mass_kg * diameter_m**2 / 12.0 + bell_mass_kg * bell_radius_m**2


def motor_constant(kv_rpm_per_V: float) -> float:
    """Back-EMF = torque constant ``K_e = K_t = 60 / (2 pi KV)`` in V s/rad = N m/A."""
    return 60.0 / (2.0 * math.pi * kv_rpm_per_V)


def hover_speed(mass_kg: float, gravity_m_s2: float, c_f: float) -> float:
    """Rotor speed at which four equal rotors carry the weight: ``omega_h = sqrt(m g / (4 c_f))``."""
    return math.sqrt(mass_kg * gravity_m_s2 / (4.0 * c_f))


def hover_voltage(omega_h: float, c_m: float, k_e: float, resistance_ohm: float,
                  no_load_current_A: float) -> float:
    """DC-motor steady voltage at ``omega_h``: ``V_h = K_e omega_h + R (c_m omega_h^2 / K_t + i_0)``."""
    return k_e * omega_h + resistance_ohm * (c_m * omega_h**2 / k_e + no_load_current_A)


def motor_pole(k_e: float, resistance_ohm: float, c_m: float, omega_h: float, j_r: float) -> float:
    """Pole ``q = (K_t K_e / R + 2 c_m omega_h) / J_r`` of (6), 1/s (linearisation at ``omega_h``)."""
    return (k_e * k_e / resistance_ohm + 2.0 * c_m * omega_h) / j_r


def dc_motor_steady_speed(voltage_V: float, k_e: float, resistance_ohm: float, no_load_current_A: float,
                          c_m: float) -> float:
    """Nonlinear DC-motor steady speed: root of ``c_m w^2 + (K_e^2/R) w - K_e (V/R - i_0) = 0``.

    Used only to document how far the linear model (6) is from the motor away from hover.
    """
    a, b = c_m, k_e * k_e / resistance_ohm
    c = -k_e * (voltage_V / resistance_ohm - no_load_current_A)
    if c >= 0.0:
        return 0.0
    return (-b + math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


@njit
def speed_rate(omega: float, voltage_V: float, q: float, b: float, v_max: float) -> float:
    """Right-hand side of (6) with the command saturated to ``[0, v_max]`` (NaN -> 0) and ``omega >= 0``."""
    v = voltage_V
    if not v > 0.0:
        v = 0.0
    elif v > v_max:
        v = v_max
    rate = -q * omega + q * b * v
    if omega <= 0.0 and rate < 0.0:
        rate = 0.0
    return rate


def _saturate(voltage_V: ArrayLike, v_max: float) -> Vec:
    v = np.asarray(voltage_V, dtype=float)
    return np.clip(np.nan_to_num(v, nan=0.0), 0.0, v_max)


def propagate_speed(omega: ArrayLike, voltage_V: ArrayLike, horizon_s: float, rotor: RotorModel) -> Vec:
    """Exact solution of (6) after ``horizon_s`` with the (saturated) voltage held constant.

    ``omega(h) = b V + (omega_0 - b V) exp(-q h)``.

    Raises
    ------
    ValueError
        Negative horizon.
    """
    if horizon_s < 0.0:
        raise ValueError(f"horizon must be >= 0, got {horizon_s}")
    target = rotor.b_rad_per_s_per_V * _saturate(voltage_V, rotor.v_max_V)
    decay = math.exp(-rotor.q_per_s * horizon_s)
    return target + (np.asarray(omega, dtype=float) - target) * decay


def voltage_for_speed(omega_now: ArrayLike, omega_target: ArrayLike, horizon_s: float,
                      rotor: RotorModel) -> Vec:
    """Constant voltage that takes ``omega_now`` to ``omega_target`` in ``horizon_s`` under (6).

    ``V = (omega_target - omega_now e^{-q h}) / (b (1 - e^{-q h}))``, saturated to ``[0, v_max]``.

    Raises
    ------
    ValueError
        Non-positive horizon.
    """
    if not horizon_s > 0.0:
        raise ValueError(f"horizon must be > 0, got {horizon_s}")
    decay = math.exp(-rotor.q_per_s * horizon_s)
    v = (np.asarray(omega_target, float) - np.asarray(omega_now, float) * decay) / (
        rotor.b_rad_per_s_per_V * (1.0 - decay))
    return _saturate(v, rotor.v_max_V)


def speed_for_thrust(thrust_N: ArrayLike, rotor: RotorModel) -> Vec:
    """Rotor speed for a thrust: ``omega = sqrt(max(f, 0) / c_f)`` (eq. 2 inverted)."""
    f = np.maximum(np.asarray(thrust_N, dtype=float), 0.0)
    return np.sqrt(f / rotor.c_f)


def thrust_for_speed(omega: ArrayLike, rotor: RotorModel) -> Vec:
    """Thrust ``f = c_f omega^2`` (eq. 2), N."""
    w = np.asarray(omega, dtype=float)
    return rotor.c_f * w * w
