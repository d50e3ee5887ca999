"""Rotor coefficients derivation and the first-order speed model (6)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.plant import rotor as rt
from borea_sim.plant.dynamics import Plant
from borea_sim.plant.vehicle import (
    AerodynamicsSpec,
    MotorSpec,
    PropellerSpec,
    VehicleSpec,
    derive_vehicle,
    load_vehicle,
)
from borea_sim.plant.wind import load_environment

SPEC = VehicleSpec(
    mass_kg=1.49, inertia_kg_m2=(0.017, 0.018, 0.027), frame_diameter_m=0.5, spin_sign=(-1, 1, -1, 1),
    rotor_misalignment_rad=((0.0, 0.0),) * 4, rotor_reaction_torque=True,
    aerodynamics=AerodynamicsSpec(rotor_drag_rate_per_s=0.35, parasitic_drag_area_m2=(0.015, 0.015, 0.04)),
    propeller=PropellerSpec(diameter_m=0.25, pitch_m=0.18, blades=2, thrust_coefficient=0.110,
                            power_coefficient=0.050, mass_kg=0.020),
    motor=MotorSpec(kv_rpm_per_V=980.0, winding_resistance_ohm=0.133, no_load_current_A=0.3,
                    bell_mass_kg=0.025, bell_radius_m=0.0135, supply_voltage_V=11.1),
)


@pytest.fixture(scope="module")
def env():
    e = load_environment()
    return dataclasses.replace(e, gravity_m_s2=9.80665, air_density_kg_m3=1.225,
                               wind=dataclasses.replace(e.wind, enabled=False))


@pytest.fixture(scope="module")
def vehicle(env):
    return derive_vehicle(SPEC, env)


def test_derivation_reproduces_hand_computed_numbers(vehicle):
    """Hand computation (docs/plant.md): 0.110*1.225*0.25^4/(2 pi)^2 etc."""
    r = vehicle.rotor
    assert r.c_f == pytest.approx(1.333304e-5, rel=1e-6)
    assert r.c_m == pytest.approx(2.411385e-7, rel=1e-6)
    assert r.kappa_m == pytest.approx(0.01808579, rel=1e-6)
    assert r.J_r == pytest.approx(1.0872292e-4, rel=1e-6)        # 0.02*0.25^2/12 + 0.025*0.0135^2
    assert vehicle.hover_speed_rad_s == pytest.approx(523.4304, rel=1e-6)
    assert vehicle.hover_voltage_V == pytest.approx(6.042060, rel=1e-5)
    assert r.q_per_s == pytest.approx(8.888108, rel=1e-5)
    assert r.b_rad_per_s_per_V == pytest.approx(86.63112, rel=1e-5)
    assert r.omega_max_rad_s == pytest.approx(86.63112 * 11.1, rel=1e-5)
    assert r.drag_coeff == pytest.approx(0.35 * 1.49 / (4 * 523.4304), rel=1e-6)
    assert rt.motor_constant(980.0) == pytest.approx(9.744180e-3, rel=1e-6)


def test_hover_voltage_is_a_dc_motor_equilibrium(vehicle):
    """At (omega_h, V_h) the nonlinear DC motor is in equilibrium, so the secant gain b is exact there."""
    ke = rt.motor_constant(980.0)
    w = rt.dc_motor_steady_speed(vehicle.hover_voltage_V, ke, 0.133, 0.3, vehicle.rotor.c_m)
    assert w == pytest.approx(vehicle.hover_speed_rad_s, rel=1e-10)
    # away from hover the linear model over-predicts the top speed (documented in docs/plant.md)
    w_top = rt.dc_motor_steady_speed(11.1, ke, 0.133, 0.3, vehicle.rotor.c_m)
    assert 0.85 * vehicle.rotor.omega_max_rad_s < w_top < vehicle.rotor.omega_max_rad_s


def test_shipped_config_is_flyable():
    v = load_vehicle()
    assert 2.0 < 4 * v.rotor.thrust_max_N / (v.mass_kg * v.gravity_m_s2) < 5.0
    assert 0.03 < v.rotor.time_constant_s < 0.3
    assert v.hover_voltage_V < v.rotor.v_max_V


def test_propagate_speed_is_exact_solution_of_6(vehicle):
    r = vehicle.rotor
    w0 = np.array([0.0, 100.0, 500.0, 900.0])
    v = np.array([3.0, 6.0, 6.0, 2.0])
    h = 0.02
    got = rt.propagate_speed(w0, v, h, r)
    # closed form check and the ODE residual by central difference
    expect = r.b_rad_per_s_per_V * v + (w0 - r.b_rad_per_s_per_V * v) * math.exp(-r.q_per_s * h)
    np.testing.assert_allclose(got, expect, rtol=1e-14)
    eps = 1e-6
    deriv = (rt.propagate_speed(w0, v, h + eps, r) - rt.propagate_speed(w0, v, h - eps, r)) / (2 * eps)
    np.testing.assert_allclose(deriv, -r.q_per_s * got + r.q_per_s * r.b_rad_per_s_per_V * v, rtol=1e-6)


def test_propagate_speed_saturates_voltage(vehicle):
    r = vehicle.rotor
    got = rt.propagate_speed(np.zeros(3), np.array([-5.0, 50.0, np.nan]), 10.0, r)
    np.testing.assert_allclose(got, [0.0, r.omega_max_rad_s, 0.0], atol=1e-9)


def test_voltage_for_speed_inverts_propagation(vehicle):
    r = vehicle.rotor
    rng = np.random.default_rng(4)
    for _ in range(20):
        w0 = rng.uniform(300, 700, 4)
        target = w0 + rng.uniform(-20, 20, 4)
        v = rt.voltage_for_speed(w0, target, 0.02, r)
        assert np.all((v > 0) & (v < r.v_max_V))
        np.testing.assert_allclose(rt.propagate_speed(w0, v, 0.02, r), target, rtol=1e-12)


def test_voltage_for_speed_saturates_and_rejects_bad_horizon(vehicle):
    r = vehicle.rotor
    v = rt.voltage_for_speed(np.array([500.0, 500.0]), np.array([5000.0, 0.0]), 0.02, r)
    np.testing.assert_array_equal(v, [r.v_max_V, 0.0])
    with pytest.raises(ValueError, match="horizon"):
        rt.voltage_for_speed(np.zeros(4), np.zeros(4), 0.0, r)


def test_speed_for_thrust_round_trip(vehicle):
    r = vehicle.rotor
    f = np.array([0.0, 1.0, 3.65, 9.0])
    np.testing.assert_allclose(rt.thrust_for_speed(rt.speed_for_thrust(f, r), r), f, rtol=1e-14)
    assert rt.speed_for_thrust(np.array([-1.0]), r)[0] == 0.0


def test_plant_rotor_step_response_time_constant(vehicle, env):
    """From rest at constant V the rotor reaches 63.2 % of b V at t = 1/q (eq. 6)."""
    plant = Plant(vehicle, env, 0.005, seed=0)
    r = vehicle.rotor
    volts = np.full(4, 3.0)  # well below hover: stays landed
    target = r.b_rad_per_s_per_V * 3.0
    t, w = [], []
    for _ in range(120):
        plant.step(volts)
        t.append(plant.time_s)
        w.append(plant.truth().rotor_speed[0])
    t, w = np.array(t), np.array(w)
    np.testing.assert_allclose(w, target * (1 - np.exp(-r.q_per_s * t)), rtol=1e-7)
    t63 = np.interp(1 - math.exp(-1.0), w / target, t)
    assert t63 == pytest.approx(1.0 / r.q_per_s, abs=1e-4)
    assert plant.on_ground
