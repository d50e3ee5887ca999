"""One campaign run: its JSON spec (``DIR/runs/00042.json``), the flight, and its table row.

A run is a pure function of its spec: the scenario (embedded, so a remote worker needs no file), the
drawn plant values, the controller kind, the sensor grade and the duration. :func:`run_row` flies it
and returns the row; ``borea sim --replay`` calls :func:`replay` on the same spec and gets the same row
(timing columns aside) plus the flight log for the figures.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from borea_sim.config import ConfigError, load_dataclass

__all__ = ["ID_COLUMNS", "TIMING_COLUMNS", "RunSpec", "metric_columns", "replay", "run_row"]

#: identity of a row; then the drawn values, the metrics, and last the timing columns
ID_COLUMNS = ("run_id", "run_index", "controller", "sensors", "status", "message")
TIMING_COLUMNS = ("wall_s", "real_time_factor", "cpu_s")


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything a run depends on (written as ``DIR/runs/<run_id>.json``)."""

    run_id: str
    run_index: int
    campaign_seed: int
    controller: str
    sensors: str
    scenario_path: str
    scenario: dict[str, Any]
    duration_s: float | None
    draw: dict[str, float]
    config_dir: str | None = None
    dispersions_path: str | None = None

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=1) + "\n"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "run spec") -> RunSpec:
        names = {f.name for f in dataclasses.fields(cls)}
        missing = [f.name for f in dataclasses.fields(cls)
                   if f.name not in data and f.default is dataclasses.MISSING]
        if missing:
            raise ConfigError(f"{where}: not a campaign run spec (missing '{missing[0]}')")
        return cls(**{k: v for k, v in data.items() if k in names})

    @classmethod
    def load(cls, path: str | Path) -> RunSpec:
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"{p}: file not found") from None
        except (OSError, json.JSONDecodeError) as exc:
            raise ConfigError(f"{p}: not a readable JSON run spec ({exc})") from None
        if not isinstance(data, dict):
            raise ConfigError(f"{p}: not a campaign run spec")
        return cls.from_mapping(data, str(p))


def metric_columns(n_targets: int) -> list[str]:
    """The metric columns of a row (``n_targets``: setpoints of the scenario)."""
    cols = [f"track_rms_{a}" for a in "xyz"] + ["track_rms_h", "track_rms_3d"]
    cols += [f"track_max_{a}" for a in "xyz"] + ["track_max_3d"]
    cols += [f"nav_rms_{a}" for a in "xyz"] + [f"model_rms_{a}" for a in "xyz"] + ["model_rms_h"]
    cols += ["ratio_h", "ratio_v"]
    cols += [f"target_err_{k + 1}" for k in range(n_targets)] + ["target_err_max", "targets_checked"]
    cols += ["max_tilt_deg", "tilt_err_p50_deg", "tilt_err_p99_deg", "saturation_fraction"]
    cols += ["touchdowns", "touchdown_vz_max_m_s", "touchdown_vh_max_m_s", "hard_touchdowns", "free_falls"]
    cols += ["checkpoints_reached", "checkpoints_within_fix_accuracy", "ground_strike", "flipped", "success"]
    cols += [f"final_{a}" for a in "xyz"]
    cols += ["wind_worst_m_s", "wind_envelope_m_s", "inside_envelope", "envelope_reported"]
    return cols


def _scenario(spec: RunSpec) -> Any:
    from borea_sim.mission.scenario import Scenario

    return load_dataclass(Scenario, spec.scenario, spec.scenario_path)


