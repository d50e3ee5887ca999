"""What every control law shares after its torque and thrust demand: dispatching (8)–(9) with
saturation priorities, the yaw reaction-torque correction, rotor speeds ``ω = √(f/c_f)`` and the inverse
of the rotor dynamics (6) over one control step against an internal rotor-speed model.

A control law (EMC, the cascaded-PID baseline, ...) derives from :class:`RotorActuation`, implements
:meth:`RotorActuation._step` (the law proper) and calls :meth:`RotorActuation._actuate` with its
collective thrust and body torque, so two laws compared on the same vehicle differ only in the law, never
in the idle/disarmed handling, the mixer or the rotor-command inversion.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import py_max
from borea_sim.control.dispatch import WRENCH, Dispatcher, dispatch, non_finite_demand
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import quat_to_euler123
from borea_sim.maths.kinematics import (
    acceleration_from_torque,
    euler_accelerations_from_body,
    euler_rates,
    tilt_accelerations,
)
from borea_sim.plant.vehicle import VehicleParams
from borea_sim.signals import PHASE_IDLE, EmcCommand, GuidanceState, NavEstimate, RotorCommand

if TYPE_CHECKING:
    from borea_sim.sim_config import SimConfig

__all__ = ["ACT", "RotorActuation", "actuate", "actuation_params", "reaction_yaw", "rotor_command",
           "rotor_momentum_of"]


#: The actuation's constants (:func:`actuation_params`) the kernels read: the control period ``T``,
#: ``0.25 ω_hover``, ``2 c_f``, ``c_f``, ``J_r``, ``κ``, ``b``, ``V_max``, ``exp(−qT)``, the mass, the
#: thrust bounds, the spin directions ``s_k`` (as the yaw row uses them), ``σ_k = −s_k``, ``B⁻¹``
#: row-major and ``(J_x, J_y, J_z)``.
ACT = Layout("ActuationParams", T=1, w_min=1, two_cf=1, c_f=1, J_r=1, kappa=1, b=1, v_max=1, decay=1,
             mass=1, f_min=1, f_max=1, spin=4, sigma=4, B_inv=16, J=3)
_ZERO4 = np.zeros(4)
_ZERO4.flags.writeable = False


def actuation_params(vehicle: VehicleParams, control_dt_s: float, dispatcher: Dispatcher) -> Vec:
    """The constants of :func:`actuate` and its parts, as a flat vector (:data:`ACT`): the same
    values the scalar code computed per step (``0.25 ω_hover``, ``2 c_f``, ``exp(−qT)``, …)."""
    rotor = vehicle.rotor
    p = np.zeros(ACT.size)
    p[ACT.T] = control_dt_s
    p[ACT.w_min] = 0.25 * vehicle.hover_speed_rad_s
    p[ACT.two_cf] = 2.0 * rotor.c_f
    p[ACT.c_f] = rotor.c_f
    p[ACT.J_r] = rotor.J_r
    p[ACT.kappa] = rotor.kappa_m
    p[ACT.b] = rotor.b_rad_per_s_per_V
    p[ACT.v_max] = rotor.v_max_V
    p[ACT.decay] = math.exp(-rotor.q_per_s * control_dt_s)
    p[ACT.mass] = vehicle.mass_kg
    p[ACT.f_min] = dispatcher.f_min_N
    p[ACT.f_max] = dispatcher.f_max_N
    sigma = -np.asarray(vehicle.spin_sign, dtype=float)
    p[ACT.slice("spin")] = -sigma
    p[ACT.slice("sigma")] = sigma
    p[ACT.slice("B_inv")] = dispatcher.B_inv.reshape(16)
    p[ACT.slice("J")] = [float(v) for v in vehicle.inertia_kg_m2]
    return p


@njit
def rotor_momentum_of(p: Vec, omega: Vec) -> float:
    """``h_r = J_r Σ σ_k ω_k``: the rotors' angular momentum along b3 (Euler equation (7))."""
    s = ACT.sigma
    return p[ACT.J_r] * (p[s] * omega[0] + p[s + 1] * omega[1] + p[s + 2] * omega[2]  # type: ignore[no-any-return]
                         + p[s + 3] * omega[3])


