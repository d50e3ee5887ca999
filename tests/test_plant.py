"""The nonlinear plant: equilibria, free fall, rigid-body invariants, rotor gyroscopics, ground contact."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from borea_sim.config import ConfigError
from borea_sim.control.dispatch import Dispatcher
from borea_sim.maths.frames import euler123_to_quat, quat_to_euler123, quat_to_matrix
from borea_sim.plant.dynamics import Plant
from borea_sim.plant.vehicle import load_vehicle
from borea_sim.plant.wind import load_environment

REPO = Path(__file__).resolve().parent.parent
DT = 0.005


@pytest.fixture(scope="module")
def env(env_real):
    """Still air."""
    return dataclasses.replace(env_real, wind=dataclasses.replace(env_real.wind, enabled=False))


@pytest.fixture(scope="module")
def vehicle_real(env_real):
    return load_vehicle(environment=env_real)


@pytest.fixture(scope="module")
def ideal(vehicle_real):
    """No misalignment, no rotor or body drag, no reaction torque."""
    return dataclasses.replace(
        vehicle_real, rotor_misalignment_rad=((0.0, 0.0),) * 4, parasitic_drag_area_m2=(0.0, 0.0, 0.0),
        rotor=dataclasses.replace(vehicle_real.rotor, drag_coeff=0.0), rotor_reaction_torque=False)


@pytest.fixture(scope="module")
def nominal(vehicle_real):
    """No misalignment, drag kept."""
    return dataclasses.replace(vehicle_real, rotor_misalignment_rad=((0.0, 0.0),) * 4)


def steady_volts(vehicle, omega):
    return np.asarray(omega, dtype=float) / vehicle.rotor.b_rad_per_s_per_V


# --- equilibria and free motion ----------------------------------------------------------------------

def test_hover_voltage_holds_the_vehicle_still(nominal, env):
    plant = Plant(nominal, env, DT, seed=1)
    w_h = nominal.hover_speed_rad_s
    plant.set_state([1.0, 2.0, 10.0], [0, 0, 0], euler123_to_quat(0, 0, 0.4), [0, 0, 0], [w_h] * 4)
    volts = np.full(4, nominal.hover_voltage_V)
    assert np.max(np.abs(plant.state_derivative(volts)[3:])) < 1e-9
    for _ in range(400):
        plant.step(volts)
    tr = plant.truth()
    np.testing.assert_allclose(tr.position_L, [1.0, 2.0, 10.0], atol=1e-9)
    assert np.max(np.abs(tr.velocity_L)) < 1e-9 and np.max(np.abs(tr.omega_B)) < 1e-9
    np.testing.assert_allclose(tr.specific_force_B, [0, 0, env.gravity_m_s2], atol=1e-9)
    assert not tr.on_ground


def test_free_fall_matches_minus_g_t2_over_2(ideal, env):
    plant = Plant(ideal, env, DT, seed=1)
    plant.set_state([0, 0, 100.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)
    for _ in range(600):
        plant.step(np.zeros(4))
    t = 600 * DT
    tr = plant.truth()
    g = env.gravity_m_s2
    assert tr.position_L[2] == pytest.approx(100.0 - 0.5 * g * t * t, abs=1e-9)
    assert tr.velocity_L[2] == pytest.approx(-g * t, abs=1e-9)
    np.testing.assert_allclose(tr.specific_force_B, 0.0, atol=1e-12)  # accelerometer reads 0 in free fall
    assert plant.stamp_ns == 600 * 5_000_000


def test_free_fall_with_drag_tends_to_terminal_speed(vehicle_real, env):
    """Body drag only (rotors off): terminal speed sqrt(2 m g / (rho CdA_z))."""
    plant = Plant(vehicle_real, env, DT, seed=1)
    plant.set_state([0, 0, 3000.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)
    for _ in range(int(40 / DT)):
        plant.step(np.zeros(4))
    v_t = math.sqrt(2 * vehicle_real.mass_kg * env.gravity_m_s2
                    / (env.air_density_kg_m3 * vehicle_real.parasitic_drag_area_m2[2]))
    assert -plant.truth().velocity_L[2] == pytest.approx(v_t, rel=1e-3)


def test_rigid_body_invariants_and_unit_quaternion(ideal, env):
    """Rotors off, no drag: translational energy, rotational energy and L-frame angular momentum conserved."""
    plant = Plant(ideal, env, DT, seed=1)
    q0 = euler123_to_quat(0.3, -0.2, 1.0)
    w0 = np.array([1.0, -2.0, 0.5])
    plant.set_state([0, 0, 50.0], [1.0, -2.0, 3.0], q0, w0, [0] * 4)
    J = np.array(ideal.inertia_kg_m2)
    g = env.gravity_m_s2

    def invariants(tr):
        e_t = 0.5 * tr.velocity_L @ tr.velocity_L + g * tr.position_L[2]
        e_r = 0.5 * tr.omega_B @ (J * tr.omega_B)
        h_L = quat_to_matrix(tr.quat_LB) @ (J * tr.omega_B)
        return e_t, e_r, h_L

    e_t0, e_r0, h0 = invariants(plant.truth())
    max_norm_err = 0.0
    for _ in range(400):
        plant.step(np.zeros(4))
        max_norm_err = max(max_norm_err, abs(np.linalg.norm(plant.state[6:10]) - 1.0))
    e_t, e_r, h = invariants(plant.truth())
    assert e_t == pytest.approx(e_t0, rel=1e-12)
    assert e_r == pytest.approx(e_r0, rel=1e-7)
    np.testing.assert_allclose(h, h0, rtol=0, atol=1e-7 * np.linalg.norm(h0))
    assert max_norm_err < 1e-14
    # and the body really tumbled (the test is not vacuous)
    assert np.linalg.norm(plant.truth().omega_B - w0) > 0.1


# --- torques -----------------------------------------------------------------------------------------

def test_gyroscopic_term_instantaneous(ideal, env):
    """Rolling at p with net rotor momentum h along +b3: pitch acceleration p h / J_y (-omega x h_r)."""
    plant = Plant(ideal, env, DT, seed=1)
    w_rot = np.array([600.0, 300.0, 600.0, 300.0])  # sigma = (+1, -1, +1, -1): h = J_r * 600
    p = 0.8
    plant.set_state([0, 0, 50.0], [0, 0, 0], [1, 0, 0, 0], [p, 0, 0], w_rot)
    d = plant.state_derivative(steady_volts(ideal, w_rot))
    h = ideal.rotor.J_r * np.dot(ideal.spin_direction, w_rot)
    assert h > 0
    J = ideal.inertia_kg_m2
    assert d[11] == pytest.approx(p * h / J[1], rel=1e-12)
    assert d[10] == pytest.approx(0.0, abs=1e-12)
    mz = ideal.rotor.c_m * np.dot(ideal.spin_sign, w_rot**2)
    assert d[12] == pytest.approx(mz / J[2], rel=1e-12)
    np.testing.assert_allclose(d[13:], 0.0, atol=1e-9)


def test_spinning_up_rotors_while_rolling_precesses_into_pitch(ideal, env):
    """Spin up the sigma=+1 rotors (1, 3) while rolling: omega_y grows as the integral of p h(t) / J_y."""
    plant = Plant(ideal, env, DT, seed=1)
    plant.set_state([0, 0, 50.0], [0, 0, 0], [1, 0, 0, 0], [0.5, 0, 0], [0] * 4)
    volts = np.array([ideal.rotor.v_max_V, 0.0, ideal.rotor.v_max_V, 0.0])

    def precession_rate(tr):  # p h(t) / J_y with h = J_r (w_1 + w_3)
        h = ideal.rotor.J_r * (tr.rotor_speed[0] + tr.rotor_speed[2])
        return tr.omega_B[0] * h / ideal.inertia_kg_m2[1]

    predicted, rate = 0.0, precession_rate(plant.truth())
    for _ in range(20):
        plant.step(volts)
        new_rate = precession_rate(plant.truth())
        predicted += 0.5 * DT * (rate + new_rate)
        rate = new_rate
    q_rate = plant.truth().omega_B[1]
    assert q_rate > 0.01
    assert q_rate == pytest.approx(predicted, rel=0.05)


def test_yaw_torque_sign_follows_s_k(ideal, env):
    """Rotors 2 and 4 (s=+1) faster than 1 and 3: positive (counter-clockwise from above) yaw acceleration."""
    plant = Plant(ideal, env, DT, seed=1)
    w_rot = np.array([480.0, 560.0, 480.0, 560.0])
    plant.set_state([0, 0, 20.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], w_rot)
    volts = steady_volts(ideal, w_rot)
    assert plant.state_derivative(volts)[12] > 0
    for _ in range(100):
        plant.step(volts)
    assert plant.truth().omega_B[2] > 0 and plant.euler123()[2] > 0


def test_plant_torques_match_dispatch_matrix(ideal, env):
    """J omega' and collective thrust of the plant equal B f of eq. (9), random steady rotor speeds."""
    disp = Dispatcher(ideal)
    rng = np.random.default_rng(11)
    J = np.array(ideal.inertia_kg_m2)
    plant = Plant(ideal, env, DT, seed=1)
    for _ in range(10):
        w_rot = rng.uniform(200, 900, 4)
        plant.set_state([0, 0, 20.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], w_rot)
        d = plant.state_derivative(steady_volts(ideal, w_rot))
        thrust, torque = disp.wrench(ideal.rotor.c_f * w_rot**2)
        np.testing.assert_allclose(J * d[10:13], torque, rtol=1e-12, atol=1e-15)
        assert ideal.mass_kg * (d[5] + env.gravity_m_s2) == pytest.approx(thrust, rel=1e-12)


