"""Control (section 6): EMC laws, feedback linearisation, dispatching and rotor-command inversion.

One call of :meth:`Controller.update` per control step maps the navigation estimate and the guidance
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

import numpy as np

from borea_sim.control.dispatch import Dispatcher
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
from borea_sim.signals import PHASE_IDLE, EmcCommand, GuidanceState, NavEstimate, RotorCommand

__all__ = ["Controller", "paper_axes", "thrust_envelope", "vertical_law"]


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


class Controller:
    """The control unit of one vehicle."""

    def __init__(self, params: ControlParams, vehicle: VehicleParams, gravity_m_s2: float,
                 control_dt_s: float) -> None:
        self.params = params
        self.vehicle = vehicle
        self.g = gravity_m_s2
        self.T = control_dt_s
        self.dispatcher = Dispatcher(vehicle)
        self.a_min, self.a_max = thrust_envelope(params, vehicle)
        self.k_vertical = chain2_feedback(params.vertical_eigenvalues)
        self.k_spin = chain2_feedback(params.spin_eigenvalues)
        self.horizontal = HorizontalLaw(params.horizontal_eigenvalues, math.radians(params.max_tilt_deg))
        self.omega_model = np.zeros(4)   # internal model of the rotor speeds (6)
        self.inertia = tuple(float(v) for v in vehicle.inertia_kg_m2)
        self.sigma = -np.asarray(vehicle.spin_sign, dtype=float)  # rotor spin directions
        self.saturated_steps = 0
        self.steps = 0
        self.w_hover = vehicle.hover_speed_rad_s
        # constants of the per-step scalar paths (same values the array functions of :mod:`rotor` use)
        self._sigma = tuple(float(v) for v in self.sigma)
        self._spin = tuple(-v for v in self._sigma)
        self._decay = math.exp(-vehicle.rotor.q_per_s * control_dt_s)
        if not control_dt_s > 0.0:
            raise ValueError(f"control_dt_s must be > 0, got {control_dt_s}")

    def update(self, nav: NavEstimate, ref: GuidanceState, armed: bool = True
               ) -> tuple[RotorCommand, EmcCommand]:
        """One control step at ``nav.stamp_ns``."""
        T, g = self.T, self.g
        stamp = nav.stamp_ns
        self.steps += 1
        if not armed or ref.phase_vertical == PHASE_IDLE:
            return self._idle(stamp, armed)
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
        s0, s1, s2, s3 = self._sigma
        h_r = self.vehicle.rotor.J_r * (s0 * omega[0] + s1 * omega[1] + s2 * omega[2] + s3 * omega[3])
        torque = torque_from_acceleration(self.inertia, w, wdot, h_r)
        # 5. dispatching, rotor speeds and the inverse of (6)
        tx, ty, tz = self._with_reaction(torque, omega)
        f, saturated = self.dispatcher.thrust_list(self.vehicle.mass_kg * a, tx, ty, tz)
        if saturated:
            self.saturated_steps += 1
        cmd = self._rotor_command(stamp, f, True)
        emc = EmcCommand(stamp, a, a * cc - g, tilt_acc, u_psi)
        return cmd, emc

    def _with_reaction(self, torque: tuple[float, float, float], omega: list[float]
                       ) -> tuple[float, float, float]:
        """Yaw torque demand corrected for the reaction torque of accelerating rotors.

        Over one step the rotors' reaction ``J_r Σ s_k ω̇_k`` adds to the drag torque ``κ Σ s_k f_k``.
        Linearising ``ω⁺ − ω ≈ (f⁺ − f)/(2 c_f ω)`` (deadbeat inverse of (6)), the yaw row becomes
        ``Σ s_k κ_eff f_k⁺ = M_z + (J_r / (2 c_f ω T)) Σ s_k f_k`` with ``κ_eff = κ + J_r/(2 c_f ω T)``;
        the dispatcher (yaw coefficient κ) is given the equivalent demand scaled by ``κ/κ_eff``.
        ``omega`` is the rotor-speed model (:attr:`omega_model`) as floats.
        """
        rotor = self.vehicle.rotor
        w_min = 0.25 * self.w_hover
        k2, T, c_f, J_r = 2.0 * rotor.c_f, self.T, rotor.c_f, rotor.J_r
        c_sum = 0.0
        cf_sum = 0.0
        for w, s in zip(omega, self._spin, strict=True):
            c = J_r / (k2 * max(w, w_min) * T)                      # per rotor
            c_sum += c
            cf_sum += s * c * (c_f * (w * w))
        kappa = rotor.kappa_m
        kappa_eff = kappa + c_sum / 4.0
        m_z = (torque[2] + cf_sum) * kappa / kappa_eff
        return torque[0], torque[1], m_z

    def _rotor_command(self, stamp: int, f: list[float], armed: bool) -> RotorCommand:
        """Speeds for the thrusts ``f`` and the voltages that reach them in one step against the model.

        Scalar form of :func:`~borea_sim.plant.rotor.speed_for_thrust`,
        :func:`~borea_sim.plant.rotor.voltage_for_speed` and :func:`~borea_sim.plant.rotor.propagate_speed`
        (same operations in the same order).
        """
        rotor = self.vehicle.rotor
        c_f, b, v_max, decay = rotor.c_f, rotor.b_rad_per_s_per_V, rotor.v_max_V, self._decay
        den = b * (1.0 - decay)
        target, normalized, omega_next = [], [], []
        for fk, wk in zip(f, self.omega_model.tolist(), strict=True):
            tk = math.sqrt(max(fk, 0.0) / c_f)
            v = (tk - wk * decay) / den
            if v != v or v < 0.0:      # saturation to [0, v_max], NaN -> 0 (rotor._saturate)
                v = 0.0
            elif v > v_max:
                v = v_max
            bv = b * v
            target.append(tk)
            normalized.append(v / v_max)
            omega_next.append(bv + (wk - bv) * decay)
        self.omega_model = np.array(omega_next)
        return RotorCommand(stamp, np.array(target), np.array(normalized), armed)

    def _idle(self, stamp: int, armed: bool) -> tuple[RotorCommand, EmcCommand]:
        """Motors stopped: no thrust, and the embedded models are told the vehicle is supported (the
        ground reaction cancels gravity, ``u_z = 0``); navigation reads ``a = 0`` as "at rest"."""
        cmd = self._rotor_command(stamp, [0.0, 0.0, 0.0, 0.0], armed)
        return cmd, EmcCommand(stamp, 0.0, 0.0, (0.0, 0.0), 0.0)

    @property
    def saturation_fraction(self) -> float:
        return self.saturated_steps / self.steps if self.steps else 0.0
