"""Run a campaign on Dask distributed: plan, submit, collect incrementally, resume.

Layout of a campaign directory ``DIR``::

    campaign.json    what was asked (seed, runs, scenario, dispersions, controllers, grades, duration)
    runs/<id>.json   the spec of every run (replay one with ``borea sim --replay``)
    results.csv      one row per finished run, appended as runs finish, sorted at the end
    report.md, *.png the report (:mod:`borea_sim.campaign.report`)

Engine: a :class:`distributed.LocalCluster` of worker processes (one per core, one thread each) or,
with ``scheduler``, an existing cluster (``dask scheduler`` + ``dask worker``). Runs are independent
tasks; a task whose worker dies is rescheduled by the scheduler (``distributed.scheduler.allowed-
failures``), a task that raises is retried (``retries``), so a dead worker costs no run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from borea_sim.campaign.run import ID_COLUMNS, TIMING_COLUMNS, RunSpec, metric_columns, run_row
from borea_sim.campaign.table import TableWriter, read_table, write_table
from borea_sim.config import ConfigError, load_yaml

__all__ = ["PRESETS", "CampaignError", "CampaignPlan", "plan_campaign", "run_campaign"]

RETRIES = 2
#: ``borea campaign --preset NAME``: (scenario, dispersion file) under config/ and the sensor grades;
#: ``wind`` is the wind grid of issue 17 item 8 (docs/campaign.md "Wind grid")
PRESETS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "wind": ("scenarios/paper.yaml", "dispersions/wind_grid.yaml", ("rtk", "gnss")),
}


class CampaignError(ValueError):
    """A user-facing problem (bad directory, unreachable scheduler ...): one line, exit 2 in the CLI."""


@dataclass(frozen=True)
class CampaignPlan:
    out_dir: Path
    meta: dict[str, Any]
    specs: tuple[RunSpec, ...]
    columns: tuple[str, ...]


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def run_id(index: int, controller: str, grade: str, single: bool) -> str:
    """``00042`` for a one-combination campaign, else ``00042-emc-rtk``."""
    return f"{index:05d}" if single else f"{index:05d}-{controller}-{grade}"


def plan_campaign(*, scenario: str | Path, dispersions: str | Path, runs: int | None, out_dir: str | Path,
                  controllers: Sequence[str], grades: Sequence[str], seed: int,
                  duration_s: float | None = None, config_dir: str | None = None) -> CampaignPlan:
    """Validate the inputs and build every run's spec (draws included); nothing is written.

    ``runs``: drawn plants; with a dispersion grid at most (and by default) its number of points."""
    from borea_sim.campaign.dispersions import load_dispersions
    from borea_sim.mission.scenario import load_scenario

    scen_path = Path(scenario).resolve()
    disp_path = Path(dispersions).resolve()
    scen = load_scenario(scen_path)  # validates
    scen_data = load_yaml(scen_path)
    disp = load_dispersions(disp_path)
    if runs is None:
        if not disp.grid:
            raise ConfigError(f"--runs is required: {disp_path} has no grid to take the number of runs from")
        runs = disp.grid_size
    if runs < 1:
        raise ConfigError(f"--runs must be >= 1, got {runs}")
    if disp.grid and runs > disp.grid_size:
        raise ConfigError(f"--runs {runs}: {disp_path} has a grid of {disp.grid_size} points")
    single = len(controllers) == 1 and len(grades) == 1
    specs = []
    for i in range(runs):
        draw = disp.sample(seed, i)
        for c in controllers:
            for g in grades:
                specs.append(RunSpec(run_id=run_id(i, c, g, single), run_index=i, campaign_seed=seed,
                                     controller=c, sensors=g, scenario_path=str(scen_path),
                                     scenario=scen_data,
                                     duration_s=duration_s, draw=draw, config_dir=config_dir,
                                     dispersions_path=str(disp_path)))
    columns = (*ID_COLUMNS, *disp.columns(), *metric_columns(len(scen.setpoints)), *TIMING_COLUMNS)
    meta = {"version": 1, "seed": seed, "runs": runs, "controllers": list(controllers),
            "sensors": list(grades),
            "scenario": str(scen_path), "scenario_sha": _sha(scen_path), "dispersions": str(disp_path),
            "dispersions_sha": _sha(disp_path), "duration_s": duration_s, "config_dir": config_dir,
            "grid_points": disp.grid_size}
    return CampaignPlan(Path(out_dir), meta, tuple(specs), columns)


def _prepare_dir(plan: CampaignPlan, resume: bool) -> set[str]:
    """Create/check ``DIR``; return the run ids already in the table."""
    d = plan.out_dir
    meta_path, table = d / "campaign.json", d / "results.csv"
    done: set[str] = set()
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            raise CampaignError(f"{meta_path}: unreadable; choose another --out") from None
        if not resume:
            raise CampaignError(f"{d} already holds a campaign: add --resume to complete it, "
                                f"or choose another --out")
        for key in ("seed", "controllers", "sensors", "scenario_sha", "dispersions_sha", "duration_s"):
            if old.get(key) != plan.meta.get(key):
                raise CampaignError(f"--resume: {d} was made with {key} = {old.get(key)!r}, this command "
                                    f"asks {plan.meta.get(key)!r}")
        if table.exists():
            cols, rows = read_table(table)
            if cols and cols != list(plan.columns):
                raise CampaignError(f"--resume: {table} has other columns than this campaign")
            done = {r["run_id"] for r in rows}
    elif resume and not d.exists():
        raise CampaignError(f"--resume: {d} does not exist")
    (d / "runs").mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(plan.meta, indent=2) + "\n", encoding="utf-8")
    for s in plan.specs:
        p = d / "runs" / f"{s.run_id}.json"
        if not p.exists():
            p.write_text(s.to_json(), encoding="utf-8")
    return done


def _error_row(spec: RunSpec, exc: BaseException, n_targets: int) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": spec.run_id, "run_index": spec.run_index, "controller": spec.controller,
                           "sensors": spec.sensors, "status": "error",
                           "message": f"{type(exc).__name__}: {exc}".replace("\n", " ")[:300]}
    row.update(spec.draw)
    row.update({c: math.nan for c in metric_columns(n_targets)})
    row["success"] = 0.0
    return row


def _connect(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    """A Dask client (and the LocalCluster it owns, or None)."""
    import dask
    from distributed import Client, LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": 5})
    for name in ("distributed", "tornado", "bokeh"):  # the in-process scheduler's chatter; keep errors
        logging.getLogger(name).setLevel(logging.ERROR)
    if scheduler:
        if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")):
            raise CampaignError(f"--scheduler: expected an address like tcp://HOST:8786, got {scheduler!r}")
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            msg = f"cannot reach the Dask scheduler at {scheduler}: {exc}".split("\n")[0]
            raise CampaignError(msg) from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_campaign(plan: CampaignPlan, *, scheduler: str | None = None, workers: int | None = None,
                 resume: bool = False, progress: bool = True,
                 on_row: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Run every spec of ``plan`` not yet in ``DIR/results.csv``; returns counts.

    Ctrl-C (KeyboardInterrupt) cancels the pending runs and re-raises: the table keeps every
    finished run and ``resume=True`` completes the rest.
    """
    from tqdm import tqdm

    done = _prepare_dir(plan, resume)
    todo = [s for s in plan.specs if s.run_id not in done]
    n_targets = len(plan.specs[0].scenario.get("setpoints", ())) if plan.specs else 0
    counts = {"total": len(plan.specs), "already_done": len(plan.specs) - len(todo), "ran": 0, "failed": 0,
              "errors": 0, "unavailable": 0}
    writer = TableWriter(plan.out_dir / "results.csv", plan.columns)
    client = cluster = None
    futures: list[Any] = []
    try:
        if todo:
            client, cluster = _connect(scheduler, workers)
            from distributed import as_completed

            token = uuid.uuid4().hex[:8]
            by_key = {}
            for s in todo:
                fut = client.submit(run_row, dataclasses.asdict(s), key=f"borea-run-{s.run_id}-{token}",
                                    retries=RETRIES, pure=False)
                by_key[fut.key] = s
                futures.append(fut)
            with tqdm(total=len(todo), desc="borea campaign", unit="run", disable=not progress,
                      mininterval=0.5, smoothing=0.1) as bar:
                for fut in as_completed(futures):
                    spec = by_key[fut.key]
                    try:
                        row = fut.result()
                    except Exception as exc:  # the run's task failed after its retries (e.g. KilledWorker)
                        row = _error_row(spec, exc, n_targets)
                    writer.append(row)
                    counts["ran"] += 1
                    status = row.get("status")
                    counts["errors"] += status == "error"
                    counts["unavailable"] += status == "unavailable"
                    counts["failed"] += status == "ok" and row.get("success") != 1.0
                    if on_row is not None:
                        on_row(row)
                    bar.set_postfix(failed=counts["failed"], errors=counts["errors"], refresh=False)
                    bar.update(1)
                    fut.release()
    except KeyboardInterrupt:
        if client is not None:
            client.cancel(futures)
        raise
    finally:
        writer.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    _sort_table(plan)
    return counts


def _sort_table(plan: CampaignPlan) -> None:
    """Rewrite the table in plan order (run index, controller, grade): the same command, same table."""
    path = plan.out_dir / "results.csv"
    cols, rows = read_table(path)
    order = {s.run_id: k for k, s in enumerate(plan.specs)}
    by_id = {r["run_id"]: r for r in rows}  # a run written twice keeps its last row
    rank = {rid: (order.get(rid, len(order)), rid) for rid in by_id}  # runs of a longer earlier plan last
    write_table(path, cols, sorted(by_id.values(), key=lambda r: rank[r["run_id"]]))
