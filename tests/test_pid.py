"""The cascaded-PID baseline (issue 9 §5) and the control-law registry (issue 11 §4)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from borea_sim.config import ConfigError, config_dir
from borea_sim.control.base import Controller, build_controller, control_law_names
from borea_sim.control.emc import EmcController
from borea_sim.control.horizontal import HorizontalLaw
from borea_sim.control.pid import PidController, attitude_error, attitude_from_thrust
from borea_sim.design.pid_design import (
    AxisGains,
    HorizontalGains,
    _cascade_guess,
    horizontal_closed_loop,
    vertical_closed_loop,
    yaw_closed_loop,
)
from borea_sim.maths.frames import euler123_to_quat, quat_multiply, quat_to_matrix
from borea_sim.maths.pole_placement import chain2_closed_loop, chain2_feedback, chain4_closed_loop
from borea_sim.mission.scenario import load_scenario
from borea_sim.signals import PHASE_HOLD, GuidanceState, NavEstimate
from borea_sim.simulation import run_batch


@pytest.fixture()
def pid(cfg) -> PidController:
    return build_controller("pid", cfg)  # type: ignore[return-value]


def _nav(pos=(0.0, 0.0, 10.0), vel=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), stamp=0):
    return NavEstimate(stamp, tuple(pos), tuple(vel), (0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                       0.0, 0.0, 0.0, tuple(q), tuple(w), (0.0, 0.0, 0.0), True)


def _ref(pos=(0.0, 0.0, 10.0), yaw=0.0, acc=(0.0, 0.0, 0.0)):
    z = (0.0, 0.0, 0.0)
    return GuidanceState(0, tuple(pos), z, tuple(acc), z, z, yaw, tuple(pos), PHASE_HOLD, PHASE_HOLD, 0.0)


def _eig_w(A, T):
    """Closed-loop eigenvalues as continuous-equivalent rates ``-ln(λ)/T`` (sorted)."""
    return np.sort(np.real(-np.log(np.linalg.eigvals(A).astype(complex)) / T))


# ------------------------------------------------------------------------------------------ registry
def test_registry_builds_each_law_and_rejects_unknown_names(cfg):
    assert set(control_law_names()) >= {"emc", "pid"}
    assert isinstance(build_controller("emc", cfg), EmcController)
    assert isinstance(build_controller("pid", cfg), PidController)
    for law in control_law_names():
        assert isinstance(build_controller(law, cfg), Controller)   # the Protocol, structurally
    with pytest.raises(ConfigError, match="unknown control law 'lqr'"):
        build_controller("lqr", cfg)


def test_gnc_yaml_selects_the_law(cfg):
    assert cfg.gnc.control.law == "emc"
    c = replace(cfg, gnc=replace(cfg.gnc, control=replace(cfg.gnc.control, law="pid")))
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    d = cfg.gnc.navigation.alignment_s + 1.0  # take-off after the pre-flight alignment
    by_yaml = run_batch(c, sc, duration_s=d, ideal_sensors=True).log
    by_arg = run_batch(cfg, sc, duration_s=d, ideal_sensors=True, controller="pid").log
    emc = run_batch(cfg, sc, duration_s=d, ideal_sensors=True).log
    assert np.array_equal(by_yaml.column("cmd1"), by_arg.column("cmd1"))
    assert not np.array_equal(by_yaml.column("cmd1"), emc.column("cmd1"))


@pytest.mark.slow
def test_borea_sim_rejects_an_unknown_controller_in_one_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "borea_ros.cli", "sim", "--scenario",
                        str(config_dir() / "scenarios" / "paper.yaml"), "--out", str(tmp_path), "-q",
                        "--duration", "0.1", "--controller", "lqr"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "unknown control law 'lqr'" in p.stderr


def test_control_node_parameter_selects_the_law():
    from borea_ros.nodes.control import ControlNodeParams
    from borea_ros.params import load_node_params

    assert load_node_params("control", params_type=ControlNodeParams).controller == ""
    p = load_node_params("control", None, ["controller:=pid"], params_type=ControlNodeParams)
    assert p.controller == "pid"


def test_reset_forgets_integrators_and_rotor_model(pid):
    for k in range(20):
        pid.update(_nav(pos=(0.5, 0.0, 10.0), stamp=k), _ref())
    assert any(v != 0.0 for v in pid.i_vel) and np.any(pid.omega_model != 0.0)
    pid.reset()
    assert pid.i_vel == [0.0] * 3 and pid.i_rate == [0.0] * 3 and not np.any(pid.omega_model)
    assert pid.steps == 0 and pid.saturation_fraction == 0.0


# ------------------------------------------------------------------------------------------ hover
def test_hover_equilibrium_thrust_is_m_g(pid, cfg):
    """At the reference, level and still, the PID commands m g, no torque; navigation is told u_z = 0."""
    v = cfg.vehicle
    g = cfg.environment.gravity_m_s2
    pid.omega_model = np.full(4, v.hover_speed_rad_s)
    cmd, emc = pid.update(_nav(), _ref())
    f = v.rotor.c_f * np.asarray(cmd.speed_rad_s) ** 2
    thrust, torque = pid.dispatcher.wrench(f)
    assert thrust == pytest.approx(v.mass_kg * g, rel=1e-12)
    assert np.allclose(torque, 0.0, atol=1e-12)
    assert emc.thrust_accel_m_s2 == pytest.approx(g, rel=1e-12) and abs(emc.u_z_m_s2) < 1e-12
    assert np.allclose(emc.u_tilt_1_s2, 0.0, atol=1e-12) and abs(emc.u_yaw_rad_s2) < 1e-12
    # the voltage that holds the hover speed (the rotor inverse is EMC's)
    assert np.allclose(cmd.normalized * v.rotor.v_max_V, v.hover_voltage_V, rtol=1e-9)


def test_idle_reference_stops_the_rotors_and_tells_navigation_at_rest(pid):
    ref = replace(_ref(), phase_vertical=2)
    cmd, emc = pid.update(_nav(pos=(0.0, 0.0, 0.0)), ref)
    assert not np.any(cmd.normalized) and emc.thrust_accel_m_s2 == 0.0


# ------------------------------------------------------------------------------------------ quaternion error
def _rand_quat(rng, max_angle):
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    a = rng.uniform(0.0, max_angle)
    return np.array([math.cos(a / 2), *(math.sin(a / 2) * axis)])


def test_quaternion_error_zero_at_target_antipodal_invariant_and_small_angle_rotation_vector():
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = _rand_quat(rng, math.pi)
        assert np.allclose(attitude_error(tuple(q), tuple(q), 1.0), 0.0, atol=1e-12)
        dq = _rand_quat(rng, 0.01)                 # small body-frame rotation q_d = q ⊗ dq
        qd = quat_multiply(q, dq)
        e = np.array(attitude_error(tuple(q), tuple(qd), 1.0))
        rotvec = 2.0 * dq[1:] * np.sign(dq[0])
        assert np.allclose(e, rotvec, rtol=0, atol=1e-6)
        assert np.allclose(e, attitude_error(tuple(-q), tuple(-qd), 1.0), atol=1e-12)  # q and -q alike
        assert np.allclose(e, attitude_error(tuple(q), tuple(-qd), 1.0), atol=1e-12)


def test_quaternion_error_is_tilt_prioritised():
    """Yaw weight 0: the error is the shortest rotation of the thrust axis only (no yaw part);
    a pure yaw error is scaled by the yaw weight."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = _rand_quat(rng, 0.6)
        qd = _rand_quat(rng, 0.6)
        e0 = np.array(attitude_error(tuple(q), tuple(qd), 0.0))
        R, Rd = quat_to_matrix(q), quat_to_matrix(qd)
        z, zd = R[:, 2], Rd[:, 2]
        assert abs(e0[2]) < 1e-12                                  # perpendicular to the body thrust axis
        axis_B = R.T @ np.cross(z, zd)                             # shortest tilt rotation, body frame
        angle = math.atan2(np.linalg.norm(np.cross(z, zd)), float(z @ zd))
        assert np.allclose(e0, 2.0 * math.sin(angle / 2) * axis_B / np.linalg.norm(axis_B), atol=1e-9)
    q = euler123_to_quat(0.0, 0.0, 0.3)
    for w in (0.0, 0.25, 1.0):
        e = attitude_error(tuple(euler123_to_quat(0.0, 0.0, 0.0)), tuple(q), w)
        assert e[0] == pytest.approx(0.0, abs=1e-12) and e[1] == pytest.approx(0.0, abs=1e-12)
        assert e[2] == pytest.approx(2.0 * math.sin(w * 0.15), abs=1e-12)


