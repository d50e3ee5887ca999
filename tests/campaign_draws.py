"""Draws of the default campaign that tests replay (issue 17): ``borea campaign --runs 170 --sensors all
--controller emc --seed 1``, default dispersions. Each run's drawn parameters are kept as data in
``tests/data/campaign_draws.json`` (copied from that campaign's results.csv), flown here on the paper
mission exactly as the campaign flies them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.config import config_dir
from borea_sim.maths.arrays import Vec
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch

DRAWS: dict[str, dict[str, float]] = json.loads(
    (Path(__file__).parent / "data" / "campaign_draws.json").read_text())["draws"]


def fly_draw(run: int, grade: str, seconds: float) -> tuple[Any, dict[str, Vec]]:
    """Run ``run``'s draw on the paper mission at sensor grade ``grade`` for ``seconds``: the batch result
    (events included) and every flight-log column by name."""
    cfg = load_sim_config(sensor_grade=grade)
    scenario = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, scen, seed = apply_draw(DRAWS[str(run)], cfg, scenario)
    r = run_batch(cfg, scen, seed=seed, duration_s=seconds, plant_cfg=plant_cfg)
    d = r.log.data[: r.log.n]
    return r, {c: d[:, k] for k, c in enumerate(COLUMNS)}


def true_tilt_deg(col: dict[str, Vec]) -> Vec:
    """The true tilt (angle of the body z axis from the vertical) of every log row, degrees."""
    c = np.cos(col["roll"]) * np.cos(col["pitch"])
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