@njit
def reaction_yaw(p: Vec, omega: Vec, torque_z: float) -> float:
    """Yaw torque demand corrected for the reaction torque of accelerating rotors.

    Over one step the rotors' reaction ``J_r Σ s_k ω̇_k`` adds to the drag torque ``κ Σ s_k f_k``.
    Linearising ``ω⁺ − ω ≈ (f⁺ − f)/(2 c_f ω)`` (deadbeat inverse of (6)), the yaw row becomes
    ``Σ s_k κ_eff f_k⁺ = M_z + (J_r / (2 c_f ω T)) Σ s_k f_k`` with ``κ_eff = κ + J_r/(2 c_f ω T)``;
    the dispatcher (yaw coefficient κ) is given the equivalent demand scaled by ``κ/κ_eff``.
    ``omega`` is the rotor-speed model.
    """
    w_min, k2, T, c_f, J_r = p[ACT.w_min], p[ACT.two_cf], p[ACT.T], p[ACT.c_f], p[ACT.J_r]
    c_sum = 0.0
    cf_sum = 0.0
    for k in range(4):
        w = omega[k]
        c = J_r / (k2 * py_max(w, w_min) * T)                      # per rotor
        c_sum += c
        cf_sum += p[ACT.spin + k] * c * (c_f * (w * w))
    kappa = p[ACT.kappa]
    kappa_eff = kappa + c_sum / 4.0
    return (torque_z + cf_sum) * kappa / kappa_eff  # type: ignore[no-any-return]


@njit
def rotor_command(p: Vec, f: Vec, omega: Vec, omega_next: Vec, target: Vec, normalized: Vec) -> None:
    """Speeds ``target`` for the thrusts ``f`` and the voltages (``normalized`` = V/V_max) that reach
    them in one step against the model ``omega``, whose next value goes to ``omega_next``.

    Scalar form of :func:`~borea_sim.plant.rotor.speed_for_thrust`,
    :func:`~borea_sim.plant.rotor.voltage_for_speed` and :func:`~borea_sim.plant.rotor.propagate_speed`
    (same operations in the same order).
    """
    c_f, b, v_max, decay = p[ACT.c_f], p[ACT.b], p[ACT.v_max], p[ACT.decay]
    den = b * (1.0 - decay)
    for k in range(4):
        wk = omega[k]
        tk = math.sqrt(py_max(f[k], 0.0) / c_f)
        v = (tk - wk * decay) / den
        if v != v or v < 0.0:      # saturation to [0, v_max], NaN -> 0 (rotor._saturate)
            v = 0.0
        elif v > v_max:
            v = v_max
        bv = b * v
        target[k] = tk
        normalized[k] = v / v_max
        omega_next[k] = bv + (wk - bv) * decay


@njit
def actuate(p: Vec, thrust_N: float, torque_x: float, torque_y: float, torque_z: float, omega: Vec,
            omega_next: Vec, target: Vec, normalized: Vec, demand: Vec) -> int:
    """Collective thrust and body torque → rotor command: reaction correction (:func:`reaction_yaw`),
    dispatching with saturation priorities (:func:`~borea_sim.control.dispatch.dispatch`), inverse of
    (6) (:func:`rotor_command`).

    ``demand`` (:data:`~borea_sim.control.dispatch.WRENCH`) receives the demand ``(F, M_x, M_y, M_z)``
    and, when the dispatch saturated, in ``demand[WRENCH.thrust]`` the collective ``Σ f_k`` the
    desaturation left. Returns 1 if the dispatch saturated, 0 if not, −1 (nothing else written) if the
    demand is not finite.
    """
    m_z = reaction_yaw(p, omega, torque_z)
    demand[WRENCH.thrust] = thrust_N
    demand[WRENCH.torque] = torque_x
    demand[WRENCH.torque + 1] = torque_y
    demand[WRENCH.torque + 2] = m_z
    if not (math.isfinite(thrust_N) and math.isfinite(torque_x) and math.isfinite(torque_y)
            and math.isfinite(m_z)):
        return -1
    f = np.empty(4)
    B_inv = p[ACT.B_inv:ACT.B_inv + 16]
    saturated = dispatch(B_inv, p[ACT.f_min], p[ACT.f_max], thrust_N, torque_x, torque_y, m_z, f)
    rotor_command(p, f, omega, omega_next, target, normalized)
    if saturated:
        demand[WRENCH.thrust] = f[0] + f[1] + f[2] + f[3]
    return 1 if saturated else 0


