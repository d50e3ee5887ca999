"""Tilt authority from the thrust headroom: the demand limit ``control.max_tilt_deg`` (docs/gnc.md §8, A1–A4).

At a total tilt ``ϑ`` the collective thrust acceleration ``a_c`` (eq. 3, thrust along ``b3``) gives the
vertical acceleration ``a_c cos ϑ − g``. The tilt is limited so that, with every rotor inside its cap and
the attitude loop's reserve kept on the most loaded rotor, the vehicle keeps a prescribed vertical
authority ``a_v`` above hover:

    f_max = c_f ω_max²                      (eq. 5: one rotor at full voltage)                         (A1)
    Δf    = J_y α_att / d                    (pair differential for the attitude loop's angular
                                             acceleration α_att = k_q sin ϑ_e / T², W9; d hub-hub)  (A2)
    a_c   = 4 (r_max f_max − Δf) / m         (collective left with rotor cap r_max and the reserve)   (A3)
    cos ϑ_max = (g + a_v) / a_c                                                                         (A4)

The inputs are the GNC's own model (nominal vehicle, control eigenvalues and limits); nothing here is
tuned. ``a_v = g`` keeps, at the tilt limit, the vertical thrust-to-weight 2 that multirotor practice
asks of the whole airframe (hover at no more than half thrust), so a climb, a descent being arrested or a
down-gust is flown with the same authority at the tilt limit as a T/W-2 vehicle has at hover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from borea_sim.control.horizontal import HorizontalLaw
from borea_sim.gnc_params import ControlParams
from borea_sim.plant.vehicle import VehicleParams

__all__ = ["TiltAuthority", "tilt_authority"]


@dataclass(frozen=True)
class TiltAuthority:
    """The terms of (A1)–(A4)."""

    rotor_max_thrust_N: float        #: f_max (A1)
    attitude_reserve_N: float        #: Δf (A2)
    attitude_accel_rad_s2: float     #: α_att of W9
    collective_accel_m_s2: float     #: a_c (A3)
    vertical_authority_m_s2: float   #: a_v
    max_tilt_deg: float              #: ϑ_max (A4)
    thrust_to_weight: float          #: 4 f_max / (m g)


def tilt_authority(control: ControlParams, vehicle: VehicleParams, gravity_m_s2: float, control_dt_s: float,
                   vertical_authority_g: float = 1.0) -> TiltAuthority:
    """(A1)–(A4): the largest tilt at which ``vertical_authority_g · g`` of vertical acceleration above hover
    remains with the rotors at ``control.max_thrust_ratio`` and the W9 attitude reserve kept."""
    rotor = vehicle.rotor
    f_max = rotor.c_f * rotor.omega_max_rad_s ** 2
    k_q = HorizontalLaw(control.horizontal_eigenvalues, math.radians(45.0)).c[1]
    tilt_err = math.radians(control.max_tilt_error_deg if control.max_tilt_error_deg is not None else 90.0)
    alpha = k_q * math.sin(tilt_err) / control_dt_s ** 2
    reserve = max(vehicle.inertia_kg_m2[0], vehicle.inertia_kg_m2[1]) * alpha / vehicle.frame_diameter_m
    a_c = 4.0 * (control.max_thrust_ratio * f_max - reserve) / vehicle.mass_kg
    a_v = vertical_authority_g * gravity_m_s2
    ratio = (gravity_m_s2 + a_v) / a_c
    tilt = math.degrees(math.acos(ratio)) if 0.0 < ratio < 1.0 else 0.0   # a_c <= 0: no reserve left
    return TiltAuthority(f_max, reserve, alpha, a_c, a_v, tilt,
                         4.0 * f_max / (vehicle.mass_kg * gravity_m_s2))
