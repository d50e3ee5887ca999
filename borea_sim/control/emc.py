"""Control (section 6): EMC laws, feedback linearisation, dispatching and rotor-command inversion.

One call of :meth:`EmcController.update` per control step maps the navigation estimate and the guidance
reference to the rotor command and to the :class:`EmcCommand` that drives the embedded models:

1. vertical law (27): ``u_z = ū_z + k_z δz + k_v δv − ẑ_d`` (model units), thrust acceleration
   ``a = (g + u_z)/(cos φ cos θ)`` within the thrust envelope (12);
2. horizontal law per axis (:mod:`horizontal_control`) with gains recomputed from ``α(i) = a T²`` and
   the accelerating disturbance allocated to a tilt offset;
3. spin law (same form as (27));
4. exact feedback linearisation to body torques (:mod:`borea_sim.maths.kinematics`);
5. dispatching (8)–(9) with saturation priorities, rotor speeds ``ω = √(f/c_f)`` and the inverse of the
   rotor dynamics (6) over one control step, against an internal rotor-speed model.
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import py_max, py_min, remainder
from borea_sim.control.actuation import ACT, RotorActuation, actuate, rotor_momentum_of
from borea_sim.control.authority import tilt_authority
from borea_sim.control.base import COMMAND, ESTIMATE, REFERENCE, emc_command, pack_estimate, pack_reference
from borea_sim.control.dispatch import WRENCH
from borea_sim.control.horizontal import H, HorizontalLaw, horizontal_command
from borea_sim.gnc_params import ControlParams
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import euler123_of
from borea_sim.maths.kinematics import (
    body_angular_acceleration_of,
    euler_accelerations_of,
    euler_rates_of,
    torque_from_acceleration_of,
)
from borea_sim.maths.pole_placement import chain2_feedback
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

__all__ = ["LAW", "EmcController", "emc_step", "thrust_envelope", "vertical_law", "vertical_law_of"]


#: The EMC law's constants (:meth:`EmcController.__init__`): gravity, the thrust envelope (12), the
#: vertical and spin gains of (27), the horizontal law's constants
#: (:data:`~borea_sim.control.horizontal.H`).
LAW = Layout("EmcLaw", g=1, a_min=1, a_max=1, k_z=1, k_v=1, k_psi=1, k_r=1, horizontal=H.size)


def vertical_law(ref_z: float, ref_vz: float, ref_az: float, z: float, vz: float, dz: float,
                 gains: tuple[float, float], T: float) -> float:
    """Eq. (27) in physical units: the net vertical acceleration command (m/s²).

    In model units ``u = ū + k_z (z_r − ẑ) + k_v (v_r − v̂) − ẑ_d`` with ``v = ż T``, ``u = z̈ T²``.
    """
    return vertical_law_of(ref_z, ref_vz, ref_az, z, vz, dz, gains[0], gains[1], T)  # type: ignore[no-any-return]


@njit
def vertical_law_of(ref_z: float, ref_vz: float, ref_az: float, z: float, vz: float, dz: float, k_z: float,
                    k_v: float, T: float) -> float:
    """:func:`vertical_law` with the gains ``(k_z, k_v)`` as floats (the kernel form)."""
    u = ref_az * T * T + k_z * (ref_z - z) + k_v * (ref_vz - vz) * T - dz * T * T
    return u / (T * T)  # type: ignore[no-any-return]


def thrust_envelope(params: ControlParams, vehicle: VehicleParams) -> tuple[float, float]:
    """``(a_min, a_max)``: bounds of the commanded thrust acceleration (m/s²) as fractions of the four
    rotors' maximum ``4 c_f ω_max² / m``; guidance plans within ``a_max`` too."""
    rotor = vehicle.rotor
    a_full = 4.0 * rotor.c_f * rotor.omega_max_rad_s ** 2 / vehicle.mass_kg
    return params.min_thrust_ratio * a_full, params.max_thrust_ratio * a_full


