"""GNSS-aided heading (issue 17, docs/gnc.md "GNSS-aided heading"): hovering tilted into a strong wind, a
magnetometer heading error (its residual hard iron) leans the tilt estimate by tilt × heading error, which
the accelerometer cannot see. The magnetometer's heading bias is learned from GNSS in manoeuvres."""

from __future__ import annotations

from dataclasses import replace

import pytest

from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import mission_metrics
from borea_sim.mission.scenario import load_scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch


def _tilt_error_p99(prior_m2_s2: float | None) -> float:
    """rtk, the paper mission at 10 m/s of mean wind from the east (tilt ~24°), turbulence and gust on,
    seed 1: the tilt-estimate error p99 (deg)."""
    cfg = load_sim_config(sensor_grade="rtk")
    if prior_m2_s2 is not None:  # a prior that outweighs every observation: the bias stays 0
        nav = replace(cfg.gnc.navigation, heading_aiding_prior_m2_s2=prior_m2_s2)
        cfg = replace(cfg, gnc=replace(cfg.gnc, navigation=nav))
    sc = replace(load_scenario(config_dir() / "scenarios" / "paper.yaml"), wind_mean_L_m_s=(-10.0, 0.0, 0.0))
    r = run_batch(cfg, sc, seed=1)
    m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, sc)
    return float(m["tilt_estimate_error_deg"]["p99"])


@pytest.mark.slow  # two 100 s batch flights
def test_the_tilt_estimate_does_not_lean_with_the_magnetometer_heading_error_in_wind():
    """The issue's target, tilt-estimate error ≤ 3° at p99 (rtk, 10 m/s): met with the GNSS-aided heading
    (measured 1.86°, 2026-12-25); with the bias never learned the same flight leans 4.4°."""
    aided = _tilt_error_p99(None)
    unaided = _tilt_error_p99(1e12)
    assert aided <= 3.0, aided
    assert unaided > aided + 1.0, (aided, unaided)
