"""Write a flight's outputs: ``log.csv``, ``summary.json`` and the paper's figures."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from borea_sim.gnc_params import TimingParams
from borea_sim.mission.flight_log import COLUMNS, FlightLog
from borea_sim.mission.metrics import MissionCriteria, mission_metrics
from borea_sim.mission.scenario import Scenario
from borea_sim.signals import ENVELOPE_EXCEEDED, ENVELOPE_TILT_LIMITED

__all__ = ["write_outputs"]


def write_outputs(out_dir: str | Path, log: FlightLog, scenario: Scenario, *, seed: int, duration_s: float,
                  timing: TimingParams, wall_s: float, extra: dict[str, Any] | None = None,
                  figures: bool = True, log_written: bool = False,
                  criteria: MissionCriteria | None = None) -> dict[str, Any]:
    """Write everything into ``out_dir`` (created) and return the summary dictionary (``log_written``:
    ``log.csv`` is there already, e.g. streamed during the flight by :mod:`borea_sim.mission.log_stream`;
    ``criteria``: the success criterion, default ``config/criteria.yaml``)."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    if not log_written:
        log.write_csv(d / "log.csv")
    cols = {name: log.column(name) for name in COLUMNS}
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": seed,
        "duration_s": duration_s,
        "plant_dt_s": timing.plant_dt_s,
        "control_dt_s": timing.control_dt_s,
        "wall_s": wall_s,
        "real_time_factor": duration_s / wall_s if wall_s > 0 else None,
    }
    summary.update(mission_metrics(cols, scenario, criteria))
    if extra:
        summary.update(extra)
    (d / "summary.json").write_text(json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n",
                                    encoding="utf-8")
    if figures:
        from borea_sim.mission.figures import write_figures  # matplotlib only when figures are drawn

        write_figures(cols, d)
    return summary



def envelope_report(status: int, first_t_s: float | None) -> dict[str, Any]:
    """The worst wind-envelope status of a flight for ``summary.json`` (docs/gnc.md §8): ``ok``,
    ``tilt_limited`` (the tilt demand was clipped) or ``exceeded`` (guidance gave up the mission and
    landed drifting), with the simulation time it was first reached."""
    name = {ENVELOPE_TILT_LIMITED: "tilt_limited", ENVELOPE_EXCEEDED: "exceeded"}.get(status, "ok")
    return {"status": name, "first_t_s": first_t_s}


def _json_safe(value: Any) -> Any:
    """``value`` with every non-finite float as ``None`` (strict JSON: jq and browsers reject NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value
