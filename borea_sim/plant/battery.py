"""The flight battery: a pack of open-circuit voltage ``V_oc`` and internal resistance ``R`` whose bus
voltage sags under the motors' load (the ESC connects each motor to the bus at its duty cycle).

The paper's eq. (6) takes the command voltage as delivered (an ideal supply, ``R = 0``: the nominal
plant). With ``R > 0`` (a dispersed plant, ``config/dispersions/default.yaml``, 3S LiPo data-sheet
ranges) the bus voltage follows from the power the motors draw at their present speed, with the
brushless motor's steady-state current (torque constant ``k_t = k_e`` in SI units)::

    I_k = c_m w_k^2 / k_e + I_0,        P = sum_k (k_e w_k + R_m I_k) I_k
    V_bus I_bus = P,  V_bus = V_oc - R I_bus   =>   V_bus = (V_oc + sqrt(V_oc^2 - 4 R P)) / 2

(beyond the pack's maximum power ``V_oc^2 / 4R`` the bus collapses to ``V_oc / 2``). The motor sees
``V_k V_bus / V_oc``: the duty ``V_k / V_oc`` of the command on the sagging bus. The state of charge is
held over a flight (a 100 s mission uses ~10 % of a 2200 mAh pack; the drawn ``V_oc`` covers where in
its discharge the pack is).
"""

from __future__ import annotations

import math

from borea_sim._compiled.jit import njit

__all__ = ["bus_voltage"]


@njit
def bus_voltage(v_oc: float, r_int: float, omega0: float, omega1: float, omega2: float, omega3: float,
                c_m: float, k_e: float, r_m: float, i_0: float) -> float:
    """Bus voltage (V) of a pack ``(v_oc, r_int)`` feeding four motors at speeds ``omega_k`` (rad/s)."""
    p = 0.0
    for w in (omega0, omega1, omega2, omega3):
        w = max(w, 0.0)
        i = c_m * w * w / k_e + i_0
        p += (k_e * w + r_m * i) * i
    disc = v_oc * v_oc - 4.0 * r_int * p
    if disc <= 0.0:
        return 0.5 * v_oc
    return 0.5 * (v_oc + math.sqrt(disc))
