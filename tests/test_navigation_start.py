"""Navigation starts from the first measurements, not from prior knowledge of the start (issue 9 §2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from borea_sim.config import config_dir
from borea_sim.mission.scenario import Scenario, load_scenario
from borea_sim.navigation.initialisation import (
    below_minimum_height,
    fuse_heights,
    initial_attitude,
    initial_state_from_measurements,
    mag_reference_heading,
)
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch
from borea_sim.stack import build_navigation

G = 9.80665


def _rest_measurements(roll: float, pitch: float, yaw: float, decl: float):
    """Accelerometer and magnetometer at rest for the attitude (phi, theta, psi) of eq. (1)."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("XYZ", [roll, pitch, yaw]).as_matrix()  # body -> L (1-2-3, eq. 1)
    accel_B = R.T @ np.array([0.0, 0.0, G])
    h = mag_reference_heading(decl)
    field_L = np.array([math.cos(h), math.sin(h), -0.8]) * 4.8e-5
    return accel_B, R.T @ field_L


@pytest.mark.parametrize("yaw_deg", [-170.0, -30.0, 0.0, 75.0, 150.0])
def test_initial_state_recovers_attitude_and_position(yaw_deg):
    decl = math.radians(2.5)
    accel, mag = _rest_measurements(0.03, -0.05, math.radians(yaw_deg), decl)
    s = initial_state_from_measurements(accel, mag, (4.0, -3.0, 1.7), 4.0 ** 2,
                                        [below_minimum_height(0.2)], decl)
    assert math.degrees(abs(math.remainder(s.yaw_rad - math.radians(yaw_deg), 2 * math.pi))) < 1e-6
    assert s.position_L_m[:2] == (4.0, -3.0)
    # a standalone GNSS height 1.7 m off: the below-minimum ultrasound return (on the ground) wins
    assert abs(s.position_L_m[2]) < 0.01
    w, x, y, z = initial_attitude(accel, mag, mag_reference_heading(decl))
    up_B = np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])  # R^T e3
    assert np.allclose(up_B, accel / np.linalg.norm(accel), atol=1e-12)


def test_height_fusion_is_inverse_variance():
    z, var = fuse_heights([(1.0, 1.0), (3.0, 1.0)])
    assert (z, var) == (2.0, 0.5)
    assert below_minimum_height(0.2) == (0.0, pytest.approx(0.2 ** 2 / 3))


def _fly(cfg, start, yaw_deg, duration, seed=3, setpoints=()):
    sc = Scenario(name="start", description="start elsewhere", duration_s=duration, seed=seed,
                  setpoints=setpoints, initial_position_m=start, initial_yaw_deg=yaw_deg)
    return run_batch(cfg, sc).log


@pytest.mark.parametrize("grade", ["rtk", "gnss"])
def test_landed_elsewhere_the_estimate_starts_where_the_vehicle_is(grade):
    cfg = load_sim_config(sensor_grade=grade)
    log = _fly(cfg, (4.0, -3.0, 0.0), 120.0, 1.0)
    tol = 0.1 if grade == "rtk" else 3 * 2.2 * math.sqrt(2)  # the receiver's horizontal error, 3 sigma
    assert abs(log.column("x_est")[-1] - 4.0) < tol and abs(log.column("y_est")[-1] + 3.0) < tol
    # the height comes from the ultrasound's below-minimum return, not the (metres-off) GNSS height
    assert np.max(np.abs(log.column("z_est")[10:])) < 0.05
    yaw_err = np.degrees(np.abs(np.remainder(log.column("yaw_est") - math.radians(120.0) + np.pi,
                                             2 * np.pi) - np.pi))
    assert np.max(yaw_err) < 10.0  # from the first magnetometer sample (datasheet noise), no transient


def test_rotors_stay_idle_until_navigation_is_initialised():
    cfg = load_sim_config()
    from borea_sim.mission.scenario import Setpoint

    align = cfg.gnc.navigation.alignment_s
    log = _fly(cfg, (4.0, -3.0, 0.0), 0.0, align + 2.0, setpoints=(Setpoint(0.0, (4.0, -3.0, 2.0)),))
    cmd = np.column_stack([log.column(f"cmd{k}") for k in (1, 2, 3, 4)])
    first_fix_s = cfg.sensors.gps.latency_s  # the fix valid at t = 0 arrives after the receiver latency
    t = log.column("t")
    # no prior knowledge: on the ground until the first fix and the pre-flight alignment after it
    assert np.all(cmd[t < max(first_fix_s, align)] == 0.0)
    assert np.any(cmd[t > align + 0.2] > 0.0) and log.column("z")[-1] > 0.5  # then it takes off
    # ... from where it is: no horizontal transient toward O (5 m away). The take-off's own drift (0.23 m
    # with a 20 deg demand limit, 0.26 m with 17 deg: seed 3's estimate reads 3 deg above the truth and the
    # demand clips) is away from O here, and far below the 5 m a start-at-O prior would cause
    x, y = log.column("x"), log.column("y")
    assert math.hypot(x[-1] - 4.0, y[-1] + 3.0) < 0.4
    assert np.min(np.hypot(x, y)) > 5.0 - 0.05


def test_restart_reinitialises_from_the_next_measurements():
    cfg = load_sim_config()
    nav = build_navigation(cfg)
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    from borea_sim.sensors.suite import SensorSuite
    from borea_sim.stack import build_plant

    plant = build_plant(cfg, replace(sc, initial_position_m=(7.0, 2.0, 0.0)), 1)
    sensors = SensorSuite(cfg.sensors, cfg.site, cfg.gnc.timing.plant_dt_ns, 1)
    dt_ns, k_sub = cfg.gnc.timing.control_dt_ns, cfg.gnc.timing.steps_per_control
    valid = []
    steps = round(cfg.gnc.navigation.alignment_s / cfg.gnc.timing.control_dt_s) + 20  # aligned, then some
    for i in range(2 * steps):
        if i == steps:
            nav.restart()
        for _ in range(k_sub if i else 1):
            if i:
                plant.step(np.zeros(4))
            for s in sensors.sample(plant.truth()):
                nav.ingest(s)
        est = nav.update(i * dt_ns)
        valid.append(est.valid)
    assert not valid[0] and valid[steps - 1] and not valid[steps] and valid[-1]
    assert abs(est.position_m[0] - 7.0) < 0.1 and abs(est.position_m[1] - 2.0) < 0.1
