"""Nominal dispatching (eqs. 8-9) and its saturation priority (roll/pitch, collective, yaw)."""

from __future__ import annotations

import numpy as np
import pytest

from borea_sim.control.dispatch import Dispatcher
from borea_sim.plant.vehicle import load_vehicle


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def disp(vehicle):
    return Dispatcher(vehicle)


def test_matrix_is_eq_9(disp, vehicle):
    a, k = vehicle.arm_length_m, vehicle.rotor.kappa_m
    expect = np.array([[1, 1, 1, 1], [0, a, 0, -a], [-a, 0, a, 0], [-k, k, -k, k]])
    np.testing.assert_allclose(disp.B, expect, rtol=1e-15)
    np.testing.assert_allclose(disp.B @ disp.B_inv, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(disp.B_inv @ disp.B, np.eye(4), atol=1e-12)


def test_round_trip_for_feasible_thrusts(disp):
    rng = np.random.default_rng(3)
    for _ in range(100):
        f = rng.uniform(0.5, disp.f_max_N - 0.5, 4)
        thrust, torque = disp.wrench(f)
        got, sat = disp.thrusts(thrust, torque)
        assert not sat
        np.testing.assert_allclose(got, f, rtol=1e-12)


def test_wrench_signs(disp):
    """Rotor 2 (+y) up -> +Mx (roll right side down); rotor 3 (-x) up -> +My; s=+1 rotors -> +Mz."""
    base = np.full(4, 3.0)
    assert disp.wrench(base + np.array([0, 1, 0, 0]))[1][0] > 0
    assert disp.wrench(base + np.array([0, 0, 1, 0]))[1][1] > 0
    assert disp.wrench(base + np.array([0, 1, 0, 1]))[1][2] > 0
    assert disp.wrench(base)[0] == pytest.approx(12.0)


def test_yaw_is_given_up_first(disp, vehicle):
    hover = vehicle.hover_thrust_per_rotor_N * 4
    torque = np.array([0.3, -0.2, 5.0])  # yaw far beyond authority
    f, sat = disp.thrusts(hover, torque)
    assert sat
    assert np.all(f >= disp.f_min_N - 1e-12) and np.all(f <= disp.f_max_N + 1e-12)
    thrust, got = disp.wrench(f)
    assert thrust == pytest.approx(hover, rel=1e-12)
    np.testing.assert_allclose(got[:2], torque[:2], rtol=1e-12)
    assert 0 < got[2] < torque[2]
    # maximal: some rotor sits on a bound (the largest feasible yaw fraction was used)
    assert np.isclose(f, disp.f_min_N).any() or np.isclose(f, disp.f_max_N).any()


def test_roll_pitch_scaled_keeping_direction_only_beyond_the_full_range(disp, vehicle):
    hover = vehicle.hover_thrust_per_rotor_N * 4
    torque = np.array([4.0, 3.0, 0.5])  # roll/pitch differential wider than [f_min, f_max] itself
    f, sat = disp.thrusts(hover, torque)
    assert sat
    _, got = disp.wrench(f)
    assert got[2] == pytest.approx(0.0, abs=1e-12)  # yaw dropped entirely
    ratio = got[:2] / torque[:2]
    assert 0 < ratio[0] < 1 and ratio[0] == pytest.approx(ratio[1], rel=1e-12)
    # the scaled differential spans exactly the range: one rotor at each bound
    assert np.isclose(f, disp.f_min_N).any() and np.isclose(f, disp.f_max_N).any()


def test_saturated_collective_gives_way_to_roll_pitch(disp, vehicle):
    """PX4's desaturation (issue 17): near full thrust the roll/pitch torque is kept whole and the
    collective shifted down to make room; the yaw torque goes first. A weak-propulsion plant asks for
    the 90 % thrust cap while it corrects its attitude: before, that starved the torque and it flipped."""
    f_max = disp.f_max_N
    thrust = 4 * 0.9 * f_max                      # the law's thrust cap (control.max_thrust_ratio)
    torque = np.array([1.0, -0.8, 0.2])           # needs more than the 10 % headroom per rotor
    f, sat = disp.thrusts(thrust, torque)
    assert sat
    assert np.all(f >= disp.f_min_N - 1e-12) and np.all(f <= f_max + 1e-12)
    got_thrust, got = disp.wrench(f)
    np.testing.assert_allclose(got[:2], torque[:2], rtol=1e-12)   # attitude torque kept
    assert got_thrust < thrust                                     # the collective gave way
    assert np.isclose(f.max(), f_max)                              # ... by no more than needed
    assert abs(got[2]) <= abs(torque[2])                           # yaw: what was left
    # the same at the lower bound: little thrust (a descent), a big roll: the collective rises
    f, sat = disp.thrusts(0.4, np.array([0.5, 0.0, 0.0]))
    got_thrust, got = disp.wrench(f)
    assert sat and got[0] == pytest.approx(0.5, rel=1e-12) and got_thrust > 0.4
    assert np.isclose(f.min(), disp.f_min_N)


def test_thrust_beyond_the_rotors_is_clipped_keeping_the_torque(disp):
    f, sat = disp.thrusts(5 * disp.f_max_N, np.zeros(3))
    assert sat
    np.testing.assert_allclose(f, disp.f_max_N)
    f, sat = disp.thrusts(5 * disp.f_max_N, np.array([0.1, 0.0, 0.0]))
    assert sat and disp.wrench(f)[1][0] == pytest.approx(0.1, rel=1e-9)
    f, sat = disp.thrusts(-3.0, np.zeros(3))
    assert sat
    np.testing.assert_allclose(f, 0.0)


def test_bad_command_raises(disp):
    with pytest.raises(ValueError):
        disp.thrusts(float("nan"), np.zeros(3))
    with pytest.raises(ValueError):
        disp.thrusts(10.0, np.zeros(2))
    with pytest.raises(ValueError):
        Dispatcher(load_vehicle(), f_min_N=5.0, f_max_N=1.0)
