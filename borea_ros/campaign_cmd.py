"""``borea campaign`` and ``borea sim --replay``: Monte Carlo campaigns on Dask and single-run replay."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from borea_ros.argtypes import non_negative_int, positive_float, positive_int
from borea_sim.campaign.engine import PRESETS

__all__ = ["add_campaign_parser", "cmd_campaign", "replay_run"]






def add_campaign_parser(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("campaign", help="Monte Carlo campaign of dispersed plants on Dask (table + report)")
    c.add_argument("--preset", choices=tuple(PRESETS),
                   help="a shipped campaign: 'wind' = the paper mission over the wind grid of "
                        "config/dispersions/wind_grid.yaml (mean wind 0-15 m/s x 8 headings x 3 seeds), "
                        "rtk and gnss; prints the table per wind (docs/campaign.md)")
    c.add_argument("--scenario", help="scenario YAML (e.g. config/scenarios/paper.yaml; required "
                                      "without --preset)")
    c.add_argument("--runs", type=positive_int,
                   help="number of drawn plants (default with a grid file: every grid point)")
    c.add_argument("--dispersions",
                   help="dispersion YAML (default: config/dispersions/default.yaml, or the preset's)")
    c.add_argument("--out", required=True, help="campaign directory (table, run specs, report)")
    c.add_argument("--controller", choices=("emc", "pid", "both"), default="emc",
                   help="controller(s); 'both' flies EMC and PID on the same draws (paired)")
    c.add_argument("--sensors", choices=("rtk", "gnss", "paper", "all"),
                   help="sensor grade(s) (default rtk, or the preset's)")
    c.add_argument("--seed", type=non_negative_int, default=0, help="campaign seed (default 0)")
    c.add_argument("--duration", type=positive_float, help="seconds per run (default: the scenario's)")
    c.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786 "
                                       "(default: a local cluster, one worker process per core)")
    c.add_argument("--workers", type=positive_int, help="local cluster size (default: one per core)")
    c.add_argument("--resume", action="store_true", help="complete the campaign already in --out")
    c.add_argument("--no-report", action="store_true", help="table only, no report.md/figures")
    c.add_argument("--config", help="config directory (default: the repository's config/)")
    c.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_campaign)


def _inputs(args: argparse.Namespace) -> tuple[str, str, list[str]]:
    """Scenario, dispersion file and sensor grades from the arguments and the preset."""
    from borea_sim.campaign.adapters import SENSOR_GRADES
    from borea_sim.config import ConfigError, config_dir

    base = Path(args.config) if args.config else config_dir()
    scenario, dispersions, grades = None, str(base / "dispersions" / "default.yaml"), ["rtk"]
    if args.preset:
        scen_rel, disp_rel, preset_grades = PRESETS[args.preset]
        scenario, dispersions, grades = str(base / scen_rel), str(base / disp_rel), list(preset_grades)
    scenario = args.scenario or scenario
    if scenario is None:
        raise ConfigError("borea campaign: --scenario is required (or a --preset)")
    if args.sensors:
        grades = list(SENSOR_GRADES) if args.sensors == "all" else [args.sensors]
    return scenario, args.dispersions or dispersions, grades


def cmd_campaign(args: argparse.Namespace) -> int:
    from borea_sim.campaign.adapters import CONTROLLERS
    from borea_sim.campaign.engine import plan_campaign, run_campaign

    controllers = list(CONTROLLERS) if args.controller == "both" else [args.controller]
    scenario, dispersions, grades = _inputs(args)
    plan = plan_campaign(scenario=scenario, dispersions=dispersions, runs=args.runs,
                         out_dir=args.out, controllers=controllers, grades=grades, seed=args.seed,
                         duration_s=args.duration, config_dir=args.config)
    try:  # a CampaignError (a ValueError) is printed as one line by borea_ros.cli.main, exit 2
        counts = run_campaign(plan, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                              progress=not args.quiet)
    except KeyboardInterrupt:
        from borea_sim.campaign.table import read_table

        table = Path(args.out) / "results.csv"
        n = len(read_table(table)[1]) if table.exists() else 0
        print(f"borea campaign: interrupted; {n} of {len(plan.specs)} runs kept in {table}; "
              f"the same command with --resume completes the rest", file=sys.stderr)
        return 130
    report = None
    if not args.no_report:
        from borea_sim.campaign.report import write_report

        report = write_report(args.out)
    if args.preset == "wind":
        from borea_sim.campaign.report import wind_table
        from borea_sim.campaign.table import read_table

        print("\n".join(wind_table(read_table(Path(args.out) / "results.csv")[1], controllers, grades)))
    print(f"campaign: {counts['total']} runs ({counts['already_done']} already done, "
          f"{counts['ran']} ran: {counts['failed']} unsuccessful, {counts['errors']} errors, "
          f"{counts['unavailable']} unavailable); "
          f"table {Path(args.out) / 'results.csv'}" + (f", report {report}" if report else ""))
    return 0


def replay_run(spec_path: str, out: str | None, quiet: bool = False) -> int:
    """``borea sim --replay DIR/runs/<id>.json``: fly the run again, write its outputs, compare its row."""
    from borea_sim.campaign.run import TIMING_COLUMNS, RunSpec, replay
    from borea_sim.campaign.table import read_table
    from borea_sim.config import ConfigError
    from borea_sim.mission.report import write_outputs
    from borea_sim.sim_config import load_sim_config

    p = Path(spec_path)
    spec = RunSpec.load(p)
    row, result, scen, seed = replay(spec)
    if result is None:
        raise ConfigError(f"run {spec.run_id} did not fly: {row['status']}: {row['message']}")
    out_dir = Path(out) if out else p.parent / spec.run_id
    cfg = load_sim_config(spec.config_dir)
    duration = spec.duration_s if spec.duration_s is not None else scen.duration_s
    write_outputs(out_dir, result.log, scen, seed=seed, duration_s=duration, timing=cfg.gnc.timing,
                  wall_s=result.wall_s,
                  extra={"mode": "replay", "run_id": spec.run_id, "controller": spec.controller,
                         "sensors": spec.sensors, "sensor_grade": spec.sensors,
                         "draw": spec.draw, "row": _json_row(row)})
    verdict = "no campaign table to compare with"
    table = p.parent.parent / "results.csv"
    if table.exists():
        _, rows = read_table(table)
        stored = next((r for r in rows if r["run_id"] == spec.run_id), None)
        if stored is None:
            verdict = f"run {spec.run_id} is not in {table} yet"
        else:
            diff = [c for c in stored if c not in TIMING_COLUMNS and not _same(stored[c], row.get(c))]
            if diff:
                print(f"borea sim --replay: row {spec.run_id} differs from {table} in {', '.join(diff[:5])}",
                      file=sys.stderr)
                return 1
            verdict = f"row {spec.run_id} of {table} reproduced exactly"
    if not quiet:
        print(f"replay {spec.run_id} ({spec.controller}, {spec.sensors}): tracking rms 3D "
              f"{row['track_rms_3d']:.3f} m, max target error {row['target_err_max']:.3f} m, "
              f"success {int(row['success']) if row['success'] == row['success'] else 'n/a'}; {verdict}; "
              f"outputs in {out_dir}")
    return 0


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float | int) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    if isinstance(a, int | float) and isinstance(b, int | float):
        return float(a) == float(b)
    return str(a) == str(b)


def _json_row(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