def _fly(spec: RunSpec) -> tuple[Any, Any, Any, Any, str, Any, tuple[float, float]]:
    """Build the nominal and the dispersed configurations and fly.

    Returns (result, scenario flown, nominal cfg, noise seed, notes for the row's message, the plant's
    environment, the flown receiver's reported 1-σ accuracies (σ_h, σ_v)).
    """
    from borea_sim.campaign.adapters import build_stack_for, load_grade_config
    from borea_sim.campaign.dispersions import apply_draw
    from borea_sim.sim_config import plant_environment
    from borea_sim.simulation import run_batch

    cfg = load_grade_config(spec.sensors, spec.config_dir)
    scenario = _scenario(spec)
    draw = dict(spec.draw)
    notes: list[str] = []
    plant_cfg, scen, seed = apply_draw(draw, cfg, scenario)
    stack = build_stack_for(spec.controller, cfg)
    seed = scen.seed if seed is None else seed
    result = run_batch(cfg, scen, seed=seed, duration_s=spec.duration_s, plant_cfg=plant_cfg, stack=stack)
    gps = plant_cfg.sensors.gps
    return (result, scen, cfg, seed, "; ".join(notes), plant_environment(plant_cfg.environment, scen),
            (gps.horizontal_std_m, gps.vertical_std_m))


def _metrics(result: Any, scenario: Any, cfg: Any, environment: Any,
             config_dir: str | None = None, fix_std_m: tuple[float, float] | None = None) -> dict[str, float]:
    from borea_sim.campaign.wind_exposure import envelope_wind_limit, worst_wind
    from borea_sim.config import config_file
    from borea_sim.mission.flight_log import COLUMNS
    from borea_sim.mission.metrics import load_criteria, mission_metrics

    cols = {n: result.log.column(n) for n in COLUMNS}
    gps = cfg.sensors.gps  # the accuracy the receiver reports (the flown, dispersed one: fix_std_m)
    m = mission_metrics(cols, scenario, load_criteria(config_file("criteria.yaml", config_dir)),
                        fix_std_m if fix_std_m is not None else (gps.horizontal_std_m, gps.vertical_std_m))
    row: dict[str, float] = {}
    tr, nav, me = m["tracking_error_m"], m["navigation_error_m"], m["model_error_m"]
    for k, a in enumerate("xyz"):
        row[f"track_rms_{a}"] = tr["rms"][k]
        row[f"track_max_{a}"] = tr["max"][k]
        row[f"nav_rms_{a}"] = nav["rms"][k]
        row[f"model_rms_{a}"] = me["rms"][k]
    row["track_rms_h"] = math.hypot(tr["rms"][0], tr["rms"][1])
    row["track_rms_3d"] = math.sqrt(sum(v * v for v in tr["rms"]))
    row["model_rms_h"] = math.hypot(me["rms"][0], me["rms"][1])
    flying = cols["phase_v"] != 2
    err = np.column_stack([cols[a] - cols[f"{a}_ref"] for a in "xyz"])[flying]
    row["track_max_3d"] = float(np.max(np.linalg.norm(err, axis=1))) if len(err) else math.nan
    ratio = m["tracking_to_model_error_ratio"]
    row["ratio_h"] = math.nan if ratio["horizontal"] is None else ratio["horizontal"]
    row["ratio_v"] = math.nan if ratio["vertical"] is None else ratio["vertical"]
    errs = [t["error_m"] for t in m["targets"]]
    for k in range(len(scenario.setpoints)):
        row[f"target_err_{k + 1}"] = errs[k] if k < len(errs) else math.nan
    row["target_err_max"] = max(errs) if errs else math.nan
    row["targets_checked"] = len(errs)
    row["max_tilt_deg"] = m["max_tilt_deg"]
    row["tilt_err_p50_deg"] = m["tilt_estimate_error_deg"]["p50"]
    row["tilt_err_p99_deg"] = m["tilt_estimate_error_deg"]["p99"]
    row["saturation_fraction"] = m["rotor_saturation_fraction"]
    td = m["touchdowns"]
    row["touchdowns"] = td["count"]
    row["touchdown_vz_max_m_s"] = td["max_vertical_speed_m_s"]
    row["touchdown_vh_max_m_s"] = td["max_ground_speed_m_s"]
    row["hard_touchdowns"] = td["hard"]
    row["free_falls"] = td["free_falls"]
    # ground strike: back on the ground, after take-off, while guidance still wants altitude
    z, ground, z_ref = cols["z"], cols["on_ground"] > 0.5, cols["z_ref"]
    airborne = np.flatnonzero(z > 1.0)
    strike = bool(airborne.size and np.any(ground[airborne[0]:] & (z_ref[airborne[0]:] > 0.5)))
    row["ground_strike"] = int(strike)
    row["flipped"] = int(not m["max_tilt_deg"] < 90.0)
    # the SAFETY limit (the true tilt the vehicle must never exceed), not the demand limit the laws clip to
    tilt_ok = m["max_tilt_deg"] <= cfg.gnc.control.safety_tilt_deg
    # every checkpoint within config/criteria.yaml's radius and every touchdown within its speed limits
    # (mission_metrics' verdict; a short run may check none), no ground strike, the tilt safety limit kept
    row["checkpoints_reached"] = int(m["all_targets_reached"])
    row["checkpoints_within_fix_accuracy"] = int(bool(m["targets_within_fix_accuracy"]))
    row["success"] = int(m["success"] and not strike and tilt_ok)
    for k, a in enumerate("xyz"):
        row[f"final_{a}"] = m["final_position_m"][k]
    # inside the wind envelope the GNC claims (campaign/wind_exposure.py)? and what the GNC itself reported
    row["wind_worst_m_s"] = worst_wind(environment)
    row["wind_envelope_m_s"] = envelope_wind_limit(cfg)
    row["inside_envelope"] = int(row["wind_worst_m_s"] <= row["wind_envelope_m_s"])
    row["envelope_reported"] = result.envelope_status
    return {k: float(v) for k, v in row.items()}


