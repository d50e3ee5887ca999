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
    assert max(mx) < 0.2, mx
    assert m["all_targets_reached"]
    assert np.all(cols["z"] >= 0.0)  # never below the ground
    assert m["max_tilt_deg"] < 20.0


@pytest.mark.slow
def test_datasheet_sensors_reach_every_target(cfg):
    _, m = _fly(cfg, False)
    assert [round(t["t_s"], 2) for t in m["targets"]] == [29.5, 54.5, 74.5, 99.5]
    for t in m["targets"]:
        assert t["error_m"] < 1.0, t
    # the paper's claim: true tracking error of the same order as the model error
    ratio = m["tracking_to_model_error_ratio"]["horizontal"]
    assert 0.1 < ratio < 10.0, ratio


@pytest.mark.slow
def test_same_seed_same_flight_different_seed_different_noise(cfg):
    a = run_batch(cfg, SCENARIO, duration_s=5.0).log.rows()
    b = run_batch(cfg, SCENARIO, duration_s=5.0).log.rows()
    c = run_batch(cfg, SCENARIO, duration_s=5.0, seed=7).log.rows()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3, 7])
def test_other_seeds_reach_every_target(cfg, seed):
    """Regression: seed 2 once diverged (attitude-filter gate closed on its own tilt error)."""
    r = run_batch(cfg, SCENARIO, seed=seed)
    m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, SCENARIO)
    assert m["all_targets_reached"], m["targets"]
    assert max(m["tracking_error_m"]["rms"]) < 0.1