def test_attitude_from_thrust_points_the_body_z_and_keeps_the_heading():
    rng = np.random.default_rng(5)
    for _ in range(100):
        z = rng.standard_normal(3) * np.array([0.3, 0.3, 0.0]) + np.array([0.0, 0.0, 1.0])
        z /= np.linalg.norm(z)
        yaw = float(rng.uniform(-math.pi, math.pi))
        R = quat_to_matrix(np.array(attitude_from_thrust(tuple(z), yaw)))
        assert np.allclose(R[:, 2], z, atol=1e-12)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(yaw, abs=0.05 + 1e-9) or abs(
            math.remainder(math.atan2(R[1, 0], R[0, 0]) - yaw, 2 * math.pi)) < 0.05


# ------------------------------------------------------------------------------------------ anti-windup
def test_rate_integrator_does_not_wind_up_while_the_dispatch_saturates(pid):
    q = tuple(euler123_to_quat(0.0, 0.0, 0.0))
    ref = _ref()
    # a 5 rad/s roll asks 3.3 N m of roll torque, beyond the ~1.8 N m the rotors have at hover
    nav = _nav(q=q, w=(-5.0, 0.0, 0.0))
    pid.update(nav, ref)
    first = pid.i_rate[0]     # the step before the first saturated dispatch integrates
    for k in range(1, 200):
        pid.update(replace(nav, stamp_ns=k), ref)
    assert pid.saturated_steps == 200
    assert pid.i_rate[0] == first < 0.5 * pid.pid.rate_integrator_limit_rad_s2   # frozen, not at the clamp


