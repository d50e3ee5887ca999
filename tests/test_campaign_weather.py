"""Issue 17 item 6/8: a campaign that sees crashes (touchdown speeds from the truth), disperses the drag
model, motor gain, battery and GNSS error in the plant only, and flies the wind grid.

Touchdowns are checked against the plant's own physics (a drop from rest: energy), the battery sag
against the power balance of its circuit, the grid against the file it reads. No wall-clock asserts.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from borea_sim.campaign.dispersions import apply_draw, load_dispersions, parse_dispersions
from borea_sim.config import ConfigError, config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import load_criteria, mission_metrics, touchdowns
from borea_sim.mission.scenario import Scenario, load_scenario
from borea_sim.plant.dynamics import P, Plant
from borea_sim.stack import build_plant, build_stack

REPO = Path(__file__).resolve().parent.parent
PAPER = config_dir() / "scenarios" / "paper.yaml"
G = 9.80665


def _fly_plant(plant: Plant, volts: np.ndarray, seconds: float) -> dict[str, np.ndarray]:
    """Log columns of the plant's truth every 20 ms (the flight log's rate), the rest of COLUMNS zero."""
    rows = []
    for _ in range(int(round(seconds / 0.02))):
        tr = plant.truth()
        rows.append((tr.stamp_ns * 1e-9, *tr.position_L, *tr.velocity_L, *tr.quat_LB, float(tr.on_ground)))
        for _ in range(4):
            plant.step(volts)
    a = np.array(rows)
    cols = {c: np.zeros(len(a)) for c in COLUMNS}
    for k, c in enumerate(("t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "on_ground")):
        cols[c] = a[:, k]
    cols["phase_v"] = np.ones(len(a))
    return cols


def _calm(cfg):
    env = dataclasses.replace(cfg.environment, wind=dataclasses.replace(cfg.environment.wind, enabled=False))
    return env


def test_a_free_fall_is_seen_at_its_impact_speed_and_fails_the_criterion(cfg):
    plant = Plant(cfg.vehicle, _calm(cfg), 0.005, seed=1)
    h = 3.0
    plant.set_state([0, 0, h], [2.5, 0, 0], [1, 0, 0, 0], [0, 0, 0], [0] * 4)  # rotors stopped
    cols = _fly_plant(plant, np.zeros(4), 1.5)
    crit = load_criteria()
    (td,) = touchdowns(cols, crit)
    # energy: sqrt(2 g h) = 7.67 m/s without drag; the body drag of the stopped rotors takes a little
    assert 7.2 < td.vertical_speed_m_s <= math.sqrt(2 * G * h) + 1e-6
    assert td.free_fall and td.drop_m == pytest.approx(h, abs=0.05)
    assert td.ground_speed_m_s > 2.0  # it was also moving at 2.5 m/s
    m = mission_metrics(cols, Scenario("drop", "", 1.5, 1), crit)
    assert m["touchdowns"]["hard"] == 1 and m["touchdowns"]["free_falls"] == 1
    assert m["success"] is False
    # the campaign row says the same (no checkpoint was missed: only the touchdown fails it)
    from borea_sim.campaign.run import _metrics

    result = SimpleNamespace(log=SimpleNamespace(column=lambda n: cols[n]), envelope_status=0)
    row = _metrics(result, Scenario("drop", "", 1.5, 1), cfg, cfg.environment)
    assert row["checkpoints_reached"] == 1 and row["success"] == 0
    assert row["touchdown_vz_max_m_s"] == pytest.approx(td.vertical_speed_m_s)
    assert row["hard_touchdowns"] == 1 and row["free_falls"] == 1


def test_a_gentle_touchdown_passes_and_a_take_off_is_not_a_touchdown(cfg):
    plant = Plant(cfg.vehicle, _calm(cfg), 0.005, seed=1)
    w = cfg.vehicle.hover_speed_rad_s
    plant.set_state([0, 0, 0.2], [0.5, 0, -0.5], [1, 0, 0, 0], [0, 0, 0], [w] * 4)
    cols = _fly_plant(plant, np.full(4, cfg.vehicle.hover_voltage_V * 0.97), 1.5)
    (td,) = touchdowns(cols, load_criteria())
    assert 0.4 < td.vertical_speed_m_s < 1.0 and td.ground_speed_m_s < 1.0 and not td.free_fall
    assert mission_metrics(cols, Scenario("land", "", 1.5, 1))["success"] is True
    # a take-off from the ground (contact -> airborne) is no touchdown
    plant.reset()
    cols = _fly_plant(plant, np.full(4, cfg.vehicle.hover_voltage_V * 1.1), 1.0)
    assert cols["z"][-1] > 0.1 and touchdowns(cols, load_criteria()) == []


def test_drag_motor_battery_and_gnss_dispersions_reach_the_plant_but_not_the_gnc(cfg):
    sc = load_scenario(PAPER)
    draw = {"rotor_drag_rate_scale": 1.4, "parasitic_drag_area_scale": 0.5, "motor_gain_scale": 0.95,
            "battery_open_circuit_V": 12.3, "battery_internal_resistance_ohm": 0.08,
            "gnss_accuracy_scale": 2.0, "gnss_correlation_time_scale": 0.5}
    plant_cfg, _, _ = apply_draw(draw, cfg, sc)
    v, v0 = plant_cfg.vehicle, cfg.vehicle
    assert v.rotor.drag_coeff == pytest.approx(1.4 * v0.rotor.drag_coeff)
    assert v.parasitic_drag_area_m2 == pytest.approx(tuple(0.5 * a for a in v0.parasitic_drag_area_m2))
    assert v.rotor.b_rad_per_s_per_V == pytest.approx(0.95 * v0.rotor.b_rad_per_s_per_V)
    assert v.rotor.v_max_V == 12.3 and v.battery_resistance_ohm == 0.08
    assert v.rotor.omega_max_rad_s == pytest.approx(v.rotor.b_rad_per_s_per_V * 12.3)
    gps, gps0 = plant_cfg.sensors.gps, cfg.sensors.gps
    assert gps.horizontal_std_m == pytest.approx(2.0 * gps0.horizontal_std_m)
    assert gps.correlation_time_s == pytest.approx(0.5 * gps0.correlation_time_s)
    # the plant integrates the dispersed model ...
    p = build_plant(plant_cfg, sc, 1)._p
    assert p[P.c_w] == v.rotor.drag_coeff and p[P.CdA] == v.parasitic_drag_area_m2[0]
    assert p[P.b] == v.rotor.b_rad_per_s_per_V and p[P.v_max] == 12.3 and p[P.battery_R] == 0.08
    # ... and the GNC keeps the nominal one: control, guidance's envelope and navigation's fix model
    assert plant_cfg.gnc is cfg.gnc and cfg.vehicle.battery_resistance_ohm == 0.0
    stack = build_stack(cfg)
    assert stack.control.vehicle.rotor.drag_coeff == v0.rotor.drag_coeff
    assert stack.control.vehicle.parasitic_drag_area_m2 == v0.parasitic_drag_area_m2
    assert stack.control.vehicle.rotor.b_rad_per_s_per_V == v0.rotor.b_rad_per_s_per_V
    assert cfg.sensors.gps.horizontal_std_m == gps0.horizontal_std_m


def test_battery_sag_obeys_the_circuit_and_the_ideal_supply_is_unchanged(cfg):
    from borea_sim.plant.battery import bus_voltage
    from borea_sim.plant.rotor import motor_constant

    veh = cfg.vehicle
    w = veh.hover_speed_rad_s
    r_int, v_oc = 0.1, veh.rotor.v_max_V
    k_e = motor_constant(980.0)  # config/vehicle.yaml motor.kv_rpm_per_V
    assert veh.motor_k_e == pytest.approx(k_e)
    v_bus = bus_voltage(v_oc, r_int, w, w, w, w, veh.rotor.c_m, k_e, veh.motor_resistance_ohm,
                        veh.motor_no_load_current_A)
    # power balance of the circuit: what the pack delivers = what the motors draw (shaft + copper)
    i_motor = veh.rotor.c_m * w * w / k_e + veh.motor_no_load_current_A
    p_motors = 4 * (k_e * w + veh.motor_resistance_ohm * i_motor) * i_motor
    assert v_bus * (v_oc - v_bus) / r_int == pytest.approx(p_motors, rel=1e-9)
    assert 0.8 * v_oc < v_bus < v_oc  # hover at ~10 A sags a 0.1 ohm pack by about a volt
    # in flight: the same command spins the rotors slower on the sagging bus, by the bus ratio
    sagging = dataclasses.replace(veh, battery_resistance_ohm=r_int)
    volts = np.full(4, veh.hover_voltage_V)
    speeds = []
    for v in (veh, sagging):
        plant = Plant(v, _calm(cfg), 0.005, seed=1)
        plant.set_state([0, 0, 50.0], [0, 0, 0], [1, 0, 0, 0], [0, 0, 0], [w] * 4)
        for _ in range(200):
            plant.step(volts)
        speeds.append(plant.truth().rotor_speed[0])
    ratio = speeds[1] / speeds[0]
    w1 = speeds[1]
    expected = bus_voltage(v_oc, r_int, w1, w1, w1, w1, veh.rotor.c_m, k_e, veh.motor_resistance_ohm,
                           veh.motor_no_load_current_A) / v_oc
    assert ratio == pytest.approx(expected, abs=2e-3) and ratio < 0.97
    # R = 0 is the ideal supply of eq. (6): a zero-resistance draw flies bit for bit the nominal plant
    same, _, _ = apply_draw({"battery_internal_resistance_ohm": 0.0}, cfg, load_scenario(PAPER))
    a, b = Plant(veh, cfg.environment, 0.005, 3), Plant(same.vehicle, cfg.environment, 0.005, 3)
    for p in (a, b):
        for _ in range(400):
            p.step(volts * 1.05)
    assert np.array_equal(a.state, b.state)


_SAG = textwrap.dedent("""
    import dataclasses, numpy as np
    from borea_sim.sim_config import load_sim_config
    from borea_sim.plant.dynamics import Plant
    cfg = load_sim_config()
    veh = dataclasses.replace(cfg.vehicle, battery_resistance_ohm=0.08)
    plant = Plant(veh, cfg.environment, 0.005, seed=2)
    rows = []
    for k in range(400):
        plant.step(veh.hover_voltage_V * (1.25 + 0.05 * np.sin(0.05 * k + np.arange(4))))
        rows.append(plant.state)
    states = np.array(rows)