def run_row(spec: RunSpec | Mapping[str, Any]) -> dict[str, Any]:
    """Fly one run and return its table row (identity, drawn values, metrics, timing).

    Never raises for a flight problem: an unavailable controller/grade or an exception in the
    simulation gives a row with ``status`` ``unavailable`` / ``error`` and NaN metrics.
    """
    return _evaluate(spec)[0]


def replay(spec: RunSpec) -> tuple[dict[str, Any], Any, Any, int | None]:
    """Fly ``spec`` again: its row, and the batch result, scenario and noise seed (``None`` when the
    run did not fly: the row's ``status`` says why)."""
    return _evaluate(spec)


def _evaluate(spec: RunSpec | Mapping[str, Any]) -> tuple[dict[str, Any], Any, Any, int | None]:
    from borea_sim.campaign.adapters import Unavailable

    if not isinstance(spec, RunSpec):
        spec = RunSpec.from_mapping(spec)
    n_targets = len(spec.scenario.get("setpoints", ()))
    row: dict[str, Any] = {"run_id": spec.run_id, "run_index": spec.run_index, "controller": spec.controller,
                           "sensors": spec.sensors, "status": "ok", "message": ""}
    row.update(spec.draw)
    row.update({c: math.nan for c in metric_columns(n_targets)})
    t0 = time.perf_counter()
    c0 = time.process_time()
    result = scen = seed = None
    try:
        result, scen, cfg, seed, notes, environment, fix_std = _fly(spec)
        row.update(_metrics(result, scen, cfg, environment, spec.config_dir, fix_std))
        row["message"] = notes
        wall = result.wall_s
    except Unavailable as exc:
        row.update(status="unavailable", message=str(exc))
        wall = time.perf_counter() - t0
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        row.update(status="error", message=f"{type(exc).__name__}: {exc}".replace("\n", " ")[:300],
                   success=0.0)
        wall = time.perf_counter() - t0
    duration = spec.duration_s if spec.duration_s is not None else float(spec.scenario.get("duration_s", 0))
    row["wall_s"] = wall
    row["real_time_factor"] = duration / wall if wall > 0 else math.nan
    row["cpu_s"] = time.process_time() - c0  # the whole run (configs, flight, metrics) on its core
    return row, result, scen, seed