def test_velocity_integrator_does_not_wind_up_against_the_tilt_limit(pid):
    ref = _ref(pos=(0.0, 0.0, 10.0))
    nav = _nav(pos=(-30.0, 0.0, 10.0))       # 30 m behind: the demand is far beyond the tilt limit
    for k in range(500):
        pid.update(replace(nav, stamp_ns=k), ref)
    assert pid.i_vel[0] <= 1e-12              # never grows in the direction of the saturated demand
    # vertical: a climb demand beyond the thrust envelope freezes the vertical integrator
    pid.reset()
    nav = _nav(pos=(0.0, 0.0, -200.0))
    for k in range(200):
        pid.update(replace(nav, stamp_ns=k), ref)
    assert pid.i_vel[2] == 0.0


def test_rate_d_acts_on_the_measurement_not_on_the_setpoint(cfg):
    c = replace(cfg.gnc.control, pid=replace(cfg.gnc.control.pid, rate_d=0.5))
    p = PidController(c, cfg.vehicle, cfg.environment.gravity_m_s2, cfg.gnc.timing.control_dt_s)
    p.update(_nav(), _ref())
    # a setpoint step (yaw reference jumps): no derivative kick
    p.update(_nav(stamp=1), _ref(yaw=0.2))
    assert p.d_rate == [0.0, 0.0, 0.0]
    # a measured rate step: the D term sees it
    p.update(_nav(stamp=2, w=(0.1, 0.0, 0.0)), _ref(yaw=0.2))
    assert p.d_rate[0] > 0.0


