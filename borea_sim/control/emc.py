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
from borea_sim.control.actuation import ACT, DEMAND, RotorActuation, actuate, rotor_momentum_of
from borea_sim.control.horizontal import HorizontalLaw, horizontal_command
from borea_sim.gnc_params import ControlParams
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

__all__ = ["EmcController", "emc_step", "paper_axes", "thrust_envelope", "vertical_law", "vertical_law_of"]


# Layout of the EMC law's constant vector (:meth:`EmcController._law`).
E_G, E_A_MIN, E_A_MAX, E_KZ, E_KV, E_KPSI, E_KR, E_C1, E_C2, E_C3, E_C4, E_QMAX, E_LIMIT, E_DQMAX = range(14)
E_SIZE = 14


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


def paper_axes(v_L: tuple[float, float, float] | tuple[float, ...]) -> tuple[float, float]:
    """Eq. (11): L components ``(r_x, r_y)`` → the paper's ``(x, y) = (−r_y, r_x)``."""
    return -v_L[1], v_L[0]


def thrust_envelope(params: ControlParams, vehicle: VehicleParams) -> tuple[float, float]:
    """``(a_min, a_max)``: bounds of the commanded thrust acceleration (m/s²) as fractions of the four
    rotors' maximum ``4 c_f ω_max² / m``; guidance plans within ``a_max`` too."""
    rotor = vehicle.rotor
    a_full = 4.0 * rotor.c_f * rotor.omega_max_rad_s ** 2 / vehicle.mass_kg
    return params.min_thrust_ratio * a_full, params.max_thrust_ratio * a_full


