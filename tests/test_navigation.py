"""State predictors (24)–(26), the attitude filter and the feedback linearisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from borea_sim.gnc_params import load_gnc
from borea_sim.maths.frames import euler123_to_quat, quat_to_euler123, quat_to_matrix
from borea_sim.maths.kinematics import (
    body_angular_acceleration,
    euler_accelerations,
    euler_rates,
    tilt_from_euler,
)
from borea_sim.maths.pole_placement import attitude_predictor_gains, lifted_predictor_gains, predictor_gains
from borea_sim.navigation.ahrs import Ahrs
from borea_sim.navigation.attitude_predictor import AttitudePredictor
from borea_sim.navigation.position_predictor import PositionPredictor

GNC = load_gnc()


def _truth_trajectory(n, accel):
    """Discrete double integrator in model units driven by accel (m/step²) plus a constant disturbance."""
    z, v = 0.0, 0.0
    out = []
    for i in range(n):
        out.append(z)
        z, v = z + v, v + accel[i]
    return np.array(out)


def test_position_predictor_converges_and_estimates_disturbance():
    n = 600
    u = 1e-3 * np.sin(np.arange(n) / 30.0)
    d = 2e-4  # unknown constant disturbance (m/step²)
    z = _truth_trajectory(n, u + d)
    p = PositionPredictor(predictor_gains(GNC.navigation.vertical_eigenvalues))
    for i in range(n):
        p.measure(i, z[i])
        p.propagate(u[i])
    assert p.state.d == pytest.approx(d, rel=1e-3)
    z_next = z[-1] + (z[-1] - z[-2]) + u[-2] + d  # the truth one step ahead
    assert p.state.z == pytest.approx(z_next, abs=1e-6)


def test_late_measurements_equal_on_time_measurements():
    """Rewind–replay makes a latency of a few steps exact for the linear predictor."""
    n, N, lag = 400, 5, 3
    u = 2e-3 * np.cos(np.arange(n) / 20.0)
    z = _truth_trajectory(n, u + 1e-4)
    g = lifted_predictor_gains(GNC.navigation.horizontal_eigenvalues, N)
    on_time, late = PositionPredictor(g), PositionPredictor(g)
    for i in range(n):
        if i % N == 0:
            on_time.measure(i, z[i])
        j = i - lag
        if j >= 0 and j % N == 0:
            late.measure(j, z[j])
        on_time.propagate(u[i])
        late.propagate(u[i])
        if i > lag + N:
            assert late.state.z == pytest.approx(on_time.state.z, abs=1e-12) or (i % N) < lag
    assert late.state.d == pytest.approx(on_time.state.d, rel=1e-9)
    assert late.state.d == pytest.approx(1e-4, rel=1e-3)


def test_measurement_from_the_future_is_an_error():
    p = PositionPredictor(predictor_gains((0.9, 0.8, 0.7, 0.6)))
    with pytest.raises(ValueError):
        p.measure(5, 1.0)


def test_attitude_predictor_tracks_angle_and_disturbance():
    g = attitude_predictor_gains(GNC.navigation.attitude_eigenvalues)
    p = AttitudePredictor(g)
    q, w, d = 0.0, 0.0, 1e-5
    for _ in range(500):
        p.measure(q, w)
        p.propagate(0.0)
        q, w = q + w, w + d
    p.measure(q, w)
    assert p.d == pytest.approx(d, rel=1e-6)
    assert p.q == pytest.approx(q, rel=1e-6)


def test_ahrs_at_rest_levels_and_finds_heading():
    params = GNC.navigation.ahrs
    decl = math.radians(3.0)
    a = Ahrs(params, 9.80665, decl)
    yaw = math.radians(40.0)
    q_true = euler123_to_quat(0.05, -0.03, yaw)
    R = quat_to_matrix(q_true)
    f_B = R.T @ np.array([0.0, 0.0, 9.80665])
    heading = math.atan2(math.cos(decl), math.sin(decl))
    mag_L = 4.8e-5 * np.array([math.cos(heading) * 0.4, math.sin(heading) * 0.4, -0.9])
    a.initialise(f_B, R.T @ mag_L)
    phi, theta, psi = a.euler123()
    assert (phi, theta, psi) == pytest.approx(quat_to_euler123(q_true), abs=1e-9)


def test_ahrs_removes_gyro_bias_in_hover():
    params = GNC.navigation.ahrs
    a = Ahrs(params, 9.80665, 0.0)
    f_B = np.array([0.0, 0.0, 9.80665])
    mag_B = np.array([0.0, 2e-5, -4e-5])
    a.initialise(f_B, mag_B)
    bias = np.array([0.01, -0.02, 0.005])
    for _ in range(150 * 50):  # 150 s at the control rate (bias time constant ~17 s), 4 gyro samples/step
        a.correct(f_B, np.zeros(3), mag_B)
        for _ in range(4):
            a.propagate(bias, 0.005)
    phi, theta, psi = a.euler123()
    assert max(abs(phi), abs(theta), abs(psi)) < math.radians(0.5)
    assert np.allclose(a.bias_B, bias, atol=2e-3)


def test_feedback_linearisation_realises_commanded_tilt_acceleration():
    """Integrate the body rates from the computed ω̇ and check q̈ by finite differences."""
    phi, theta, psi = 0.1, -0.15, 0.4
    omega = np.array([0.2, -0.1, 0.05])
    cmd = (0.3, -0.2)
    yaw_acc = 0.1

    def state_after(dt, wdot):
        q = euler123_to_quat(phi, theta, psi)
        w = omega + np.asarray(wdot) * dt  # constant ω̇ over dt: exact second-order
        wm = 0.5 * (omega + w)
        ang = np.linalg.norm(wm) * dt
        axis = wm / np.linalg.norm(wm)
        dq = np.concatenate([[math.cos(ang / 2)], axis * math.sin(ang / 2)])
        w0, x0, y0, z0 = q
        a0, a1, a2, a3 = dq
        qn = np.array([w0 * a0 - x0 * a1 - y0 * a2 - z0 * a3, w0 * a1 + x0 * a0 + y0 * a3 - z0 * a2,
                       w0 * a2 - x0 * a3 + y0 * a0 + z0 * a1, w0 * a3 + x0 * a2 - y0 * a1 + z0 * a0])
        return quat_to_euler123(qn)

    rates = euler_rates(theta, psi, tuple(omega))
    acc = euler_accelerations(phi, theta, rates, cmd, yaw_acc)
    wdot = body_angular_acceleration(theta, psi, rates, acc)
    h = 1e-3
    qs = [tilt_from_euler(*state_after(k * h, wdot)[:2]) for k in (-1, 0, 1)]
    qdd = [(qs[2][i] - 2 * qs[1][i] + qs[0][i]) / h ** 2 for i in (0, 1)]
    assert qdd == pytest.approx(cmd, abs=2e-2)


def test_ahrs_stationary_gyro_calibration_at_rest():
    """Rotors idle on the ground: the gyro reading is the bias (0.5 s time constant: 8 of them here)."""
    params = GNC.navigation.ahrs
    a = Ahrs(params, 9.80665, 0.0)
    f_B = np.array([0.0, 0.0, 9.80665])
    a.initialise(f_B, None)
    bias = np.array([0.015, -0.012, 0.017])  # ~1 deg/s, the BMI088 turn-on offset
    for _ in range(4 * 50):
        a.correct(f_B, np.zeros(3), None)
        for _ in range(4):
            a.propagate(bias, 0.005, at_rest=True)
    assert np.allclose(a.bias_B, bias, atol=1e-4)
    phi, theta, _ = a.euler123()
    assert max(abs(phi), abs(theta)) < math.radians(0.2)
    # a real rotation is not mistaken for bias
    b = list(a.bias_B)
    a.propagate(np.array([0.5, 0.0, 0.0]), 0.005, at_rest=True)
    assert np.allclose(a.bias_B, b, atol=1e-6)


def _aided_gains(N: int = 5, fix_std: float = 2.12, vel_std: float = 0.042):
    from dataclasses import replace

    from borea_sim.design.bandwidth import velocity_aided_design

    nav = GNC.navigation
    va = velocity_aided_design(tuple(nav.velocity_aided_eigenvalues), N, 0.02, fix_std, vel_std,
                               nav.velocity_aided_min_position_rad_s)
    g = lifted_predictor_gains(nav.horizontal_eigenvalues, N)
    return replace(g, lz=va.lz, kv=va.kv, kd=va.kd), va


def test_velocity_aided_predictor_ignores_a_biased_fix_for_velocity_and_disturbance():
    """Position fixes 2 m off (a standalone receiver's correlated error) and unbiased Doppler velocity every
    fix: the velocity-aided predictor (docs/gnc.md §3.9) estimates the unknown disturbance from the velocity
    exactly and puts the position on the fix, 2 m off — without a velocity the position-only predictor
    would be just as far off in position but also learns the disturbance only through the position."""
    N, n = 5, 1500
    g, _ = _aided_gains(N)
    u = 1e-3 * np.sin(np.arange(n) / 40.0)
    d = 3e-4
    z = _truth_trajectory(n, u + d)
    v = np.r_[0.0, np.cumsum(u + d)]  # the velocity at each step (m/step): v[i+1] = v[i] + u[i] + d
    p = PositionPredictor(g)
    for i in range(n):
        if i % N == 0:
            p.measure(i, z[i] + 2.0)
            p.measure_velocity(i, v[i])
        p.propagate(u[i])
    assert p.state.d == pytest.approx(d, rel=1e-3)
    assert p.state.v == pytest.approx(v[n], abs=1e-6)
    assert p.state.z - (z[-1] + v[n - 1]) == pytest.approx(2.0, abs=0.02)


def test_late_velocity_measurements_equal_on_time_ones():
    """Rewind–replay is exact for the velocity-aided correction too (a GNSS velocity arrives 3 steps late)."""
    n, N, lag = 400, 5, 3
    g, _ = _aided_gains(N, fix_std=0.01)
    u = 2e-3 * np.cos(np.arange(n) / 20.0)
    z = _truth_trajectory(n, u + 1e-4)
    v = np.r_[0.0, np.cumsum(u + 1e-4)]
    on_time, late = PositionPredictor(g), PositionPredictor(g)
    for i in range(n):
        if i % N == 0:
            on_time.measure(i, z[i])
            on_time.measure_velocity(i, v[i])
        j = i - lag
        if j >= 0 and j % N == 0:
            late.measure(j, z[j])
            late.measure_velocity(j, v[j])
        on_time.propagate(u[i])
        late.propagate(u[i])
    assert late.state.z == pytest.approx(on_time.state.z, abs=1e-12)
    assert late.state.v == pytest.approx(on_time.state.v, abs=1e-12)
    assert late.state.d == pytest.approx(on_time.state.d, rel=1e-9)
    assert on_time.measure_velocity(on_time.tick, 0.0) is not None
    assert on_time.measure_velocity(on_time.tick, 0.0) is None  # a second one for the same step: ignored
