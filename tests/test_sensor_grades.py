"""Sensor grades (config/sensor_grades.yaml): loading, the gnss receiver's statistics, flights, campaigns.

Tests that start processes (the CLI, a Dask cluster) are marked slow. Nothing here asserts on wall time.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from borea_sim.campaign.table import read_table
from borea_sim.config import ConfigError, config_dir
from borea_sim.sensors.gps import CEP_PER_SIGMA, GpsErrorProcess
from borea_sim.sensors.grades import SENSOR_GRADES, load_graded_sensors
from borea_sim.sensors.suite import load_sensors
from borea_sim.sim_config import load_sim_config

PAPER = str(config_dir() / "scenarios" / "paper.yaml")
DEFAULT = str(config_dir() / "dispersions" / "default.yaml")


def borea(*args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("grade", SENSOR_GRADES)
def test_each_grade_loads_and_names_itself(grade):
    cfg = load_sim_config(sensor_grade=grade)
    assert cfg.sensor_grade == grade
    assert cfg.sensors.gps.rate_hz * cfg.gnc.navigation.position_measurement_period_s == pytest.approx(1.0)


def test_rtk_is_sensors_yaml_unchanged():
    assert load_graded_sensors("rtk") == load_sensors()
    assert load_sim_config().sensors == load_sensors()


def test_grades_differ_where_they_say():
    rtk, gnss, paper = (load_graded_sensors(g) for g in SENSOR_GRADES)
    assert gnss.imu == rtk.imu and gnss.ultrasound == rtk.ultrasound and gnss.magnetometer == rtk.magnetometer
    # NEO-M8N datasheet: 2.5 m CEP -> 2.5 / 1.1774 = 2.123 m per horizontal axis, 10 Hz
    assert gnss.gps.horizontal_std_m == pytest.approx(2.5 / 1.17741, rel=1e-4)
    assert gnss.gps.rate_hz == 10
    # paper: datasheet IMU noise, no offsets; the fix error of 100 s of accelerometer integration
    assert paper.imu.accel.noise_density == rtk.imu.accel.noise_density
    assert paper.imu.accel.turn_on_bias_std == 0.0 and paper.imu.gyro.turn_on_bias_std == 0.0
    assert paper.imu.gyro.bias_instability == rtk.imu.gyro.bias_instability   # DS: kept
    n = rtk.imu.accel.noise_density
    assert paper.gps.horizontal_std_m == pytest.approx(n * math.sqrt(100.0**3 / 12.0), rel=1e-3)
    assert paper.gps.vertical_std_m == pytest.approx(paper.gps.horizontal_std_m)


def test_gnss_error_statistics_match_the_datasheet_sigma():
    """Per-axis σ of the drawn ENU errors over 200 independent receivers × 20,000 fixes (2000 s each,
    6.7 correlation times; ≈1,300 correlation times in all): within 4 % of the datasheet σ, mean ≈ 0."""
    p = load_graded_sensors("gnss").gps
    errs = np.concatenate([GpsErrorProcess(p, np.random.default_rng(s)).draw(20_000) for s in range(200)])
    sigma = errs.std(axis=0)
    want = np.array([p.horizontal_std_m, p.horizontal_std_m, p.vertical_std_m])
    assert want[0] == pytest.approx(2.5 / CEP_PER_SIGMA)
    np.testing.assert_allclose(sigma, want, rtol=0.04)
    assert np.all(np.abs(errs.mean(axis=0)) < 0.08 * want)
    # the horizontal CEP50 of the draw is the datasheet's 2.5 m
    radial = np.hypot(errs[:, 0], errs[:, 1])
    assert np.median(radial) == pytest.approx(2.5, rel=0.04)


@pytest.mark.parametrize("bad", ["gold", "RTK", ""])
def test_unknown_grade_is_a_one_line_config_error(bad):
    with pytest.raises(ConfigError) as exc:
        load_sim_config(sensor_grade=bad)
    msg = str(exc.value)
    assert "\n" not in msg and "rtk, gnss, paper" in msg


def test_unknown_key_in_a_grade_is_rejected(tmp_path):
    for f in ("environment.yaml", "vehicle.yaml", "sensors.yaml", "site.yaml", "gnc.yaml"):
        (tmp_path / f).write_text((config_dir() / f).read_text())
    text = (config_dir() / "sensor_grades.yaml").read_text()
    (tmp_path / "sensor_grades.yaml").write_text(text.replace("    correlation_time_s: 300.0",
                                                              "    correlation_tme_s: 300.0"))
    with pytest.raises(ConfigError, match="unknown key 'correlation_tme_s'"):
        load_sim_config(tmp_path, sensor_grade="gnss")
    load_sim_config(tmp_path, sensor_grade="paper")  # the other grades are unaffected


@pytest.mark.slow
def test_borea_sim_writes_the_grade_and_rtk_flies(tmp_path):
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path), "--duration", "20", "-q")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["sensor_grade"] == "rtk"
    assert s["max_tilt_deg"] < 20.0 and s["final_position_m"][2] > 29.0


@pytest.mark.slow
def test_borea_sim_flies_the_gnss_grade(tmp_path):
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path), "--sensors", "gnss", "--duration", "20",
              "-q")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["sensor_grade"] == "gnss"
    # 20 s: the climb to 30 m; a standalone fix is metres off, so the bound is the GNSS error, not cm
    assert s["max_tilt_deg"] < 20.0
    assert s["final_position_m"][2] > 20.0
    rms = s["tracking_error_m"]["rms"]
    assert math.sqrt(sum(v * v for v in rms)) < 3.0 * 4.25
    # pre-flight alignment (docs/gnc.md §3 item 7): on the ground for alignment_s (3 s) after the first fix
    cols = read_table(tmp_path / "log.csv")[1]
    t = np.array([float(r["t"]) for r in cols])
    z = np.array([float(r["z"]) for r in cols])
    assert np.max(z[t < 3.0]) < 0.02 and np.max(z[t < 4.0]) > 0.05


@pytest.mark.slow
def test_the_gnss_grade_flies_the_whole_paper_mission(tmp_path):
    """Seed 2, 100 s: no flip, every checkpoint within 3 sigma of the standalone vertical fix error."""
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path), "--sensors", "gnss", "--seed", "2", "-q")
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == ""  # no numerical warnings from the bandwidth rule
    s = json.loads((tmp_path / "summary.json").read_text())
    # calm air: the reference needs 14.9 deg, the gnss grade's tilt estimate is ~3.6 deg off and feedback
    # adds to it; 20.2 deg measured (seed 2) since the demand limit is 34 deg (issue 17: the 17 deg limit
    # clipped it before). Far under the 37 deg safety limit.
    assert s["max_tilt_deg"] < 24.0
    assert len(s["targets"]) == 4
    assert all(tg["error_m"] < 3.0 * 4.25 for tg in s["targets"]), s["targets"]


@pytest.mark.slow
def test_bad_grade_on_the_command_line_is_one_line_and_exit_2(tmp_path):
    r = borea("sim", "--scenario", PAPER, "--out", str(tmp_path), "--sensors", "gold", "--duration", "1",
              "-q")
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "gold" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_campaign_flies_all_grades(tmp_path):
    r = borea("campaign", "--scenario", PAPER, "--runs", "2", "--dispersions", DEFAULT,
              "--out", str(tmp_path), "--duration", "5", "--sensors", "all", "--workers", "1",
              "--no-report", "-q")
    assert r.returncode == 0, r.stderr
    rows = read_table(Path(tmp_path) / "results.csv")[1]
    assert sorted((x["sensors"], x["run_index"]) for x in rows) == sorted(
        (g, i) for g in SENSOR_GRADES for i in (0, 1))
    assert all(x["status"] == "ok" for x in rows), [(x["sensors"], x["message"]) for x in rows]
    assert all(math.isfinite(x["track_rms_3d"]) for x in rows)


@pytest.mark.parametrize(("h_std", "v_std", "slowed"), [(0.0093, 0.0187, False), (2.123, 4.247, True)])
def test_predictor_bandwidth_follows_the_reported_fix_accuracy(h_std, v_std, slowed):
    """Rule B2 (docs/gnc.md 3.5): RTK keeps the configured gains exactly; a standalone fix is slowed until
    the steady-state velocity-error sigma (B1) meets the bound, and a Monte Carlo run of the predictor
    class on white fix noise of that sigma shows the same velocity error."""
    from borea_sim.design.bandwidth import design_for_fix
    from borea_sim.gnc_params import load_gnc
    from borea_sim.maths.pole_placement import lifted_predictor_gains
    from borea_sim.navigation.position_predictor import PositionPredictor

    gnc = load_gnc(config_dir() / "gnc.yaml")
    nav, T = gnc.navigation, gnc.timing.control_dt_s
    n = round(nav.position_measurement_period_s / T)
    bound = nav.max_velocity_error_std_m_s
    for eig, std in ((nav.horizontal_eigenvalues, h_std), (nav.vertical_eigenvalues, v_std)):
        d = design_for_fix(tuple(eig), n, T, std, bound)
        if not slowed:
            assert d.scale == 1.0 and d.gains == lifted_predictor_gains(eig, n)
            assert d.velocity_error_std_m_s < 0.2 * bound
            continue
        assert d.scale < 0.3
        assert 0.9 * bound < d.velocity_error_std_m_s <= 1.03 * bound
        # Monte Carlo: the predictor at rest fed by white fix noise of sigma `std` at the fix epochs
        rng = np.random.default_rng(7)
        p = PositionPredictor(d.gains, 16)
        p.reset(0.0)
        v = []
        for k in range(60000):
            if k % n == 0:
                p.measure(p.tick, std * rng.standard_normal())
            p.propagate(0.0)
            if k > 5000 and k % n == 0:
                v.append(p.state.v / T)
        assert abs(np.std(v) / d.velocity_error_std_m_s - 1.0) < 0.15
