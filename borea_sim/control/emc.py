"""Control (section 6): EMC laws, feedback linearisation, dispatching and rotor-command inversion.

One call of :meth:`EmcController.update` per control step maps the navigation estimate and the guidance
reference to the rotor command and to the :class:`EmcCommand` that drives the embedded models:

1. vertical law (27): ``u_z = ū_z + k_z δz + k_v δv − ẑ_d`` (model units), thrust acceleration
   ``a = (g + u_z)/(cos φ cos θ)`` within the thrust envelope (12);
2. horizontal law per axis (:mod:`horizontal_control`) with gains recomputed from ``α(i) = a T²`` and
   the accelerating disturbance allocated to a tilt offset;
3. spin law (same form as (27));
4. exact feedback linearisation to body torques (:mod:`feedback_linearisation`);
5. dispatching (8)–(9) with saturation priorities, rotor speeds ``ω = √(f/c_f)`` and the inverse of the
   rotor dynamics (6) over one control step, against an internal rotor-speed model.
"""

from __future__ import annotations

import math

from borea_sim.control.actuation import RotorActuation
from borea_sim.control.feedback_linearisation import (
    body_angular_acceleration,
    euler_accelerations,
    euler_rates,
    torque_from_acceleration,
)
from borea_sim.control.horizontal import HorizontalLaw
from borea_sim.frames import quat_to_euler123
from borea_sim.gnc_params import ControlParams
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.pole_placement import chain2_feedback
from borea_sim.signals import EmcCommand, GuidanceState, NavEstimate, RotorCommand

__all__ = ["EmcController", "paper_axes", "thrust_envelope", "vertical_law"]


def vertical_law(ref_z: float, ref_vz: float, ref_az: float, z: float, vz: float, dz: float,
                 gains: tuple[float, float], T: float) -> float:
    """Eq. (27) in physical units: the net vertical acceleration command (m/s²).

    In model units ``u = ū + k_z (z_r − ẑ) + k_v (v_r − v̂) − ẑ_d`` with ``v = ż T``, ``u = z̈ T²``.
    """
    k_z, k_v = gains
    u = ref_az * T * T + k_z * (ref_z - z) + k_v * (ref_vz - vz) * T - dz * T * T
    return u / (T * T)


def paper_axes(v_L: tuple[float, float, float] | tuple[float, ...]) -> tuple[float, float]:
    """Eq. (11): L components ``(r_x, r_y)`` → the paper's ``(x, y) = (−r_y, r_x)``."""
    return -v_L[1], v_L[0]


def thrust_envelope(params: ControlParams, vehicle: VehicleParams) -> tuple[float, float]:
    """``(a_min, a_max)``: bounds of the commanded thrust acceleration (m/s²) as fractions of the four
    rotors' maximum ``4 c_f ω_max² / m``; guidance plans within ``a_max`` too."""
    rotor = vehicle.rotor
    a_full = 4.0 * rotor.c_f * rotor.omega_max_rad_s ** 2 / vehicle.mass_kg
    return params.min_thrust_ratio * a_full, params.max_thrust_ratio * a_full


class EmcController(RotorActuation):
    """The EMC control unit of one vehicle (satisfies :class:`borea_sim.control.base.Controller`)."""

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

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """One armed, flying control step at ``nav.stamp_ns`` (idle: :meth:`RotorActuation.update`)."""
        T, g = self.T, self.g
        stamp = nav.stamp_ns
        phi, theta, psi = quat_to_euler123(nav.orientation_wxyz)
        # 1. vertical (27) and thrust (12)
        u_z = vertical_law(ref.position_m[2], ref.velocity_m_s[2], ref.acceleration_m_s2[2],
                           nav.position_m[2], nav.velocity_m_s[2], nav.accel_disturbance_m_s2[2],
                           self.k_vertical, T)
        cc = math.cos(phi) * math.cos(theta)
        a = min(max((g + u_z) / cc, self.a_min), self.a_max)
        # 2. horizontal, per paper axis
        tilt_acc = self.horizontal.command(ref, nav, a, T)
        # 3. spin
        k_psi, k_r = self.k_spin
        e_psi = math.remainder(ref.yaw_rad - nav.yaw_rad, 2.0 * math.pi)
        u_psi = (k_psi * e_psi - k_r * nav.yaw_rate_rad_s * T) / (T * T) - nav.yaw_disturbance_rad_s2
        # 4. feedback linearisation → torque
        w = nav.angular_velocity_rad_s
        rates = euler_rates(theta, psi, w)
        accels = euler_accelerations(phi, theta, rates, tilt_acc, u_psi)
        wdot = body_angular_acceleration(theta, psi, rates, accels)
        omega = self.omega_model.tolist()
        torque = torque_from_acceleration(self.inertia, w, wdot, self.rotor_momentum(omega))
        # 5. dispatching, rotor speeds and the inverse of (6)
        cmd = self._actuate(stamp, self.vehicle.mass_kg * a, torque, omega)
        emc = EmcCommand(stamp, a, a * cc - g, tilt_acc, u_psi)
        return cmd, emc