class RotorActuation:
    """Dispatching, reaction-torque correction and rotor-command inversion of one vehicle.

    Attributes
    ----------
    omega_model : (4,) internal model of the rotor speeds (6), rad/s.
    saturated_steps, steps : control steps with a saturated dispatch / all control steps.
    """

    def __init__(self, vehicle: VehicleParams, control_dt_s: float) -> None:
        self.vehicle = vehicle
        self.T = control_dt_s
        self.dispatcher = Dispatcher(vehicle)
        self.omega_model = np.zeros(4)   # internal model of the rotor speeds (6)
        self._omega_before = np.zeros(4)  # the model before the last command advanced it
        self.inertia = tuple(float(v) for v in vehicle.inertia_kg_m2)
        self.sigma = -np.asarray(vehicle.spin_sign, dtype=float)  # rotor spin directions
        self.saturated_steps = 0
        self.steps = 0
        self.w_hover = vehicle.hover_speed_rad_s
        if not control_dt_s > 0.0:
            raise ValueError(f"control_dt_s must be > 0, got {control_dt_s}")
        #: constants of the control-step kernels (:data:`ACT`), fixed at construction
        self._act = actuation_params(vehicle, control_dt_s, self.dispatcher)
        # the same constants for applied_command's array path
        self._spin = tuple(self._act[ACT.slice("spin")].tolist())
        self._decay = self._act.item(ACT.decay)
        self._demand = np.zeros(WRENCH.size)   # the kernels' last dispatched demand (for the error message)

    @classmethod
    def from_config(cls, cfg: SimConfig) -> RotorActuation:
        """The law's unit for ``cfg``: ``config/gnc.yaml`` control section, vehicle, gravity, control
        period (a law's constructor takes ``(params, vehicle, gravity_m_s2, control_dt_s)``)."""
        return cls(cfg.gnc.control, cfg.vehicle, cfg.environment.gravity_m_s2,  # type: ignore[call-arg]
                   cfg.gnc.timing.control_dt_s)

    def update(self, nav: NavEstimate, ref: GuidanceState, armed: bool = True
               ) -> tuple[RotorCommand, EmcCommand]:
        """One control step at ``nav.stamp_ns``: rotors idle while disarmed or landed
        (``PHASE_IDLE``, :meth:`_on_idle` then :meth:`_idle`), the law's :meth:`_step` otherwise."""
        self.steps += 1
        if not armed or ref.phase_vertical == PHASE_IDLE:
            self._on_idle()
            return self._idle(nav.stamp_ns, armed)
        return self._step(nav, ref)

    def _step(self, nav: NavEstimate, ref: GuidanceState) -> tuple[RotorCommand, EmcCommand]:
        """The control law proper for one armed, flying step (``self.steps`` already counts it)."""
        raise NotImplementedError

    def _on_idle(self) -> None:
        """What the law forgets while the rotors idle (default: nothing)."""

    def reset(self) -> None:
        """Rotors at rest, counters cleared (a new flight)."""
        self.omega_model = np.zeros(4)
        self._omega_before = np.zeros(4)
        self.saturated_steps = 0
        self.steps = 0

    def rotor_momentum(self, omega: list[float]) -> float:
        """``h_r = J_r Σ σ_k ω_k``: the rotors' angular momentum along b3 (Euler equation (7))."""
        return rotor_momentum_of(self._act, np.asarray(omega, dtype=float))  # type: ignore[no-any-return]

    def _actuate(self, stamp: int, thrust_N: float, torque: tuple[float, float, float],
                 omega: list[float]) -> RotorCommand:
        """Collective thrust and body torque → rotor command (:func:`actuate`): reaction correction,
        dispatching with saturation priorities (counted in :attr:`saturated_steps`), inverse of (6).
        ``omega`` is :attr:`omega_model` as floats (read before this step's command)."""
        old = np.array(omega, dtype=float)
        new, target, normalized = np.empty(4), np.empty(4), np.empty(4)
        status = actuate(self._act, thrust_N, torque[0], torque[1], torque[2], old, new, target, normalized,
                         self._demand)
        return self._commit(stamp, status, old, new, target, normalized)

    def _commit(self, stamp: int, status: int, old: Vec, new: Vec, target: Vec, normalized: Vec
                ) -> RotorCommand:
        """After a kernel step from the model ``old`` (``status`` as :func:`actuate` returns it): count
        the saturation, install the advanced model ``new`` and build the command. A non-finite demand
        raises the dispatcher's ``ValueError`` and leaves the model as it was."""
        if status < 0:
            raise non_finite_demand(*self._demand.tolist())
        if status > 0:
            self.saturated_steps += 1
        self._omega_before = old
        self.omega_model = new
        return RotorCommand(stamp, target, normalized, True)

    def _with_reaction(self, torque: tuple[float, float, float], omega: list[float]
                       ) -> tuple[float, float, float]:
        """Yaw torque demand corrected for the reaction torque of accelerating rotors
        (:func:`reaction_yaw`); ``omega`` is the rotor-speed model (:attr:`omega_model`) as floats."""
        return torque[0], torque[1], reaction_yaw(self._act, np.asarray(omega, dtype=float), torque[2])

    def _rotor_command(self, stamp: int, f: list[float] | Vec, armed: bool) -> RotorCommand:
        """Speeds for the thrusts ``f`` and the voltages that reach them in one step against the model
        (:func:`rotor_command`); the model advances."""
        old = self.omega_model
        new, target, normalized = np.empty(4), np.empty(4), np.empty(4)
        rotor_command(self._act, np.asarray(f, dtype=float), old, new, target, normalized)
        self._omega_before = old
        self.omega_model = new
        return RotorCommand(stamp, target, normalized, armed)

    def _idle(self, stamp: int, armed: bool) -> tuple[RotorCommand, EmcCommand]:
        """Motors stopped: no thrust, and the embedded models are told the vehicle is supported (the
        ground reaction cancels gravity, ``u_z = 0``); navigation reads ``a = 0`` as "at rest"."""
        cmd = self._rotor_command(stamp, _ZERO4, armed)
        return cmd, EmcCommand(stamp, 0.0, 0.0, (0.0, 0.0), 0.0)

    def applied_command(self, nav: NavEstimate, normalized: ArrayLike, gravity_m_s2: float) -> EmcCommand:
        """What the board applies instead of this step's command, in the embedded models' terms.

        For a board that flies its own fallback (docs/mavlink.md section 1b) and reports the outputs it
        applies (``normalized``, V/V_max of eq. 6): the rotor-speed model is advanced by (6) with the
        applied voltages instead of the command just computed (which the board does not apply), the
        thrusts ``c_f ω²`` give the wrench by (8) (yaw: plus the rotors' reaction torque), and the wrench
        the accelerations of (12), (13) and
        the spin channel, as the torque-commanding PID law reports them. Navigation propagates with the
        returned command, so its predictors (24)-(26) integrate what the vehicle did, not what the GNC
        asked for, and nothing is left to wind up in the disturbance states when control returns.
        Call it after :meth:`update` of the same step.
        """
        rotor = self.vehicle.rotor
        u = np.clip(np.asarray(normalized, dtype=float), 0.0, 1.0)
        bv = rotor.b_rad_per_s_per_V * rotor.v_max_V * u
        omega = bv + (self._omega_before - bv) * self._decay
        self.omega_model = omega
        thrust_N, torque = self.dispatcher.wrench(rotor.c_f * omega * omega)
        a = thrust_N / self.vehicle.mass_kg
        phi, theta, psi = quat_to_euler123(nav.orientation_wxyz)
        w = tuple(float(x) for x in nav.angular_velocity_rad_s)
        rates = euler_rates(theta, psi, w)  # type: ignore[arg-type]
        # yaw: drag torque of (8) plus the rotors' reaction to their own acceleration (see _with_reaction)
        j_r, T = rotor.J_r, self.T
        reaction = sum(s * j_r * (w1 - w0) / T for s, w1, w0 in zip(self._spin, omega, self._omega_before,
                                                                       strict=True))
        tau = (float(torque[0]), float(torque[1]), float(torque[2]) + reaction)
        wdot = acceleration_from_torque(self.inertia, w, tau, self.rotor_momentum(omega.tolist()))  # type: ignore[arg-type]
        accels = euler_accelerations_from_body(theta, psi, rates, wdot)
        tilt = tilt_accelerations(phi, theta, rates, accels)
        u_z = a * math.cos(phi) * math.cos(theta) - gravity_m_s2
        return EmcCommand(nav.stamp_ns, a, u_z, tilt, accels[2])

    @property
    def saturation_fraction(self) -> float:
        return self.saturated_steps / self.steps if self.steps else 0.0