def test_reaction_torque_of_accelerating_rotors(vehicle_real, env):
    """With the reaction term, spinning up rotors 1 and 3 (sigma=+1) yaws the body negatively by J_r w'."""
    v = dataclasses.replace(vehicle_real, rotor_misalignment_rad=((0.0, 0.0),) * 4)
    plant = Plant(v, env, DT, seed=1)
    plant.set_state([0, 0, 20.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)
    volts = np.array([5.0, 0.0, 5.0, 0.0])
    d = plant.state_derivative(volts)
    wdot = v.rotor.q_per_s * v.rotor.b_rad_per_s_per_V * 5.0
    assert d[13] == pytest.approx(wdot, rel=1e-12)
    assert d[12] == pytest.approx(-2 * v.rotor.J_r * wdot / v.inertia_kg_m2[2], rel=1e-12)


@pytest.mark.parametrize("axis, velocity, wind", [
    (0, (3.0, 0.0, 0.0), (0.0, 0.0, 0.0)),   # moving at +3 m/s east in still air: drag to the west
    (1, (0.0, 0.0, 0.0), (0.0, 4.0, 0.0)),   # at rest in a steady 4 m/s wind to the north: pushed north
], ids=["moving_in_still_air", "steady_wind_pushes_downwind"])
def test_rotor_and_body_drag_oppose_air_relative_velocity(nominal, env_real, axis, velocity, wind):
    """Hovering rotors, air-relative velocity ``u = v - w`` along one axis:
    a = -(4 c_w w_h u + rho CdA u |u| / 2) / m, no vertical part."""
    calm = dataclasses.replace(env_real.wind.turbulence, enabled=False)
    env = dataclasses.replace(env_real, wind=dataclasses.replace(
        env_real.wind, enabled=any(wind), mean_L_m_s=wind, gusts=(), turbulence=calm))
    plant = Plant(nominal, env, DT, seed=1)
    w_h = nominal.hover_speed_rad_s
    plant.set_state([0, 0, 20.0], list(velocity), [1, 0, 0, 0], [0, 0, 0], [w_h] * 4)
    d = plant.state_derivative(np.full(4, nominal.hover_voltage_V))
    u = velocity[axis] - wind[axis]
    drag = 4 * nominal.rotor.drag_coeff * w_h * u + 0.5 * env.air_density_kg_m3 * \
        nominal.parasitic_drag_area_m2[axis] * u * abs(u)
    assert d[3 + axis] == pytest.approx(-drag / nominal.mass_kg, rel=1e-12)
    assert d[5] == pytest.approx(0.0, abs=1e-9)  # in-plane drag has no vertical part
    np.testing.assert_array_equal(plant.truth().wind_L, wind)


# --- ground contact ----------------------------------------------------------------------------------

def test_starts_landed_at_rest(vehicle_real, env_real):
    plant = Plant(vehicle_real, env_real, DT, seed=2)
    plant.reset(position_L=(3.0, -1.0, 0.0), yaw_rad=0.3)
    tr = plant.truth()
    assert tr.on_ground and tr.stamp_ns == 0
    np.testing.assert_array_equal(tr.position_L, [3.0, -1.0, 0.0])
    np.testing.assert_array_equal(tr.rotor_speed, 0.0)
    np.testing.assert_allclose(quat_to_euler123(tr.quat_LB), (0, 0, 0.3), atol=1e-15)
    np.testing.assert_allclose(tr.specific_force_B, [0, 0, env_real.gravity_m_s2], atol=1e-15)
    with pytest.raises(ValueError):
        tr.position_L[0] = 1.0  # Truth arrays are read-only


def test_stays_on_ground_below_weight_in_turbulence(vehicle_real, env_real):
    """95 % of the weight, turbulent wind: never moves, never sinks."""
    plant = Plant(vehicle_real, env_real, DT, seed=2)
    f = 0.95 * vehicle_real.mass_kg * env_real.gravity_m_s2 / 4
    volts = steady_volts(vehicle_real, np.full(4, math.sqrt(f / vehicle_real.rotor.c_f)))
    for _ in range(800):
        plant.step(volts)
        tr = plant.truth()
        assert tr.on_ground and tr.position_L[2] == 0.0
    np.testing.assert_array_equal(tr.position_L, 0.0)
    np.testing.assert_array_equal(tr.velocity_L, 0.0)
    assert sum(tr.rotor_thrust) == pytest.approx(4 * f, rel=1e-3)


def test_lifts_off_only_when_thrust_exceeds_weight(ideal, env):
    plant = Plant(ideal, env, DT, seed=2)
    weight = ideal.mass_kg * env.gravity_m_s2
    volts = steady_volts(ideal, np.full(4, math.sqrt(1.05 * weight / 4 / ideal.rotor.c_f)))
    thrust_before = 0.0
    for _ in range(1000):
        plant.step(volts)
        tr = plant.truth()
        if not tr.on_ground:
            break
        thrust_before = sum(tr.rotor_thrust)
        assert thrust_before <= weight * (1 + 1e-12)
    else:
        pytest.fail("never lifted off")
    assert sum(tr.rotor_thrust) > weight
    assert thrust_before > 0.995 * weight  # it left at the first step with thrust above weight
    for _ in range(200):
        plant.step(volts)
    assert plant.truth().position_L[2] > 0.05 and not plant.on_ground


def test_falls_lands_level_and_keeps_heading(ideal, env):
    plant = Plant(ideal, env, DT, seed=2)
    plant.set_state([5.0, 6.0, 2.0], [0.0, 0.0, 0.0], euler123_to_quat(0.2, -0.1, 0.7), [0, 0, 0], [0] * 4)
    zmin = math.inf
    for _ in range(400):
        plant.step(np.zeros(4))
        zmin = min(zmin, plant.truth().position_L[2])
    tr = plant.truth()
    assert zmin == 0.0 and tr.on_ground
    np.testing.assert_array_equal(tr.velocity_L, 0.0)
    np.testing.assert_array_equal(tr.omega_B, 0.0)
    np.testing.assert_allclose(quat_to_euler123(tr.quat_LB), (0.0, 0.0, 0.7), atol=1e-12)
    np.testing.assert_allclose(tr.position_L, [5.0, 6.0, 0.0], atol=1e-12)


def test_hard_landing_under_thrust_does_not_sink(ideal, env):
    """Descending fast with thrust above weight: the contact stops it at z = 0 and it climbs again."""
    plant = Plant(ideal, env, DT, seed=2)
    w = math.sqrt(1.2 * ideal.mass_kg * env.gravity_m_s2 / 4 / ideal.rotor.c_f)
    plant.set_state([0, 0, 0.02], [0, 0, -3.0], [1, 0, 0, 0], [0, 0, 0], [w] * 4)
    zs = []
    for _ in range(100):
        plant.step(steady_volts(ideal, [w] * 4))
        zs.append(plant.truth().position_L[2])
    assert min(zs) == 0.0 and zs[-1] > 0.0 and not plant.on_ground


# --- implementation ----------------------------------------------------------------------------------

_RUN = textwrap.dedent("""
    import numpy as np
    from borea_sim.plant.dynamics import Plant
    from borea_sim.plant.vehicle import load_vehicle
    from borea_sim.plant.wind import load_environment

    def run():
        env = load_environment()
        veh = load_vehicle(environment=env)
        plant = Plant(veh, env, 0.005, seed=7)
        rows = []
        for k in range(300):
            volts = veh.hover_voltage_V * (1.08 + 0.05 * np.sin(0.05 * k + np.arange(4)))
            plant.step(volts)
            tr = plant.truth()
            rows.append(np.concatenate([tr.position_L, tr.velocity_L, tr.quat_LB, tr.omega_B,
                                        tr.rotor_speed, tr.specific_force_B, tr.wind_L]))
        return np.array(rows)
""")


@pytest.mark.slow
def test_jit_and_pure_python_agree(tmp_path):
    ns: dict = {}
    exec(_RUN, ns)
    here = ns["run"]()
    out = tmp_path / "nojit.npy"
    code = _RUN + (f"\nimport borea_sim._compiled.jit as j\nassert not j.JIT_ENABLED\n"
                   f"np.save({str(out)!r}, run())\n")
    envvars = dict(os.environ, BOREA_NO_JIT="1")
    subprocess.run([sys.executable, "-c", code], check=True, env=envvars, cwd=REPO, timeout=120)
    other = np.load(out)
    assert here.shape == other.shape == (300, 23)
    assert here[-1, 2] > 0.1  # it flew
    np.testing.assert_allclose(here, other, rtol=0, atol=1e-12)


def test_same_seed_same_run_and_reset_restarts(vehicle_real, env_real):
    a = Plant(vehicle_real, env_real, DT, seed=5)
    b = Plant(vehicle_real, env_real, DT, seed=6)
    volts = np.full(4, vehicle_real.hover_voltage_V * 1.1)
    for p in (a, b):
        for _ in range(300):
            p.step(volts)
    first = a.truth().position_L.copy()
    assert np.linalg.norm(first - b.truth().position_L) > 1e-6
    a.reset()
    for _ in range(300):
        a.step(volts)
    np.testing.assert_array_equal(a.truth().position_L, first)


def test_bad_inputs_raise_value_error(vehicle_real, env_real):
    plant = Plant(vehicle_real, env_real, DT, seed=1)
    with pytest.raises(ValueError, match="shape"):
        plant.step(np.zeros(3))
    with pytest.raises(ValueError, match="z must be"):
        plant.set_state([0, 0, -1.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)
    with pytest.raises(ValueError, match="finite"):
        plant.set_state([0, 0, 1.0], [np.nan, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)
    with pytest.raises(ValueError, match="dt_s"):
        Plant(vehicle_real, env_real, 0.0, seed=1)
    with pytest.raises(ValueError, match="g ="):
        Plant(vehicle_real, dataclasses.replace(env_real, gravity_m_s2=9.81), DT, seed=1)
    with pytest.raises(ValueError, match="z must be 0"):
        plant.reset(position_L=(0.0, 0.0, 1.0))
    plant.step(np.array([np.nan, -3.0, 100.0, 5.0]))  # saturated, not a crash
    assert np.all(np.isfinite(plant.state))
    np.testing.assert_array_equal(plant.truth().rotor_speed[[0, 1]], 0.0)  # NaN and negative -> 0 V
    assert plant.truth().rotor_speed[2] > plant.truth().rotor_speed[3] > 0  # 100 V clipped to V_max


def test_truth_is_built_once_per_step(vehicle_real, env_real):
    plant = Plant(vehicle_real, env_real, DT, seed=1)
    first = plant.truth()
    assert plant.truth() is first
    plant.step(np.full(4, 1.0))
    second = plant.truth()
    assert second is not first and second.stamp_ns == first.stamp_ns + plant.dt_ns
    assert first.rotor_speed[0] == 0.0  # the old sample was not overwritten


# --- configuration -----------------------------------------------------------------------------------

def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["motor"].update(kv=900), "motor: unknown key 'kv'"),
    (lambda d: d.update(mass_kg=float("nan")), "mass_kg: must be a finite number"),
    (lambda d: d.update(mass_kg=-1.49), "mass_kg: must be > 0"),
    (lambda d: d.update(spin_sign=[1, 1, -1, 1]), "spin_sign"),
    (lambda d: d["propeller"].pop("thrust_coefficient"), "thrust_coefficient: missing"),
    (lambda d: d["motor"].update(supply_voltage_V=3.0), "hover needs"),
])
def test_vehicle_config_errors_are_one_line(tmp_path, env_real, edit, match):
    data = yaml.safe_load((REPO / "config" / "vehicle.yaml").read_text())
    edit(data)
    with pytest.raises(ConfigError, match=match) as exc:
        load_vehicle(_write(tmp_path, "vehicle.yaml", data), environment=env_real)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(gravity=9.8), "unknown key 'gravity'"),
    (lambda d: d.update(air_density_kg_m3=float("nan")), "air_density_kg_m3: must be a finite"),
    (lambda d: d["wind"]["gusts"][0].update(duration_s=-1.0), r"gusts\[0\].duration_s: must be > 0"),
])
def test_environment_config_errors_are_one_line(tmp_path, edit, match):
    data = yaml.safe_load((REPO / "config" / "environment.yaml").read_text())
    edit(data)
    with pytest.raises(ConfigError, match=match) as exc:
        load_environment(_write(tmp_path, "environment.yaml", data))
    assert "\n" not in str(exc.value)
