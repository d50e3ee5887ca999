"""Monte Carlo campaigns: the dispersion sampler, the dispersed plant, the Dask engine, replay, bad input.

Campaign runs are short (``--duration``) and few; tests that start processes (the CLI, Dask clusters)
are marked slow. Nothing here asserts on wall-clock time.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from borea_sim.campaign.dispersions import apply_draw, load_dispersions, parse_dispersions
from borea_sim.campaign.table import read_table
from borea_sim.config import ConfigError, config_dir
from borea_sim.mission.scenario import load_scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch

PAPER = str(config_dir() / "scenarios" / "paper.yaml")
DEFAULT = str(config_dir() / "dispersions" / "default.yaml")
TIMING = ("wall_s", "real_time_factor", "cpu_s")


def borea(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


def _table(d: Path) -> list[dict]:
    return read_table(d / "results.csv")[1]


def _without_timing(rows: list[dict]) -> list[dict]:
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()
             if k not in TIMING} for r in rows]


# ------------------------------------------------------------------------------------------- sampler
SMALL = {"parameters": {
    "mass_kg": {"dist": "uniform", "low": 1.34, "high": 1.64, "source": "test"},
    "accel_bias_m_s2": {"dist": "normal", "mean": 0.0, "std": 0.2, "source": "test"},
    "thrust_coefficient_scale": {"dist": "truncnormal", "mean": 1.0, "std": 0.05, "low": 0.9, "high": 1.2,
                                 "source": "test"},
    "weak_rotor": {"dist": "randint", "low": 1, "high": 4, "source": "test"},
    "wind_speed_m_s": {"dist": "rayleigh", "scale": 4.0, "high": 13.8, "source": "test"},
}}


def test_sampler_statistics_match_the_distributions():
    disp = parse_dispersions(SMALL)
    n = 1500
    draws = [disp.sample(7, i) for i in range(n)]
    dists = {name: d for name, d, _ in disp.items}
    mass = np.array([d["mass_kg"] for d in draws])
    assert mass.min() >= 1.34 and mass.max() <= 1.64
    assert abs(mass.mean() - 1.49) < 4 * (0.3 / math.sqrt(12)) / math.sqrt(n)
    bias = np.array([[d[f"accel_bias_m_s2_{a}"] for a in "xyz"] for d in draws])
    assert np.all(np.abs(bias.mean(axis=0)) < 4 * 0.2 / math.sqrt(n))
    assert np.all(np.abs(bias.std(axis=0) - 0.2) < 0.02)
    assert abs(np.corrcoef(bias[:, 0], bias[:, 1])[0, 1]) < 0.1  # components independent
    cf = np.array([d["thrust_coefficient_scale"] for d in draws])
    assert cf.min() >= 0.9 and cf.max() <= 1.2
    assert abs(cf.mean() - dists["thrust_coefficient_scale"].mean()) < 4 * 0.05 / math.sqrt(n)
    weak = np.array([d["weak_rotor"] for d in draws])
    assert set(weak.tolist()) == {1, 2, 3, 4}
    assert all(abs(np.mean(weak == k) - 0.25) < 0.05 for k in (1, 2, 3, 4))
    wind = np.array([d["wind_speed_m_s"] for d in draws])
    assert wind.min() >= 0.0 and wind.max() <= 13.8
    assert abs(wind.mean() - dists["wind_speed_m_s"].mean()) < 4 * 2.2 / math.sqrt(n)


def test_draws_are_pure_functions_of_seed_index_and_parameter():
    disp = parse_dispersions(SMALL)
    assert disp.sample(3, 5) == disp.sample(3, 5)
    assert disp.sample(3, 5) != disp.sample(3, 6) and disp.sample(3, 5) != disp.sample(4, 5)
    fewer = parse_dispersions({"parameters": {"mass_kg": SMALL["parameters"]["mass_kg"]}})
    assert fewer.sample(3, 5)["mass_kg"] == disp.sample(3, 5)["mass_kg"]  # other entries do not shift it


def test_default_dispersions_name_a_source_for_every_range():
    disp = load_dispersions(DEFAULT)
    names = {n for n, _, _ in disp.items}
    for required in ("mass_kg", "inertia_scale", "rotor_time_constant_scale", "thrust_coefficient_scale",
                     "torque_coefficient_scale", "weak_rotor_thrust_scale", "rotor_misalignment_rad",
                     "com_offset_m", "wind_speed_m_s", "wind_from_deg", "turbulence_w20_per_wind_speed",
                     "gust_amplitude_m_s", "gust_start_s", "noise_seed", "accel_bias_m_s2", "gyro_bias_rad_s",
                     "initial_position_m", "initial_yaw_deg"):
        assert required in names
    assert all(src.strip() for _, _, src in disp.items)
    assert max(d.support()[1] for n, d, _ in disp.items if n == "wind_speed_m_s") >= 10.8  # Beaufort 6


@pytest.mark.parametrize("entry,needle", [
    ({"dist": "gaussian", "mean": 1.5, "std": 0.1, "source": "x"}, "unknown distribution 'gaussian'"),
    ({"dist": "uniform", "low": -1.0, "high": 1.6, "source": "x"}, "outside the range"),
    ({"dist": "uniform", "low": 1.6, "high": 1.4, "source": "x"}, "low must be <= high"),
    ({"dist": "uniform", "low": 1.4, "high": 1.6}, "source"),
    ({"dist": "normal", "mean": 1.5, "source": "x"}, "missing 'std'"),
])
def test_bad_dispersion_entries_are_one_line_errors(entry, needle):
    with pytest.raises(ConfigError) as exc:
        parse_dispersions({"parameters": {"mass_kg": entry}}, "d.yaml")
    assert needle in str(exc.value) and "\n" not in str(exc.value)


# ------------------------------------------------------------------------------------------- plant only
def test_drawn_values_reach_the_plant_and_never_the_gnc():
    cfg = load_sim_config()
    sc = load_scenario(PAPER)
    draw = {"mass_kg": 1.70, "thrust_coefficient_scale": 0.9, "weak_rotor": 2,
            "weak_rotor_thrust_scale": 0.85, "com_offset_m_x": 0.01, "com_offset_m_y": 0.0,
            "com_offset_m_z": 0.0, "wind_speed_m_s": 5.0, "wind_from_deg": 270.0,
            "accel_bias_m_s2_x": 0.1, "accel_bias_m_s2_y": 0.0, "accel_bias_m_s2_z": 0.0}
    plant_cfg, _, _ = apply_draw(draw, cfg, sc)
    assert plant_cfg.vehicle.mass_kg == 1.70 and cfg.vehicle.mass_kg == 1.49
    assert plant_cfg.vehicle.rotor.c_f == pytest.approx(0.9 * cfg.vehicle.rotor.c_f)
    assert plant_cfg.vehicle.rotor_thrust_scale == (1.0, 0.85, 1.0, 1.0)
    assert plant_cfg.environment.wind.mean_L_m_s == pytest.approx((5.0, 0.0, 0.0))  # from the west: east
    assert plant_cfg.sensors.imu.accel.turn_on_bias == (0.1, 0.0, 0.0)
    assert plant_cfg.gnc is cfg.gnc
    # fly 2 s: the plant is heavier (its hover needs more thrust than the GNC's model predicts) ...
    from borea_sim.stack import build_stack

    stack = build_stack(cfg)
    res = run_batch(cfg, sc, duration_s=2.0, plant_cfg=plant_cfg, stack=stack)
    assert stack.control.vehicle.mass_kg == 1.49  # ... and control still holds the nominal model
    assert res.log.column("wind_x")[-1] > 2.0  # the dispersed wind blows in the plant
    nominal = run_batch(cfg, sc, duration_s=2.0)
    assert not np.array_equal(res.log.rows(), nominal.log.rows())


# ------------------------------------------------------------------------------------------- engine
def _campaign(out: Path, *extra: str, runs: int = 3, duration: str = "6") -> subprocess.CompletedProcess:
    # 6 s: the take-off waits for the 3 s pre-flight alignment, then a few seconds of flight
    return borea("campaign", "--scenario", PAPER, "--runs", str(runs), "--dispersions", DEFAULT,
                 "--out", str(out), "--duration", duration, "--seed", "11", "-q", *extra)


@pytest.mark.slow
@pytest.mark.timeout(900)  # four CLI processes and three local clusters on a shared 2-core machine
def test_small_campaign_on_a_local_cluster_is_deterministic_replayable_and_resumable(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    r = _campaign(a, "--workers", "2")
    assert r.returncode == 0, r.stderr
    rows = _table(a)
    assert [x["run_id"] for x in rows] == ["00000", "00001", "00002"]
    assert all(x["status"] == "ok" for x in rows), [x["message"] for x in rows]
    assert all(math.isfinite(x["track_rms_3d"]) and math.isfinite(x["max_tilt_deg"]) for x in rows)
    safety = load_sim_config().gnc.control.safety_tilt_deg
    for x in rows:  # success: checkpoints (none in 6 s), no hard touchdown or ground strike, tilt limit
        assert x["success"] == float(x["ground_strike"] == 0 and x["hard_touchdowns"] == 0
                                     and x["max_tilt_deg"] <= safety)
    assert len(list((a / "runs").glob("*.json"))) == 3
    assert (a / "report.md").exists()
    # same seed, one worker: the same table (timing aside)
    r = _campaign(b, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert _without_timing(_table(b)) == _without_timing(rows)
    # replay one row: the same numbers, and its log and figures
    r = borea("sim", "--replay", str(a / "runs" / "00001.json"), "-q")
    assert r.returncode == 0, r.stderr + r.stdout
    rd = a / "runs" / "00001"
    assert (rd / "log.csv").exists() and (rd / "fig5_positions.png").exists()
    summary = json.loads((a / "runs" / "00001" / "summary.json").read_text())
    assert summary["row"]["track_rms_3d"] == rows[1]["track_rms_3d"]
    # a lost row (an interrupted campaign) is completed by --resume, and only it is flown
    text = (a / "results.csv").read_text().splitlines(keepends=True)
    (a / "results.csv").write_text("".join(text[:-1]) + text[-1][:20])  # last row torn mid-write
    r = _campaign(a, "--workers", "1")
    assert r.returncode == 2 and "--resume" in r.stderr
    r = _campaign(a, "--workers", "1", "--resume")
    assert r.returncode == 0, r.stderr
    assert "2 already done, 1 ran" in r.stdout
    assert _without_timing(_table(a)) == _without_timing(rows)


def _wait_for(pred, timeout: float, what: str) -> None:
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.2)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_campaign_on_a_dask_cluster_survives_a_killed_worker(tmp_path):
    sched_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen] = []
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
                                       "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)],
                                      stdout=log, stderr=subprocess.STDOUT))
        _wait_for(sched_file.exists, 120, "the scheduler file")
        _wait_for(lambda: "address" in sched_file.read_text(), 30, "the scheduler address")
        address = json.loads(sched_file.read_text())["address"]
        worker_cmd = [sys.executable, "-m", "dask", "worker", "--scheduler-file", str(sched_file),
                      "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"]
        workers = [subprocess.Popen(worker_cmd, stdout=log, stderr=subprocess.STDOUT) for _ in range(2)]
        procs.extend(workers)
        out = tmp_path / "c"
        camp = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "campaign", "--scenario", PAPER,
                                 "--runs", "6", "--dispersions", DEFAULT, "--out", str(out),
                                 "--duration", "4", "--seed", "5", "--scheduler", address,
                                 "--no-report", "-q"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(camp)
        table = out / "results.csv"
        _wait_for(lambda: table.exists() and len(table.read_text().splitlines()) >= 2, 400, "a first row")
        assert camp.poll() is None, "the campaign finished before a worker could be killed"
        os.kill(workers[0].pid, signal.SIGKILL)
        _, stderr = camp.communicate(timeout=500)
        assert camp.returncode == 0, stderr
        rows = _table(out)
        assert sorted(r["run_id"] for r in rows) == [f"{i:05d}" for i in range(6)]
        assert all(r["status"] == "ok" for r in rows), [r["message"] for r in rows]
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=30)
        log.close()


@pytest.mark.slow
@pytest.mark.parametrize("case", ["unknown_distribution", "negative_mass", "malformed", "unreachable"])
def test_bad_campaign_input_is_one_line_and_exit_2(tmp_path, case):
    disp = tmp_path / "d.yaml"
    extra: list[str] = []
    if case == "unknown_distribution":
        disp.write_text("parameters:\n  mass_kg: {dist: lognormal, mu: 0, source: x}\n")
        needle = "unknown distribution 'lognormal'"
    elif case == "negative_mass":
        disp.write_text("parameters:\n  mass_kg: {dist: uniform, low: -0.5, high: 1.6, source: x}\n")
        needle = "vehicle mass"
    elif case == "malformed":
        disp.write_text("parameters:\n  mass_kg: {dist: uniform, low: [1\n")
        needle = "malformed YAML"
    else:
        disp = Path(DEFAULT)
        extra = ["--scheduler", "tcp://127.0.0.1:9"]
        needle = "cannot reach the Dask scheduler"
    r = borea("campaign", "--scenario", PAPER, "--runs", "2", "--dispersions", str(disp), "--out",
              str(tmp_path / "o"), "--duration", "1", "-q", *extra, timeout=120)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr


# ------------------------------------------------------------------------------------------- start-up
def test_compiled_first_order_filter_equals_scipy_lfilter_bit_for_bit():
    from scipy.signal import lfilter

    from borea_sim.maths.stochastic import (
        GM_ADEV_PEAK_RATIO,
        GM_ADEV_PEAK_TAU_RATIO,
        _gm_peak,
        first_order_filter,
    )

    rng = np.random.default_rng(3)
    x = rng.standard_normal((4096, 3))
    z = rng.standard_normal(3)
    for b0, a1 in ((1.0, -0.9999), (0.37, -0.5), (2e-3, -0.999975)):
        ref, _ = lfilter([b0], [1.0, a1], x, axis=0, zi=z[None, :])
        assert np.array_equal(first_order_filter(x, b0, a1, z), ref)
    # the written-out constants: the peak to the last bits, its abscissa to the optimiser's tolerance (the
    # ADEV curve is flat there: scipy 1.17's bounded search ends 6e-8 from the older release's)
    peak, tau = _gm_peak()
    assert peak == pytest.approx(GM_ADEV_PEAK_RATIO, rel=1e-12)
    assert tau == pytest.approx(GM_ADEV_PEAK_TAU_RATIO, rel=1e-6)


def test_turbulence_follows_the_drawn_wind_and_one_intensity_only():
    cfg = load_sim_config()
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, _, _ = apply_draw({"wind_speed_m_s": 10.0, "turbulence_w20_per_wind_speed": 0.75}, cfg, sc)
    assert plant_cfg.environment.wind.turbulence.w20_m_s == pytest.approx(7.5)
    calm, _, _ = apply_draw({"wind_speed_m_s": 0.0, "turbulence_w20_per_wind_speed": 0.75}, cfg, sc)
    assert calm.environment.wind.turbulence.w20_m_s == 0.0  # calm air is not turbulent
    both = {"parameters": {
        "turbulence_w20_m_s": {"dist": "constant", "value": 5.0, "source": "x"},
        "turbulence_w20_per_wind_speed": {"dist": "constant", "value": 0.75, "source": "x"}}}
    with pytest.raises(ConfigError, match="keep one"):
        parse_dispersions(both)


def test_envelope_classification_against_the_hover_limit():
    from dataclasses import replace

    from borea_sim.campaign.wind_exposure import envelope_wind_limit, worst_wind
    from borea_sim.plant.wind import dryden_low_altitude

    cfg = load_sim_config()
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    w_h = envelope_wind_limit(cfg)
    # the GNC's own figure: hover at W_h needs exactly the tilt demand limit, with the nominal drag model
    # (first order, W4: g tan(tilt) = k_h W + rho C_dA W^2 / 2m, agrees within the rotor-tilt terms)
    from borea_sim.design.wind_envelope import equilibrium_tilt, first_order_hover_wind_limit

    tilt = math.radians(cfg.gnc.control.max_tilt_deg)
    env = cfg.environment
    assert equilibrium_tilt((-w_h, 0.0, 0.0), (0.0, 0.0, 0.0), cfg.vehicle, env.gravity_m_s2,
                            env.air_density_kg_m3) == pytest.approx(tilt, abs=1e-4)
    assert w_h == pytest.approx(first_order_hover_wind_limit(tilt, cfg.vehicle, env.gravity_m_s2,
                                                             env.air_density_kg_m3), rel=0.1)
    assert 14.5 < w_h < 15.1  # docs/gnc.md §8: 14.79 m/s at the 34° demand limit (A4; 7.61 at the former 17°)
    still = replace(cfg.environment, wind=replace(cfg.environment.wind, enabled=False))
    assert worst_wind(still) == 0.0
    plant_cfg, _, _ = apply_draw({"wind_speed_m_s": 4.0, "wind_from_deg": 90.0,
                                  "turbulence_w20_per_wind_speed": 0.75, "gust_amplitude_m_s": 1.0}, cfg, sc)
    sigma_u = dryden_low_altitude(30.0, 3.0)[0][0]
    assert worst_wind(plant_cfg.environment) == pytest.approx(4.0 + 3 * sigma_u + 1.0)


def test_report_gives_success_inside_and_outside_the_envelope_separately():
    from borea_sim.campaign.report import envelope_lines

    def row(inside, success, flipped=0.0, reported=0.0):
        return {"status": "ok", "inside_envelope": inside, "success": success, "flipped": flipped,
                "envelope_reported": reported, "track_rms_3d": 0.1, "target_err_max": 0.2}

    rows = [row(1.0, 1.0), row(1.0, 1.0), row(1.0, 0.0), row(0.0, 0.0, reported=2.0),
            row(0.0, 0.0, flipped=1.0, reported=1.0)]
    table = [ln for ln in envelope_lines({("emc", "rtk"): rows}) if ln.startswith("| emc")]
    cells = [c.strip() for c in table[0].strip("|").split("|")]
    assert cells[2] == "3" and cells[3].startswith("66.7 %")  # inside: 2 of 3
    assert cells[6:] == ["2", "0.0 %", "1", "1 / 1"]  # outside: 2 runs, none succeeded, 1 flip, reported