# ------------------------------------------------------------------------------------------ bandwidths
def test_integrator_free_cascade_has_exactly_emcs_eigenvalues(cfg):
    """Rule, part 1: ``K_n = c_n / c_{n−1}`` makes the P cascade EMC's state feedback."""
    c = cfg.gnc.control
    T, g = cfg.gnc.timing.control_dt_s, cfg.environment.gravity_m_s2
    k_x, k_v, k_q, k_w = _cascade_guess(c.horizontal_eigenvalues, T)
    A = horizontal_closed_loop(HorizontalGains(k_x, k_v, 0.0, k_q, k_w, 0.0, 0.0), T, g)
    law = HorizontalLaw(c.horizontal_eigenvalues, 0.3)
    emc = np.linalg.eigvals(chain4_closed_loop(law.gains(g * T * T), g * T * T))
    pid_eigs = np.sort(np.real(np.linalg.eigvals(A)))[:4]           # the two integrator states sit at 1
    assert np.allclose(pid_eigs, np.sort(np.real(emc)), atol=1e-9)
    assert np.allclose(pid_eigs, np.sort(c.horizontal_eigenvalues), atol=1e-9)
    k_z, k_vz = _cascade_guess(c.vertical_eigenvalues, T)
    Av = vertical_closed_loop(AxisGains(k_z, k_vz, 0.0), T)
    emc_v = np.linalg.eigvals(chain2_closed_loop(*chain2_feedback(c.vertical_eigenvalues)))
    assert np.allclose(np.sort(np.real(np.linalg.eigvals(Av)))[:2], np.sort(np.real(emc_v)), atol=1e-9)


def test_pid_loops_have_emcs_eigenvalues_plus_the_integrators(pid, cfg):
    """Rule, full: the placed gains (integrators on) keep EMC's eigenvalues and add the integrators'."""
    c, p = cfg.gnc.control, cfg.gnc.control.pid
    T, g = cfg.gnc.timing.control_dt_s, cfg.environment.gravity_m_s2
    cases = [
        (horizontal_closed_loop(pid.h, T, g), [*c.horizontal_eigenvalues, p.velocity_integrator_eigenvalue,
                                               p.rate_integrator_eigenvalue]),
        (vertical_closed_loop(pid.v, T), [*c.vertical_eigenvalues, p.velocity_integrator_eigenvalue]),
        (yaw_closed_loop(pid.yaw, T), [*c.spin_eigenvalues, p.yaw_rate_integrator_eigenvalue]),
    ]
    for A, want in cases:
        got = np.linalg.eigvals(A)
        assert np.allclose(np.sort(np.real(got)), np.sort(want), atol=1e-6)
        assert np.allclose(np.imag(got), 0.0, atol=1e-6)
    for v in (pid.h.k_x, pid.h.k_v, pid.h.k_iv, pid.h.k_q, pid.h.k_w, pid.h.k_iw, pid.v.k_p_outer, pid.v.k_p,
              pid.v.k_i, pid.yaw.k_p_outer, pid.yaw.k_p, pid.yaw.k_i):
        assert v > 0.0


def test_implemented_pid_is_the_design_model_about_hover(pid, cfg):
    """Small-signal check that :class:`PidController` is the law :mod:`pid_design` places (roll/pitch
    rate gain scaled by ``rate_gain_scale``): one step from hover with a 1 cm position error commands
    ``q̈ = K_ω K_q K_v K_x δ / g`` (and likewise for a velocity and an attitude error)."""
    g = cfg.environment.gravity_m_s2
    h = pid.h
    k_w = h.k_w * cfg.gnc.control.pid.rate_gain_scale  # the placed rate gain, scaled for margin (§5.1)
    d = 0.01
    cases = [  # (nav, expected q̈_y) — paper y = r_x, q_y = sin θ (pitch tilts thrust towards +x)
        (_nav(pos=(-d, 0.0, 10.0)), k_w * h.k_q * h.k_v * h.k_x * d / g),
        (_nav(vel=(-d, 0.0, 0.0)), k_w * h.k_q * h.k_v * d / g),
        (_nav(q=tuple(euler123_to_quat(0.0, -d, 0.0))), k_w * h.k_q * d),
        (_nav(w=(0.0, -d, 0.0)), k_w * d),
    ]
    for nav, want in cases:
        pid.reset()
        pid.omega_model = np.full(4, cfg.vehicle.hover_speed_rad_s)
        _, emc = pid.update(nav, _ref())
        assert emc.u_tilt_1_s2[1] == pytest.approx(want, rel=0.02)
    # vertical: 1 cm low → u_z = K_vz K_z δ
    pid.reset()
    _, emc = pid.update(_nav(pos=(0.0, 0.0, 10.0 - d)), _ref())
    assert emc.u_z_m_s2 == pytest.approx(pid.v.k_p * pid.v.k_p_outer * d, rel=1e-6)