@njit
def emc_step(law: Vec, act: Vec, omega: Vec, omega_next: Vec, target: Vec, normalized: Vec, demand: Vec,
             out: Vec, qw: float, qx: float, qy: float, qz: float,
             ref_x: float, ref_y: float, ref_z: float, ref_vx: float, ref_vy: float, ref_vz: float,
             ref_ax: float, ref_ay: float, ref_az: float, ref_jx: float, ref_jy: float, ref_sx: float,
             ref_sy: float, ref_yaw: float,
             est_x: float, est_y: float, est_z: float, est_vx: float, est_vy: float, est_vz: float,
             est_dx: float, est_dy: float, est_dz: float, tilt_x: float, tilt_y: float, rate_x: float,
             rate_y: float, dist_x: float, dist_y: float, yaw: float, yaw_rate: float, yaw_dist: float,
             wx: float, wy: float, wz: float) -> int:
    """One armed, flying EMC step (steps 1–5 of the module docstring) on floats.

    Inputs: the law's constants ``law`` (``E_*``), the actuation's ``act`` (``ACT``), the
    rotor-speed model ``omega``; the estimate's attitude quaternion ``q``, the reference (L frame;
    jerk and snap horizontal), the estimate (L; tilt, tilt rate and tilt disturbance on the paper axes (11), spin
    angle, rate and disturbance, body rate ``ω``). Outputs: ``omega_next``, the command's ``target``
    speeds and ``normalized`` voltages, ``demand`` as :func:`~borea_sim.control.actuation.actuate`
    writes it, and ``out = (a, u_z, q̈_x, q̈_y, ψ̈, tilt_limited)`` of the embedded-model command.
    Returns :func:`~borea_sim.control.actuation.actuate`'s status (−1: non-finite demand).
    """
    T, g = act[ACT.T], law[E_G]
    phi, theta, psi = euler123_of(qw, qx, qy, qz)
    # 1. vertical (27) and thrust (12)
    u_z = vertical_law_of(ref_z, ref_vz, ref_az, est_z, est_vz, est_dz, law[E_KZ], law[E_KV], T)
    cc = math.cos(phi) * math.cos(theta)
    a = py_min(py_max((g + u_z) / cc, law[E_A_MIN]), law[E_A_MAX])
    # 2. horizontal, per paper axis of (16), with α = a T² (17)
    q_ddx, q_ddy, limited = horizontal_command(
        law[E_C1], law[E_C2], law[E_C3], law[E_C4], law[E_QMAX], law[E_LIMIT] != 0.0, law[E_DQMAX], a, T,
        ref_x, ref_y, ref_vx, ref_vy, ref_ax, ref_ay, ref_jx, ref_jy, ref_sx, ref_sy,
        est_x, est_y, est_vx, est_vy, est_dx, est_dy, tilt_x, tilt_y, rate_x, rate_y, dist_x, dist_y)
    # 3. spin, same form as (27)
    e_psi = remainder(ref_yaw - yaw, 2.0 * math.pi)
    u_psi = (law[E_KPSI] * e_psi - law[E_KR] * yaw_rate * T) / (T * T) - yaw_dist
    # 4. feedback linearisation → torque (5), (7), (10)
    dphi, dtheta, dpsi = euler_rates_of(theta, psi, wx, wy, wz)
    ddphi, ddtheta, ddpsi = euler_accelerations_of(phi, theta, dphi, dtheta, q_ddx, q_ddy, u_psi)
    wdx, wdy, wdz = body_angular_acceleration_of(theta, psi, dphi, dtheta, dpsi, ddphi, ddtheta, ddpsi)
    mx, my, mz = torque_from_acceleration_of(act[ACT.J], act[ACT.J + 1], act[ACT.J + 2], wx, wy, wz, wdx, wdy,
                                             wdz, rotor_momentum_of(act, omega))
    # 5. dispatching, rotor speeds and the inverse of (6)
    status = actuate(act, act[ACT.mass] * a, mx, my, mz, omega, omega_next, target, normalized, demand)
    if status > 0:  # desaturated: the embedded models integrate the collective the rotors were given
        a = demand[DEMAND.thrust] / act[ACT.mass]
    out[0] = a
    out[1] = a * cc - g
    out[2] = q_ddx
    out[3] = q_ddy
    out[4] = u_psi
    out[5] = 1.0 if limited else 0.0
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
            None if params.max_tilt_error_deg is None else math.radians(params.max_tilt_error_deg))

        #: constants of :func:`emc_step` (``E_*`` layout), fixed at construction
        self._law = np.zeros(E_SIZE)
        h = self.horizontal
        self._law[:] = (self.g, self.a_min, self.a_max, *self.k_vertical, *self.k_spin, *h.c, h.q_max,
                        1.0 if h.limit_total_tilt else 0.0, math.nan if h.dq_max is None else h.dq_max)
        self._out = np.zeros(6)

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """One armed, flying control step at ``nav.stamp_ns`` (idle: :meth:`RotorActuation.update`):
        :func:`emc_step`."""
        old = self.omega_model
        new, target, normalized = np.empty(4), np.empty(4), np.empty(4)
        rj, rs = ref.jerk_m_s3, ref.snap_m_s4
        status = emc_step(self._law, self._act, old, new, target, normalized, self._demand, self._out,
                          *nav.orientation_wxyz, *ref.position_m, *ref.velocity_m_s, *ref.acceleration_m_s2,
                          rj[0], rj[1], rs[0], rs[1], ref.yaw_rad,
                          *nav.position_m, *nav.velocity_m_s, *nav.accel_disturbance_m_s2, *nav.tilt,
                          *nav.tilt_rate_1_s, *nav.tilt_disturbance_1_s2, nav.yaw_rad, nav.yaw_rate_rad_s,
                          nav.yaw_disturbance_rad_s2, *nav.angular_velocity_rad_s)
        a, u_z, q_ddx, q_ddy, u_psi, limited = self._out.tolist()
        self.horizontal.tilt_limited = limited != 0.0
        cmd = self._commit(nav.stamp_ns, status, old, new, target, normalized)
        return cmd, EmcCommand(nav.stamp_ns, a, u_z, (q_ddx, q_ddy), u_psi)