""")


@pytest.mark.slow
def test_battery_sag_is_the_same_in_jit_and_plain_python(tmp_path):
    ns: dict = {}
    exec(_SAG, ns)
    out = tmp_path / "nojit.npy"
    code = _SAG + (f"\nimport borea_sim._compiled.jit as j\nassert not j.JIT_ENABLED\n"
                   f"np.save({str(out)!r}, states)\n")
    subprocess.run([sys.executable, "-c", code], check=True, env=dict(os.environ, BOREA_NO_JIT="1"),
                   cwd=REPO, timeout=300)
    assert ns["states"][-1, 2] > 0.1  # it flew
    np.testing.assert_allclose(ns["states"], np.load(out), rtol=0, atol=1e-12)


def test_the_wind_grid_is_full_factorial_and_checked():
    grid = load_dispersions(config_dir() / "dispersions" / "wind_grid.yaml")
    names = [n for n, _ in grid.grid]
    assert names == ["wind_speed_m_s", "wind_from_deg", "noise_seed"]
    speeds, headings, seeds = (v for _, v in grid.grid)
    assert max(speeds) == 15.0 and len(headings) == 8 and grid.grid_size == len(speeds) * 8 * len(seeds)
    points = {tuple(grid.sample(0, i)[n] for n in names) for i in range(grid.grid_size)}
    assert len(points) == grid.grid_size  # every point once
    assert grid.sample(0, 1) == {"wind_speed_m_s": 0.0, "wind_from_deg": 0.0, "noise_seed": seeds[1]}
    assert isinstance(grid.sample(0, 0)["noise_seed"], int)
    bad = {"grid": {"wind_speed_m_s": [5.0, 60.0]}}
    with pytest.raises(ConfigError, match=r"grid\.wind_speed_m_s: 60 is outside"):
        parse_dispersions(bad)
    with pytest.raises(ConfigError, match="keep one"):
        parse_dispersions({"grid": {"noise_seed": [1]},
                           "parameters": {"noise_seed": {"dist": "constant", "value": 1, "source": "x"}}})
    from borea_sim.campaign.engine import plan_campaign

    plan = plan_campaign(scenario=PAPER, dispersions=config_dir() / "dispersions" / "wind_grid.yaml",
                         runs=None, out_dir="/nonexistent", controllers=["emc"], grades=["rtk", "gnss"],
                         seed=0)
    assert len(plan.specs) == 2 * grid.grid_size
    with pytest.raises(ConfigError, match="--runs is required"):
        plan_campaign(scenario=PAPER, dispersions=config_dir() / "dispersions" / "default.yaml", runs=None,
                      out_dir="/nonexistent", controllers=["emc"], grades=["rtk"], seed=0)


def test_default_dispersions_disperse_the_drag_battery_and_winds_to_15_m_s():
    disp = load_dispersions(config_dir() / "dispersions" / "default.yaml")
    by = {n: d for n, d, _ in disp.items}
    for name in ("rotor_drag_rate_scale", "parasitic_drag_area_scale", "motor_gain_scale",
                 "battery_open_circuit_V", "battery_internal_resistance_ohm", "gnss_accuracy_scale"):
        assert name in by, name
    assert by["wind_speed_m_s"].support()[1] == 15.0 and by["wind_from_deg"].support() == (0.0, 360.0)
    import argparse

    from borea_ros.campaign_cmd import _inputs

    args = argparse.Namespace(config=None, preset=None, scenario=str(PAPER), dispersions=None, sensors=None)
    assert _inputs(args) == (str(PAPER), str(config_dir() / "dispersions" / "default.yaml"), ["rtk"])
    args = argparse.Namespace(config=None, preset="wind", scenario=None, dispersions=None, sensors=None)
    assert _inputs(args)[1:] == (str(config_dir() / "dispersions" / "wind_grid.yaml"), ["rtk", "gnss"])


def _row(c, g, wind, success, vz=math.nan, vh=math.nan, hard=0, reached=1.0):
    return {"run_id": f"{c}{g}{wind}{success}{vz}", "run_index": 0, "controller": c, "sensors": g,
            "status": "ok", "message": "", "wind_speed_m_s": wind, "success": float(success),
            "checkpoints_reached": reached, "target_err_max": 0.2, "track_rms_3d": 0.1, "track_max_3d": 0.3,
            "max_tilt_deg": 15.0, "tilt_err_p50_deg": 1.0, "tilt_err_p99_deg": 2.0,
            "touchdown_vz_max_m_s": vz, "touchdown_vh_max_m_s": vh, "hard_touchdowns": hard,
            "free_falls": hard,
            "ground_strike": 0, "flipped": 0, "wind_envelope_m_s": 7.6, "inside_envelope": float(wind < 7.6),
            "envelope_reported": 0, "ratio_h": 1.0}


def test_report_shows_touchdowns_against_the_wind_in_a_table_and_a_figure(tmp_path):
    import json

    from borea_sim.campaign.report import wind_cells, write_report
    from borea_sim.campaign.run import ID_COLUMNS, TIMING_COLUMNS, metric_columns
    from borea_sim.campaign.table import write_table

    rows = [_row("emc", "rtk", 0.0, 1), _row("emc", "rtk", 0.0, 1),
            _row("emc", "rtk", 10.0, 1, vz=0.4, vh=0.5), _row("emc", "rtk", 10.0, 0, vz=6.1, vh=3.0, hard=1),
            _row("emc", "gnss", 10.0, 0, vz=7.0, vh=0.2, hard=1, reached=0.0)]
    rows[2]["checkpoints_within_fix_accuracy"] = 1.0  # the gnss criterion (3 σ of the reported fix), one run
    cells = {(e["sensors"], e["wind_m_s"]): e for e in wind_cells(rows, ["emc"], ["rtk", "gnss"])}
    assert cells[("rtk", "10")]["success"] == 1 and cells[("rtk", "10")]["runs"] == 2
    assert cells[("rtk", "10")]["touchdown_vz_max_m_s"] == 6.1
    assert cells[("rtk", "10")]["hard_touchdowns"] == 1
    assert cells[("rtk", "0")]["success"] == 2 and math.isnan(cells[("rtk", "0")]["touchdown_vz_max_m_s"])
    assert cells[("gnss", "10")]["checkpoints"] == 0
    assert cells[("rtk", "10")]["within_fix_accuracy"] == 1
    assert cells[("gnss", "10")]["within_fix_accuracy"] == 0
    columns = [*ID_COLUMNS, "wind_speed_m_s", *metric_columns(4), *TIMING_COLUMNS]
    write_table(tmp_path / "results.csv", columns, rows)
    (tmp_path / "campaign.json").write_text(json.dumps(
        {"seed": 0, "runs": 5, "controllers": ["emc"], "sensors": ["rtk", "gnss"], "scenario": "paper.yaml",
         "dispersions": "wind_grid.yaml", "duration_s": None, "config_dir": None}))
    text = write_report(tmp_path).read_text()
    assert "![wind_completion_touchdown.png](wind_completion_touchdown.png)" in text
    assert (tmp_path / "wind_completion_touchdown.png").stat().st_size > 10_000
    assert "W_h = 7.60 m/s" in text  # the computed figure of the rows, not a literal of the report
    assert "| emc | rtk | 10 | 2 | 2/2 | 2/2 | 1/2 | 1/2 |" in text  # ≤ 1 m, ≤ 0.5 m, ≤ 3 σ fix, success


def test_a_bounce_the_rotors_lift_off_from_within_a_log_row_is_a_touchdown(cfg):
    plant = Plant(cfg.vehicle, _calm(cfg), 0.005, seed=1)
    w = cfg.vehicle.rotor.omega_max_rad_s
    plant.set_state([0, 0, 0.15], [0, 0, -4.0], [1, 0, 0, 0], [0, 0, 0], [w] * 4)  # full thrust, too late
    cols = _fly_plant(plant, np.full(4, cfg.vehicle.rotor.v_max_V), 0.6)
    assert not np.any(cols["on_ground"] > 0.5) and cols["z"][-1] > 0.1  # never landed, climbed away
    (td,) = touchdowns(cols, load_criteria())
    assert 3.0 < td.vertical_speed_m_s < 4.0 and not td.within(load_criteria())