# ------------------------------------------------------------------------------------------ mission
def test_pid_flies_the_paper_mission_with_ideal_sensors(cfg):
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    r = run_batch(cfg, sc, ideal_sensors=True, controller="pid")
    from borea_sim.mission.flight_log import COLUMNS
    from borea_sim.mission.metrics import mission_metrics

    m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, sc)
    assert len(m["targets"]) == 4
    assert all(t["error_m"] < 0.5 for t in m["targets"]), m["targets"]
    assert max(m["tracking_error_m"]["max"]) < 0.5
    assert m["max_tilt_deg"] < cfg.gnc.control.safety_tilt_deg


# ------------------------------------------------------------------------------------ feed-forward (issue 17)
@pytest.mark.parametrize("heading", [0.0, 1.0])
def test_jerk_and_snap_feed_forward_turn_the_thrust_axis_as_the_reference_does(cfg, heading):
    """(P1–P2, docs/gnc.md §7) On the reference at hover, a reference jerk j adds the rate setpoint
    |j|/g (commanded angular acceleration K_ω |j|/g) about the axis that tilts the thrust towards j, and
    a reference snap s adds |s|/g of angular acceleration; switched off, neither acts (PX4's structure)."""
    g = cfg.environment.gravity_m_s2
    z = (0.0, 0.0, 0.0)
    q = (math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2))

    def tilt_accel(jerk, snap, ff=True):
        pid_p = replace(cfg.gnc.control.pid, jerk_snap_feedforward=ff)
        c = PidController(replace(cfg.gnc.control, pid=pid_p), cfg.vehicle, g, cfg.gnc.timing.control_dt_s)
        c.omega_model = np.full(4, c.w_hover)
        ref = GuidanceState(0, (0.0, 0.0, 10.0), z, z, (*jerk, 0.0), (*snap, 0.0), heading, (0.0, 0.0, 10.0),
                            PHASE_HOLD, PHASE_HOLD, 0.0)
        _, emc = c.update(_nav(q=q), ref)
        return np.array(emc.u_tilt_1_s2), c

    base, c = tilt_accel((0.0, 0.0), (0.0, 0.0))
    assert np.allclose(base, 0.0, atol=1e-9)
    for e in ((1.0, 0.0), (0.0, -1.0)):
        dj, _ = tilt_accel(e, (0.0, 0.0))
        ds, _ = tilt_accel((0.0, 0.0), e)
        assert np.linalg.norm(dj) == pytest.approx(c.k_rate[0] / g, rel=1e-3)
        assert np.linalg.norm(ds) == pytest.approx(1.0 / g, rel=1e-3)
        assert np.allclose(dj / np.linalg.norm(dj), ds / np.linalg.norm(ds), atol=1e-6)   # the same axis
        off, _ = tilt_accel(e, e, ff=False)
        assert np.allclose(off, 0.0, atol=1e-9)
    # the feed-forward turns the way the feedback does for a reference acceleration the same way
    pid_p = replace(cfg.gnc.control.pid, jerk_snap_feedforward=False)
    c0 = PidController(replace(cfg.gnc.control, pid=pid_p), cfg.vehicle, g, cfg.gnc.timing.control_dt_s)
    c0.omega_model = np.full(4, c0.w_hover)
    ref = GuidanceState(0, (0.0, 0.0, 10.0), z, (0.3, 0.0, 0.0), z, z, heading, (0.0, 0.0, 10.0),
                        PHASE_HOLD, PHASE_HOLD, 0.0)
    fb = np.array(c0.update(_nav(q=q), ref)[1].u_tilt_1_s2)
    # towards +x and towards -y are perpendicular tilt directions
    dx, _ = tilt_accel((1.0, 0.0), (0.0, 0.0))
    assert float(fb @ dx) > 0.99 * np.linalg.norm(fb) * np.linalg.norm(dx)
    dy, _ = tilt_accel((0.0, -1.0), (0.0, 0.0))
    assert abs(float(dx @ dy)) < 1e-6 * float(dx @ dx)
