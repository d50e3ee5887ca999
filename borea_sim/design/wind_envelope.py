"""Wind envelope: the steady wind the tilt limit and the drag model allow (docs/gnc.md §8, W1–W4).

In steady flight at ground velocity ``v`` and acceleration ``a`` in a wind ``w`` the thrust direction
``b3`` and the thrust ``T`` balance gravity, inertia and drag (eqs. 2–3 with the rotor drag of
Martin & Salaün 2010 and the body's parasitic drag, as in :mod:`borea_sim.plant.aerodynamics`)::

    T b3 = m (a + g e3) − D(u, b3, T),     u = v − w  (air-relative velocity)                 (W1)
    D = −m k(T) (u − (u·b3) b3) − ½ ρ |u| C_dA u,   k(T) = k_h √(T / (m g))                    (W2)

(``k_h`` the hover drag rate of ``config/vehicle.yaml``; rotor drag ∝ Σω ∝ √T). The tilt is
``ϑ = acos(b3 · e3)``. To first order (hover, ϑ small, ``C_dA`` of the side face):

    g tan ϑ ≈ k_h W + ½ ρ C_dA W² / m                                                         (W3)

so the hover envelope for a tilt limit ``ϑ_max`` is the positive root
``W_h = (−k_h + √(k_h² + 2 ρ C_dA g tan ϑ_max / m)) / (ρ C_dA / m)``.                           (W4)

:func:`hover_wind_limit` solves (W1)–(W2) exactly (fixed point, bisection on ``W``);
:func:`mission_wind_limit` does the same along a reference trajectory, worst wind direction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from borea_sim.maths.arrays import Vec
from borea_sim.plant.vehicle import VehicleParams

__all__ = ["equilibrium_tilt", "first_order_hover_wind_limit", "hover_wind_limit", "mission_wind_limit"]


def _drag_rate(vehicle: VehicleParams) -> float:
    """Hover linear drag rate ``k_h = 4 c_w ω_h / m`` (1/s) of the rotor-drag model."""
    return 4.0 * vehicle.rotor.drag_coeff * vehicle.hover_speed_rad_s / vehicle.mass_kg


def equilibrium_tilt(air_velocity_L: Sequence[float], accel_L: Sequence[float], vehicle: VehicleParams,
                     gravity_m_s2: float, air_density_kg_m3: float, iterations: int = 50) -> float:
    """Tilt (rad) that realises ``accel_L`` at the air-relative velocity ``air_velocity_L`` (W1–W2)."""
    m, g = vehicle.mass_kg, gravity_m_s2
    k_h = _drag_rate(vehicle)
    cda = np.asarray(vehicle.parasitic_drag_area_m2, dtype=float)
    u = np.asarray(air_velocity_L, dtype=float)
    need = m * (np.asarray(accel_L, dtype=float) + np.array([0.0, 0.0, g]))
    b3 = np.array([0.0, 0.0, 1.0])
    thrust = m * g
    for _ in range(iterations):
        k = k_h * math.sqrt(max(thrust, 0.0) / (m * g))
        u_perp = u - float(u @ b3) * b3
        # parasitic drag in body axes: side area for the in-plane part, top area along b3
        u_ax = float(u @ b3) * b3
        d_par = -0.5 * air_density_kg_m3 * float(np.linalg.norm(u)) * (cda[0] * u_perp + cda[2] * u_ax)
        drag = -m * k * u_perp + d_par
        f = need - drag
        thrust = float(np.linalg.norm(f))
        b3 = f / thrust
    return math.acos(max(-1.0, min(1.0, float(b3[2]))))


def first_order_hover_wind_limit(max_tilt_rad: float, vehicle: VehicleParams, gravity_m_s2: float,
                                 air_density_kg_m3: float) -> float:
    """(W4): the root of ``g tan ϑ_max = k_h W + ½ ρ C_dA W² / m``."""
    k = _drag_rate(vehicle)
    c = 0.5 * air_density_kg_m3 * float(vehicle.parasitic_drag_area_m2[0]) / vehicle.mass_kg
    rhs = gravity_m_s2 * math.tan(max_tilt_rad)
    return (-k + math.sqrt(k * k + 4.0 * c * rhs)) / (2.0 * c)


def _bisect(tilt_of_w, max_tilt_rad: float, w_hi: float = 50.0) -> float:
    lo, hi = 0.0, w_hi
    if tilt_of_w(hi) <= max_tilt_rad:
        return hi
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if tilt_of_w(mid) <= max_tilt_rad:
            lo = mid
        else:
            hi = mid
    return lo


def hover_wind_limit(max_tilt_rad: float, vehicle: VehicleParams, gravity_m_s2: float,
                     air_density_kg_m3: float) -> float:
    """Largest steady wind (m/s) in which hovering needs at most ``max_tilt_rad`` (exact W1–W2)."""
    return _bisect(lambda w: equilibrium_tilt((-w, 0.0, 0.0), (0.0, 0.0, 0.0), vehicle, gravity_m_s2,
                                              air_density_kg_m3), max_tilt_rad)


def mission_wind_limit(velocity_ref_L: Vec, accel_ref_L: Vec, max_tilt_rad: float, vehicle: VehicleParams,
                       gravity_m_s2: float, air_density_kg_m3: float, directions: int = 16,
                       stride: int = 10) -> tuple[float, float]:
    """Largest steady wind (m/s) for which the reference ``(v_ref(t), a_ref(t))`` (rows, L, m/s and
    m/s²) needs at most ``max_tilt_rad`` at every sample, and the worst wind direction (rad, L).

    Evaluated every ``stride`` samples for ``directions`` horizontal wind directions.
    """
    v = np.asarray(velocity_ref_L, dtype=float)[::stride]
    a = np.asarray(accel_ref_L, dtype=float)[::stride]
    best, worst_dir = math.inf, 0.0
    for j in range(directions):
        ang = 2.0 * math.pi * j / directions
        e = np.array([math.cos(ang), math.sin(ang), 0.0])

        def tilt(w: float, e: Vec = e) -> float:
            return max(equilibrium_tilt(v[i] - w * e, a[i], vehicle, gravity_m_s2, air_density_kg_m3,
                                        iterations=25) for i in range(len(v)))

        lim = _bisect(tilt, max_tilt_rad, w_hi=30.0)
        if lim < best:
            best, worst_dir = lim, ang
    return best, worst_dir