@njit
def emc_step(law: Vec, act: Vec, est: Vec, ref: Vec, omega: Vec, omega_next: Vec, target: Vec,
             normalized: Vec, demand: Vec, out: Vec) -> int:
    """One armed, flying EMC step (steps 1–5 of the module docstring).

    Inputs: the law's constants ``law`` (:data:`LAW`), the actuation's ``act``
    (:data:`~borea_sim.control.actuation.ACT`), the estimate ``est`` and the reference ``ref``
    (:data:`~borea_sim.control.base.ESTIMATE`, :data:`~borea_sim.control.base.REFERENCE`), the rotor-speed
    model ``omega``. Outputs: ``omega_next``, the command's ``target`` speeds and ``normalized`` voltages,
    ``demand`` as :func:`~borea_sim.control.actuation.actuate` writes it, and ``out`` the embedded-model
    command (:data:`~borea_sim.control.base.COMMAND`). Returns
    :func:`~borea_sim.control.actuation.actuate`'s status (−1: non-finite demand).
    """
    E, R, C = ESTIMATE, REFERENCE, COMMAND
    T, g = act[ACT.T], law[LAW.g]
    q = E.quat
    phi, theta, psi = euler123_of(est[q], est[q + 1], est[q + 2], est[q + 3])
    wx, wy, wz = est[E.omega], est[E.omega + 1], est[E.omega + 2]
    # 1. vertical (27) and thrust (12)
    u_z = vertical_law_of(ref[R.position + 2], ref[R.velocity + 2], ref[R.acceleration + 2],
                          est[E.position + 2], est[E.velocity + 2], est[E.accel_disturbance + 2],
                          law[LAW.k_z], law[LAW.k_v], T)
    cc = math.cos(phi) * math.cos(theta)
    a = py_min(py_max((g + u_z) / cc, law[LAW.a_min]), law[LAW.a_max])
    # 2. horizontal, per paper axis of (16), with α = a T² (17)
    q_ddx, q_ddy, limited = horizontal_command(law[LAW.horizontal:LAW.horizontal + H.size], a, T, ref, est)
    # 3. spin, same form as (27)
    e_psi = remainder(ref[R.yaw] - est[E.yaw], 2.0 * math.pi)
    u_psi = (law[LAW.k_psi] * e_psi - law[LAW.k_r] * est[E.yaw_rate] * T) / (T * T) - est[E.yaw_disturbance]
    # 4. feedback linearisation → torque (5), (7), (10)
    dphi, dtheta, dpsi = euler_rates_of(theta, psi, wx, wy, wz)
    ddphi, ddtheta, ddpsi = euler_accelerations_of(phi, theta, dphi, dtheta, q_ddx, q_ddy, u_psi)
    wdx, wdy, wdz = body_angular_acceleration_of(theta, psi, dphi, dtheta, dpsi, ddphi, ddtheta, ddpsi)
    mx, my, mz = torque_from_acceleration_of(act[ACT.J], act[ACT.J + 1], act[ACT.J + 2], wx, wy, wz, wdx, wdy,
                                             wdz, rotor_momentum_of(act, omega))
    # 5. dispatching, rotor speeds and the inverse of (6)
    status = actuate(act, act[ACT.mass] * a, mx, my, mz, omega, omega_next, target, normalized, demand)
    if status > 0:  # desaturated: the embedded models integrate the collective the rotors were given
        a = demand[WRENCH.thrust] / act[ACT.mass]
    out[C.a] = a
    out[C.u_z] = a * cc - g
    out[C.tilt_accel] = q_ddx
    out[C.tilt_accel + 1] = q_ddy
    out[C.spin_accel] = u_psi
    out[C.tilt_limited] = 1.0 if limited else 0.0
    return status  # type: ignore[no-any-return]


class EmcController(RotorActuation):
    """The EMC control unit of one vehicle (satisfies :class:`borea_sim.control.base.Controller`).

    The step's constants (gains, envelope, tilt bounds, vehicle) are packed for :func:`emc_step` at
    construction: build a new unit to change them.
    """

    def __init__(self, params: ControlParams, vehicle: VehicleParams, gravity_m_s2: float,
                 control_dt_s: float) -> None:
        super().__init__(vehicle, control_dt_s)
        self.params = params
        self.g = gravity_m_s2
        self.a_min, self.a_max = thrust_envelope(params, vehicle)
        self.k_vertical = chain2_feedback(params.vertical_eigenvalues)
        self.k_spin = chain2_feedback(params.spin_eigenvalues)
        self.horizontal = HorizontalLaw(
            params.horizontal_eigenvalues, math.radians(params.max_tilt_deg), params.limit_total_tilt,
            None if params.max_tilt_error_deg is None else math.radians(params.max_tilt_error_deg),
            gravity_m_s2, self._collective_cap(params, vehicle, gravity_m_s2, control_dt_s))

        #: constants of :func:`emc_step` (:data:`LAW`), fixed at construction
        self._law = np.zeros(LAW.size)
        self._law[:] = (self.g, self.a_min, self.a_max, *self.k_vertical, *self.k_spin,
                        *self.horizontal.constants.tolist())
        self._est = np.zeros(ESTIMATE.size)
        self._ref = np.zeros(REFERENCE.size)
        self._out = np.zeros(COMMAND.size)

    def _collective_cap(self, params: ControlParams, vehicle: VehicleParams, g: float, dt: float) -> float:
        """``a_c`` of (A3) for W11; without the W9 tilt-error bound (no attitude reserve defined) the
        thrust envelope's cap."""
        a_c = tilt_authority(params, vehicle, g, dt).collective_accel_m_s2
        return a_c if params.max_tilt_error_deg is not None and a_c > 0.0 else self.a_max

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """One armed, flying control step at ``nav.stamp_ns`` (idle: :meth:`RotorActuation.update`):
        :func:`emc_step`."""
        old = self.omega_model
        new, target, normalized = np.empty(4), np.empty(4), np.empty(4)
        status = emc_step(self._law, self._act, pack_estimate(nav, self._est), pack_reference(ref, self._ref),
                          old, new, target, normalized, self._demand, self._out)
        self.horizontal.tilt_limited = self._out.item(COMMAND.tilt_limited) != 0.0
        cmd = self._commit(nav.stamp_ns, status, old, new, target, normalized)
        return cmd, emc_command(nav.stamp_ns, self._out)
