"""The paper mission flown in the batch simulator, with thresholds (issue 2 acceptance figures)."""

from __future__ import annotations

import numpy as np
import pytest

from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import mission_metrics
from borea_sim.mission.scenario import load_scenario
from borea_sim.simulation import run_batch

SCENARIO = load_scenario(config_dir() / "scenarios" / "paper.yaml")


def _fly(cfg, ideal):
    r = run_batch(cfg, SCENARIO, ideal_sensors=ideal)
    cols = {n: r.log.column(n) for n in COLUMNS}
    return cols, mission_metrics(cols, SCENARIO)


@pytest.mark.slow
def test_ideal_sensors_tracking(cfg):
    cols, m = _fly(cfg, True)
    rms, mx = m["tracking_error_m"]["rms"], m["tracking_error_m"]["max"]
    assert max(rms) < 0.05, rms
    assert max(mx) < 0.25, mx   # the 17 deg demand limit clips manoeuvres (0.154 m at 20)
    assert m["all_targets_reached"]
    assert np.all(cols["z"] >= 0.0)  # never below the ground
    assert m["max_tilt_deg"] < 20.0


# Regression guard (issue 9 §7): the figures reported for the datasheet (`rtk`) sensors, with the margin the
# seed spread justifies. Measured with the 17 deg tilt demand limit (docs/gnc.md §8 W10) and the 4-6 rad/s
# attitude predictor (§5.1), EMC, rtk, paper mission, seeds 1-8 (per seed): RMS x 0.051-0.083 (mean 0.061,
# sd 0.010), y 0.028-0.050, z 0.016-0.032 m; 3-D RMS 0.064-0.091 m (mean 0.077, sd 0.009); worst target
# error 0.059-0.135 m; max tilt 13-16 deg. (With the 20 deg demand of before: x 0.049-0.066, 3-D
# 0.065-0.086 m, mean 0.074, sd 0.006; clipped manoeuvres lag the reference, seed 7 most: x 0.083 m.)
# Per seed: axis RMS < 0.10 m (x: mean + 3.9 sd), targets < 0.2 m (max 0.135 m). Over the four seeds flown
# here (1, 2, 3, 7) the MEAN 3-D RMS < 0.093 m (8-seed mean + 3.5 sd of a 4-seed mean; these four: 0.082)
# and the mean z RMS < 0.030 m (these four: 0.0216). With every datasheet noise and offset doubled (IMU
# noise densities, bias terms, turn-on offsets, GNSS CEP and white noise, ultrasound and magnetometer
# noise) the four seeds give a mean 3-D RMS of 0.187 m, a mean z RMS of 0.032 m and an axis RMS of up
# to 0.38 m (seed 3): the guard fails (measured on branch margin9 after merging main).
GUARD_SEEDS = (1, 2, 3, 7)
MAX_AXIS_RMS_M = 0.10
MAX_TARGET_ERROR_M = 0.2
MAX_MEAN_RMS_3D_M = 0.093
MAX_MEAN_RMS_Z_M = 0.030


@pytest.fixture(scope="module")
def datasheet_flights(cfg):
    """Metrics of the paper mission with the datasheet sensors for each guard seed (flown once)."""
    out = {}
    for seed in GUARD_SEEDS:
        r = run_batch(cfg, SCENARIO, seed=seed)
        out[seed] = mission_metrics({n: r.log.column(n) for n in COLUMNS}, SCENARIO)
    return out


@pytest.mark.slow
def test_datasheet_sensors_reach_every_target(datasheet_flights):
    m = datasheet_flights[1]
    assert [round(t["t_s"], 2) for t in m["targets"]] == [29.5, 54.5, 74.5, 99.5]
    for t in m["targets"]:
        assert t["error_m"] < MAX_TARGET_ERROR_M, t
    assert max(m["tracking_error_m"]["rms"]) < MAX_AXIS_RMS_M, m["tracking_error_m"]["rms"]
    # the paper's claim: true tracking error of the same order as the model error
    ratio = m["tracking_to_model_error_ratio"]["horizontal"]
    assert 0.1 < ratio < 10.0, ratio


@pytest.mark.slow
def test_datasheet_tracking_over_seeds_is_within_the_reported_figures(datasheet_flights):
    rms = np.array([datasheet_flights[s]["tracking_error_m"]["rms"] for s in GUARD_SEEDS])
    mean_3d = float(np.mean(np.linalg.norm(rms, axis=1)))
    mean_z = float(np.mean(rms[:, 2]))
    assert mean_3d < MAX_MEAN_RMS_3D_M, (mean_3d, rms.tolist())
    assert mean_z < MAX_MEAN_RMS_Z_M, (mean_z, rms.tolist())


@pytest.mark.slow
def test_same_seed_same_flight_different_seed_different_noise(cfg):
    a = run_batch(cfg, SCENARIO, duration_s=5.0).log.rows()
    b = run_batch(cfg, SCENARIO, duration_s=5.0).log.rows()
    c = run_batch(cfg, SCENARIO, duration_s=5.0, seed=7).log.rows()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.slow
@pytest.mark.parametrize("seed", GUARD_SEEDS[1:])
def test_other_seeds_reach_every_target(datasheet_flights, seed):
    """Regression: seed 2 once diverged (attitude-filter gate closed on its own tilt error)."""
    m = datasheet_flights[seed]
    assert m["all_targets_reached"], m["targets"]
    assert max(m["tracking_error_m"]["rms"]) < MAX_AXIS_RMS_M, m["tracking_error_m"]["rms"]
    assert max(t["error_m"] for t in m["targets"]) < MAX_TARGET_ERROR_M, m["targets"]
