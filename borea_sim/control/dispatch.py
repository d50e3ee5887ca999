"""Nominal dispatching, eqs. (8)–(9): rotor thrusts ↔ (collective thrust, body torque).

With nominal thrust axes ``v_k = b3``, arms ``a_k`` of the "+" layout and ``m_k = kappa f_k``
(``kappa = c_m / c_f``), eq. (8) reduces to the 4×4 map

.. math::

    \\begin{bmatrix} F_z \\\\ M_x \\\\ M_y \\\\ M_z \\end{bmatrix} = B f, \\quad
    B = \\begin{bmatrix} 1 & 1 & 1 & 1 \\\\ 0 & d/2 & 0 & -d/2 \\\\ -d/2 & 0 & d/2 & 0 \\\\
        -\\kappa & \\kappa & -\\kappa & \\kappa \\end{bmatrix}

(rows: ``B_z`` third row, ``B_mxy``, ``B_mz`` of eq. 9). Its inverse is
``f_k = F/4 + (Mx, My) terms ± Mz / (4 kappa)``.

Saturation (:meth:`Dispatcher.thrusts`): each ``f_k`` must lie in ``[f_min, f_max]``. Priority, from
most to least important: roll/pitch torque, collective thrust, yaw torque — PX4's mixer desaturation
(``MultirotorMixer``: roll/pitch are kept, thrust is shifted to make room, yaw goes first). When
``B^-1 w`` is infeasible:

1. roll/pitch are scaled down (keeping their direction) only if their differential alone spans more than
   ``f_max − f_min``;
2. the collective ``F/4`` is shifted by the least amount that puts every ``F/4 + (roll/pitch)_k`` inside
   the bounds (down when the most loaded rotor would pass ``f_max``, up when the least loaded would
   pass ``f_min``);
3. the yaw torque is scaled to the largest feasible fraction on top.

The attitude is what keeps the vehicle upright: a saturated collective that starved roll/pitch (the
order before issue 17) let a vehicle short of thrust — a sagging battery, weak motors — lose its attitude
and flip, where giving up some thrust for a moment costs only altitude.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import py_max, py_min
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.plant.vehicle import VehicleParams

__all__ = ["WRENCH", "Dispatcher", "dispatch", "non_finite_demand"]

#: The wrench of eq. (8), in the order of ``B``'s rows: collective thrust ``F_z`` (N), body torque (N m)
#: (the actuation kernels' ``demand``).
WRENCH = Layout("Wrench", thrust=1, torque=3)

_EPS = 1e-12


@njit
def _clip(v: float, lo: float, hi: float) -> float:
    """``numpy.clip`` of one float."""
    return hi if v > hi else (lo if v < lo else v)


@njit
def _max_fraction(base: Vec, direction: Vec, lo: float, hi: float) -> float:
    """Largest ``alpha`` in [0, 1] with ``lo <= base + alpha direction <= hi`` (``base`` feasible)."""
    alpha = 1.0
    for k in range(base.shape[0]):
        b, d = base[k], direction[k]
        if d > _EPS:
            alpha = py_min(alpha, (hi - b) / d)
        elif d < -_EPS:
            alpha = py_min(alpha, (lo - b) / d)
    return py_max(0.0, alpha)


def non_finite_demand(thrust_N: float, torque_x: float, torque_y: float, torque_z: float) -> ValueError:
    """The error for a command that is not finite (the dispatcher's, and the actuation kernels' caller's)."""
    return ValueError(f"need a finite thrust and a finite torque of 3 elements, got {thrust_N}, "
                      f"{[torque_x, torque_y, torque_z]}")


@njit
def dispatch(rows: Vec, lo: float, hi: float, thrust_N: float, torque_x: float, torque_y: float,
             torque_z: float, f: Vec) -> bool:
    """Rotor thrusts ``f`` (4,) for the command, with the saturation priorities of the module docstring.

    ``rows`` is ``B⁻¹`` row-major (16,); ``B⁻¹ w`` is summed as ``(c0 F + c2 My) + (c1 Mx + c3 Mz)``,
    like numpy's 4×4 matrix-vector product. Returns whether the command had to be modified. The
    command must be finite (:meth:`Dispatcher.thrust_list` checks).
    """
    f_thrust = np.empty(4)
    f_rp = np.empty(4)
    f_yaw = np.empty(4)
    for k in range(4):
        r0, r1, r2, r3 = rows[4 * k], rows[4 * k + 1], rows[4 * k + 2], rows[4 * k + 3]
        f[k] = (r0 * thrust_N + r2 * torque_y) + (r1 * torque_x + r3 * torque_z)
        f_thrust[k] = r0 * thrust_N
        f_rp[k] = r1 * torque_x + r2 * torque_y
        f_yaw[k] = r3 * torque_z
    f_lo, f_hi = f[0], f[0]   # min(f), max(f) as the builtins scan them
    for k in range(1, 4):
        f_lo = py_min(f_lo, f[k])
        f_hi = py_max(f_hi, f[k])
    if f_lo >= lo - _EPS and f_hi <= hi + _EPS:
        for k in range(4):
            f[k] = _clip(f[k], lo, hi)
        return False
    rp_lo, rp_hi = f_rp[0], f_rp[0]
    for k in range(1, 4):
        rp_lo = py_min(rp_lo, f_rp[k])
        rp_hi = py_max(rp_hi, f_rp[k])
    beta = 1.0
    if rp_hi - rp_lo > hi - lo:  # 1. the roll/pitch differential alone does not fit: scale it
        beta = (hi - lo) / (rp_hi - rp_lo)
    base = np.empty(4)
    for k in range(4):  # 2. shift the collective (per rotor, f_thrust[k] = F/4) to make room
        base[k] = _clip(f_thrust[k], lo - beta * rp_lo, hi - beta * rp_hi) + beta * f_rp[k]
    alpha = _max_fraction(base, f_yaw, lo, hi)  # 3. give up (part of) yaw
    for k in range(4):
        f[k] = _clip(base[k] + alpha * f_yaw[k], lo, hi)
    return True


class Dispatcher:
    """Map between rotor thrusts and the (thrust, torque) command, eqs. (8)–(9).

    Parameters
    ----------
    vehicle : VehicleParams
    f_min_N, f_max_N : float, optional
        Per-rotor thrust bounds; default 0 and ``c_f omega_max^2``.

    Attributes
    ----------
    B, B_inv : (4, 4) arrays
        Nominal dispatching matrix (rows F_z, M_x, M_y, M_z) and its inverse.
    """

    def __init__(self, vehicle: VehicleParams, f_min_N: float | None = None,
                 f_max_N: float | None = None) -> None:
        d2 = vehicle.arm_length_m
        kappa = vehicle.rotor.kappa_m
        s = np.asarray(vehicle.spin_sign, dtype=float)
        self.B: Vec = np.array([
            [1.0, 1.0, 1.0, 1.0],
            [0.0, d2, 0.0, -d2],
            [-d2, 0.0, d2, 0.0],
            kappa * s,
        ])
        self.B_inv: Vec = np.linalg.inv(self.B)
        self.f_min_N = 0.0 if f_min_N is None else float(f_min_N)
        self.f_max_N = vehicle.rotor.thrust_max_N if f_max_N is None else float(f_max_N)
        if not 0.0 <= self.f_min_N < self.f_max_N:
            raise ValueError(f"need 0 <= f_min < f_max, got {self.f_min_N}, {self.f_max_N}")
        self._rows: Vec = np.ascontiguousarray(self.B_inv, dtype=float).reshape(16)  # kernel path

    def wrench(self, f: ArrayLike) -> tuple[float, Vec]:
        """``(F_z, torque_B)`` produced by rotor thrusts ``f`` (4,) under the nominal map ``B``."""
        w = self.B @ np.asarray(f, dtype=float)
        return float(w[WRENCH.thrust]), w[WRENCH.slice("torque")]

    def thrusts(self, thrust_N: float, torque_B: ArrayLike) -> tuple[Vec, bool]:
        """Rotor thrusts for a commanded collective thrust and body torque, with saturation priority.

        Returns
        -------
        f : (4,) array
            Feasible thrusts in ``[f_min, f_max]``.
        saturated : bool
            True if the command had to be modified.

        Raises
        ------
        ValueError
            Non-finite command or torque not of 3 elements.
        """
        tau = np.asarray(torque_B, dtype=float).reshape(-1)
        if tau.shape != (3,) or not np.isfinite(thrust_N) or not np.all(np.isfinite(tau)):
            raise ValueError(f"need a finite thrust and a finite torque of 3 elements, got {thrust_N}, {tau}")
        tx, ty, tz = tau.tolist()
        f, saturated = self.thrust_list(float(thrust_N), tx, ty, tz)
        return np.array(f), saturated

    def thrust_list(self, thrust_N: float, torque_x: float, torque_y: float, torque_z: float
                    ) -> tuple[list[float], bool]:
        """:meth:`thrusts` on plain floats (the controller's per-step path); ``f`` comes back as a list.

        Raises
        ------
        ValueError
            Non-finite command.
        """
        if not (math.isfinite(thrust_N) and math.isfinite(torque_x) and math.isfinite(torque_y)
                and math.isfinite(torque_z)):
            raise non_finite_demand(thrust_N, torque_x, torque_y, torque_z)
        f = np.empty(4)
        saturated = dispatch(self._rows, self.f_min_N, self.f_max_N, thrust_N, torque_x, torque_y, torque_z,
                             f)
        return f.tolist(), bool(saturated)

