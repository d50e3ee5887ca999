"""Vehicle parameters: primitives from ``config/vehicle.yaml`` and the derived rotor model.

The YAML holds what a datasheet or the paper gives (mass, inertia, frame diameter, propeller C_T/C_P,
motor KV/R, battery voltage ...). :func:`derive_vehicle` turns them into the SI coefficients the plant and
the GNC use (:class:`RotorModel`), with the pure functions of :mod:`borea_sim.plant.rotor` and
:mod:`borea_sim.plant.aerodynamics`. Layout (eq. 9): "+" configuration, rotor 1 at ``(+d/2, 0, 0)`` (front,
+x body), 2 at ``(0, +d/2, 0)``, 3 at ``(-d/2, 0, 0)``, 4 at ``(0, -d/2, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from borea_sim.config import ConfigError, load_config, spec
from borea_sim.maths.arrays import Vec
from borea_sim.plant import rotor as _rotor
from borea_sim.plant.aerodynamics import rotor_drag_coefficient
from borea_sim.plant.rotor import RotorModel
from borea_sim.plant.wind import EnvironmentParams, load_environment

__all__ = [
    "AerodynamicsSpec",
    "MotorSpec",
    "PropellerSpec",
    "RotorModel",
    "VehicleParams",
    "VehicleSpec",
    "derive_rotor",
    "derive_vehicle",
    "load_vehicle",
    "load_vehicle_spec",
]

Misalignment = tuple[tuple[float, float], tuple[float, float], tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class PropellerSpec:
    """Propeller primitives (Table 1 rows 5–6; static C_T/C_P of the matching catalogue propeller)."""

    diameter_m: float = spec(gt=0.0, le=1.0)
    pitch_m: float = spec(gt=0.0, le=1.0)
    blades: int = spec(ge=2, le=6)
    thrust_coefficient: float = spec(gt=0.0, lt=0.5)
    power_coefficient: float = spec(gt=0.0, lt=0.5)
    mass_kg: float = spec(gt=0.0, lt=1.0)


@dataclass(frozen=True)
class MotorSpec:
    """Brushless motor and supply primitives (datasheet values)."""

    kv_rpm_per_V: float = spec(gt=0.0, lt=10000.0)
    winding_resistance_ohm: float = spec(gt=0.0, lt=10.0)
    no_load_current_A: float = spec(ge=0.0, lt=10.0)
    bell_mass_kg: float = spec(ge=0.0, lt=1.0)
    bell_radius_m: float = spec(ge=0.0, lt=0.1)
    supply_voltage_V: float = spec(gt=0.0, lt=100.0)


@dataclass(frozen=True)
class AerodynamicsSpec:
    """Rotor drag rate at hover (1/s) and parasitic ``C_d A`` per body axis (m²)."""

    rotor_drag_rate_per_s: float = spec(ge=0.0, lt=5.0)
    parasitic_drag_area_m2: tuple[float, float, float] = spec(ge=0.0, lt=1.0)


@dataclass(frozen=True)
class VehicleSpec:
    """Everything ``config/vehicle.yaml`` holds (primitives only)."""

    mass_kg: float = spec(gt=0.0, lt=100.0)
    inertia_kg_m2: tuple[float, float, float] = spec(gt=0.0, lt=10.0)
    frame_diameter_m: float = spec(gt=0.0, lt=5.0)
    spin_sign: tuple[int, int, int, int] = spec(ge=-1, le=1)
    rotor_misalignment_rad: tuple[tuple[float, float], tuple[float, float], tuple[float, float],
                                  tuple[float, float]] = spec(ge=-0.1, le=0.1)
    rotor_reaction_torque: bool
    aerodynamics: AerodynamicsSpec
    propeller: PropellerSpec
    motor: MotorSpec

    def __post_init__(self) -> None:
        if any(s not in (-1, 1) for s in self.spin_sign) or sum(self.spin_sign) != 0:
            raise ValueError(f"spin_sign must hold two +1 and two -1, got {list(self.spin_sign)}")


@dataclass(frozen=True)
class VehicleParams:
    """The plant's vehicle model (derived; build with :func:`load_vehicle` or :func:`derive_vehicle`).

    Attributes
    ----------
    mass_kg, inertia_kg_m2, frame_diameter_m : Table 1.
    spin_sign : s_k of eq. (9).
    rotor : RotorModel.
    rotor_misalignment_rad : (phi_k, theta_k) per rotor, v_k = X(phi_k) Y(theta_k) b3.
    parasitic_drag_area_m2 : C_d A per body axis.
    rotor_reaction_torque : include -J_r sigma_k omega_k' v_k in the Euler equation.
    gravity_m_s2 : the gravity the hover point was derived for (must match the environment).
    motor_k_e, motor_resistance_ohm, motor_no_load_current_A : the motor's electrical constants (V s/rad,
        ohm, A; config/vehicle.yaml motor), for the battery's load.
    rotor_thrust_scale : per-rotor factor on ``c_f`` in the plant (1 nominal; a weak rotor < 1).
    com_offset_B_m : centre of mass w.r.t. the geometric centre of the rotor hubs, in B (0 nominal).
    battery_resistance_ohm : pack internal resistance (0 nominal: the ideal supply of eq. 6;
        :mod:`borea_sim.plant.battery`); the pack's open-circuit voltage is ``rotor.v_max_V``.

    The last three describe a *dispersed* plant (``borea campaign``): the GNC never reads them.
    """

    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    frame_diameter_m: float
    spin_sign: tuple[int, int, int, int]
    rotor: RotorModel
    rotor_misalignment_rad: Misalignment
    parasitic_drag_area_m2: tuple[float, float, float]
    rotor_reaction_torque: bool
    gravity_m_s2: float
    motor_k_e: float = 0.0
    motor_resistance_ohm: float = 0.0
    motor_no_load_current_A: float = 0.0
    rotor_thrust_scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    com_offset_B_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    battery_resistance_ohm: float = 0.0

    @property
    def arm_length_m(self) -> float:
        """Rotor hub distance from the CoM, ``d/2``."""
        return 0.5 * self.frame_diameter_m

    @property
    def spin_direction(self) -> tuple[int, int, int, int]:
        """sigma_k = -s_k: rotor k angular velocity is ``sigma_k omega_k v_k``."""
        return tuple(-s for s in self.spin_sign)  # type: ignore[return-value]

    def rotor_positions_B(self) -> Vec:
        """Rotor hub positions ``a_k`` in B (from the CoM), shape (4, 3) — eq. (9) layout."""
        a = self.arm_length_m
        hubs = np.array([[a, 0.0, 0.0], [0.0, a, 0.0], [-a, 0.0, 0.0], [0.0, -a, 0.0]])
        return hubs - np.asarray(self.com_offset_B_m, dtype=float)

    def thrust_directions_B(self) -> Vec:
        """Unit thrust axes ``v_k = X(phi_k) Y(theta_k) b3`` in B, shape (4, 3)."""
        out = np.empty((4, 3))
        for k, (phi, theta) in enumerate(self.rotor_misalignment_rad):
            out[k] = (math.sin(theta), -math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta))
        return out

    @property
    def hover_thrust_per_rotor_N(self) -> float:
        """Nominal hover thrust ``m g / 4``."""
        return self.mass_kg * self.gravity_m_s2 / 4.0

    @property
    def hover_speed_rad_s(self) -> float:
        """Nominal hover rotor speed ``sqrt(m g / (4 c_f))``."""
        return math.sqrt(self.hover_thrust_per_rotor_N / self.rotor.c_f)

    @property
    def hover_voltage_V(self) -> float:
        """Command voltage that holds ``hover_speed_rad_s`` in (6): ``omega_h / b``."""
        return self.hover_speed_rad_s / self.rotor.b_rad_per_s_per_V


def derive_rotor(spec_: VehicleSpec, environment: EnvironmentParams) -> RotorModel:
    """Rotor coefficients from the primitives (formulas in :mod:`borea_sim.plant.rotor`, ``docs/plant.md``).

    Raises
    ------
    ConfigError
        Hover infeasible (hover voltage above the supply voltage).
    """
    p, m = spec_.propeller, spec_.motor
    rho, g = environment.air_density_kg_m3, environment.gravity_m_s2
    c_f = _rotor.thrust_coefficient(p.thrust_coefficient, rho, p.diameter_m)
    c_m = _rotor.moment_coefficient(p.power_coefficient, rho, p.diameter_m)
    j_r = _rotor.rotor_inertia(p.mass_kg, p.diameter_m, m.bell_mass_kg, m.bell_radius_m)
    k_e = _rotor.motor_constant(m.kv_rpm_per_V)
    w_h = _rotor.hover_speed(spec_.mass_kg, g, c_f)
    v_h = _rotor.hover_voltage(w_h, c_m, k_e, m.winding_resistance_ohm, m.no_load_current_A)
    if v_h >= m.supply_voltage_V:
        raise ConfigError(f"vehicle: hover needs {v_h:.2f} V per motor, above supply_voltage_V "
                          f"{m.supply_voltage_V} V")
    q = _rotor.motor_pole(k_e, m.winding_resistance_ohm, c_m, w_h, j_r)
    b = w_h / v_h
    c_w = rotor_drag_coefficient(spec_.aerodynamics.rotor_drag_rate_per_s, spec_.mass_kg, w_h)
    return RotorModel(c_f=c_f, c_m=c_m, kappa_m=c_m / c_f, J_r=j_r, q_per_s=q, b_rad_per_s_per_V=b,
                      v_max_V=m.supply_voltage_V, omega_max_rad_s=b * m.supply_voltage_V, drag_coeff=c_w)


def derive_vehicle(spec_: VehicleSpec, environment: EnvironmentParams) -> VehicleParams:
    """:class:`VehicleParams` from the primitives and the environment (rho, g)."""
    return VehicleParams(
        mass_kg=spec_.mass_kg, inertia_kg_m2=spec_.inertia_kg_m2, frame_diameter_m=spec_.frame_diameter_m,
        spin_sign=spec_.spin_sign, rotor=derive_rotor(spec_, environment),
        rotor_misalignment_rad=spec_.rotor_misalignment_rad,
        parasitic_drag_area_m2=spec_.aerodynamics.parasitic_drag_area_m2,
        rotor_reaction_torque=spec_.rotor_reaction_torque, gravity_m_s2=environment.gravity_m_s2,
        motor_k_e=_rotor.motor_constant(spec_.motor.kv_rpm_per_V),
        motor_resistance_ohm=spec_.motor.winding_resistance_ohm,
        motor_no_load_current_A=spec_.motor.no_load_current_A)


def load_vehicle_spec(path: str | Path | None = None) -> VehicleSpec:
    """Read and check the primitives (``config/vehicle.yaml`` by default).

    Raises
    ------
    ConfigError
        Unknown/missing key, NaN, wrong type or out-of-range value; one-line message.
    """
    return load_config(VehicleSpec, "vehicle.yaml", path)


def load_vehicle(path: str | Path | None = None,
                 environment: EnvironmentParams | None = None) -> VehicleParams:
    """Load the primitives and derive :class:`VehicleParams` (environment: ``load_environment()``)."""
    env = environment if environment is not None else load_environment()
    return derive_vehicle(load_vehicle_spec(path), env)
