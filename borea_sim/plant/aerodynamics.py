"""Rotor drag and body parasitic drag (the ``d_k`` of eq. 2 and part of ``d`` in eq. 3).

* Rotor drag (Martin & Salaün 2010; Mahony, Kumar & Corke 2012): a rotor spinning at ``omega_k`` whose
  hub moves at ``w`` relative to the air feels a force opposite to the in-plane part of ``w``,
  proportional to ``omega_k`` (blade flapping + induced drag, linear in the advance ratio):
  ``d_k = -c_w omega_k (w - (w . v_k) v_k)``. The hub air velocity is ``v_B + omega_B x a_k - wind_B``.
* Parasitic drag of the airframe: ``-1/2 rho |u| (C_d A)_i u_i`` per body axis, ``u`` the body air
  velocity (quadratic bluff-body law, Hoerner 1965).

``c_w`` is derived from the whole-vehicle *linear drag rate* ``k`` (1/s) at hover, the quantity that
identification papers report: four rotors at ``omega_h`` give ``m k = 4 c_w omega_h``.

The scalar kernels are numba-compiled (see :mod:`borea_sim._compiled.jit`) and called by the plant derivative.
"""

from __future__ import annotations

import math

from borea_sim._compiled.jit import njit

__all__ = ["parasitic_drag", "rotor_drag", "rotor_drag_coefficient"]


def rotor_drag_coefficient(drag_rate_per_s: float, mass_kg: float, omega_hover_rad_s: float) -> float:
    """``c_w = k m / (4 omega_h)`` in N/((rad/s)(m/s)), from the hover linear drag rate ``k``."""
    return drag_rate_per_s * mass_kg / (4.0 * omega_hover_rad_s)


@njit
def rotor_drag(c_w: float, omega: float, wx: float, wy: float, wz: float,
               nx: float, ny: float, nz: float) -> tuple[float, float, float]:
    """``-c_w omega w_perp`` with ``w_perp`` the part of the hub air velocity ``w`` normal to axis ``n``."""
    dot = wx * nx + wy * ny + wz * nz
    k = -c_w * omega
    return k * (wx - dot * nx), k * (wy - dot * ny), k * (wz - dot * nz)


@njit
def parasitic_drag(rho: float, cda_x: float, cda_y: float, cda_z: float,
                   ux: float, uy: float, uz: float) -> tuple[float, float, float]:
    """``-1/2 rho |u| (C_d A)_i u_i`` in body axes, N (``u`` = body velocity w.r.t. the air)."""
    k = -0.5 * rho * math.sqrt(ux * ux + uy * uy + uz * uz)
    return k * cda_x * ux, k * cda_y * uy, k * cda_z * uz
