"""Mission metrics and summary.json for flights that never left the ground (no scenario, short run)."""

from __future__ import annotations

import json
import math

from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import mission_metrics
from borea_sim.mission.report import write_outputs
from borea_sim.mission.scenario import Scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch


def test_a_run_that_never_flies_has_no_tracking_error_and_strict_json(tmp_path):
    cfg = load_sim_config()
    idle = Scenario("live", "no setpoints", 1.0, 1)
    result = run_batch(cfg, idle, duration_s=1.0, seed=1, ideal_sensors=True)
    cols = {n: result.log.column(n) for n in COLUMNS}
    m = mission_metrics(cols, idle)
    assert all(math.isnan(v) for v in m["tracking_error_m"]["rms"])
    summary = write_outputs(tmp_path, result.log, idle, seed=1, duration_s=1.0, timing=cfg.gnc.timing,
                            wall_s=1.0, figures=True)
    on_disk = json.loads((tmp_path / "summary.json").read_text(), parse_constant=lambda c: 1 / 0)
    assert on_disk["tracking_error_m"]["rms"] == [None, None, None]
    assert on_disk["final_position_m"] == summary["final_position_m"]
    assert (tmp_path / "fig5_positions.png").stat().st_size > 0


def test_the_fix_accuracy_criterion_reads_horizontal_and_vertical_misses_separately():
    """The gnss criterion (config/criteria.yaml ``fix_accuracy_sigmas``): a 6 m horizontal miss is inside
    3 σ_h of a 2.12 m fix, a 6.5 m one is not; a 12 m vertical miss is inside 3 σ_v of 4.25 m, 13 m not."""
    from borea_sim.mission.metrics import load_criteria, within_fix_accuracy

    k = load_criteria().fix_accuracy_sigmas
    assert k == 3.0
    fix = (2.12, 4.25)
    assert within_fix_accuracy((6.0 * 0.6, 6.0 * 0.8, 0.0), fix, k)
    assert not within_fix_accuracy((6.5, 0.0, 0.0), fix, k)
    assert within_fix_accuracy((0.0, 0.0, -12.0), fix, k)
    assert not within_fix_accuracy((0.0, 0.0, 13.0), fix, k)
