"""``borea`` — the one command line of Borea GNC.

Subcommands import what they need lazily, so ``borea sim`` never loads a middleware. Every user error
(missing/malformed file, bad value, unknown topic, bad setpoint) is one line on stderr and exit code 2;
Ctrl-C exits 130 without a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from borea_ros.argtypes import non_negative_int, positive_float

__all__ = ["build_parser", "main"]

EXIT_USAGE = 2


class CliError(Exception):
    """A user-facing error: printed as one line, exit code ``code``."""

    def __init__(self, message: str, code: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.code = code


# ---------------------------------------------------------------------------------------------- sim
def cmd_sim(args: argparse.Namespace) -> int:
    if args.replay:
        from borea_ros.campaign_cmd import replay_run

        return replay_run(args.replay, args.out, args.quiet)
    if not args.scenario or not args.out:
        raise CliError("borea sim needs --scenario and --out (or --replay DIR/runs/<id>.json)")
    from borea_sim.config import config_file
    from borea_sim.mission.log_stream import open_log_stream
    from borea_sim.mission.metrics import load_criteria
    from borea_sim.mission.report import envelope_report, write_outputs
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    scenario = load_scenario(args.scenario)
    cfg = load_sim_config(args.config, sensor_grade=args.sensors)
    duration = args.duration if args.duration is not None else scenario.duration_s
    seed = args.seed if args.seed is not None else scenario.seed
    n_steps = cfg.gnc.timing.control_steps(duration)
    # log.csv is formatted by a second process during the flight (issue 9 section 8; or at the end here);
    # the block's end reaps that process (after the summary: it is exiting meanwhile)
    with open_log_stream(Path(args.out) / "log.csv", n_steps + 1) as stream:
        with _progress_bar(n_steps, f"borea sim {scenario.name}", args.quiet) as bar:
            def progress(i: int) -> None:
                if bar is not None:
                    bar(i)
                stream.advance()

            result = run_batch(cfg, scenario, seed=seed, duration_s=duration,
                               ideal_sensors=args.ideal_sensors, progress=progress,
                               controller=args.controller, log=stream.log)
        stream.finish()
        summary = write_outputs(args.out, result.log, scenario, seed=seed, duration_s=duration,
                                timing=cfg.gnc.timing, wall_s=result.wall_s,
                                extra={"ideal_sensors": args.ideal_sensors, "sensor_grade": cfg.sensor_grade,
                                       "mode": "batch",
                                       "controller": args.controller or cfg.gnc.control.law,
                                       "rejected_setpoints": result.rejected_setpoints,
                                       "wind_envelope": envelope_report(result.envelope_status,
                                                                        result.envelope_time_s),
                                       "supervisor_events": [e.as_dict() for e in result.events]},
                                figures=False, log_written=True,
                                criteria=load_criteria(config_file("criteria.yaml", args.config)))
        from borea_ros.commands import print_flight_summary

        print_flight_summary(summary, args.out)  # the result first; the figures do not hold it up
    if args.figures == "background":
        pid = start_figures(args.out)
        print(f"  figures: drawn in the background (pid {pid}) into {args.out}/fig*.png")
    elif args.figures == "wait":
        sys.stdout.flush()
        from borea_sim.mission.figures import write_figures
        from borea_sim.mission.flight_log import COLUMNS

        write_figures({n: result.log.column(n) for n in COLUMNS}, args.out)
    return 0


@contextlib.contextmanager
def _progress_bar(total: int, desc: str, quiet: bool) -> Iterator[Callable[[int], None] | None]:
    """A tqdm bar of ``total`` steps and its update callback (steps done so far); None when ``quiet``
    (tqdm is not even imported: ~30 ms of start-up, its version lookup)."""
    if quiet:
        yield None
        return
    import threading

    from tqdm import tqdm

    # one process, one bar: a thread lock instead of tqdm's default multiprocessing lock, whose import
    # and semaphore cost ~0.1 s of start-up (issue 9 section 8)
    tqdm.set_lock(threading.RLock())
    with tqdm(total=total, desc=desc, unit="step", leave=False, mininterval=0.5) as bar:
        yield lambda i: bar.update(i - bar.n)
        bar.update(total - bar.n)


def start_figures(out: str | Path) -> int:
    """Draw the figures of ``out/log.csv`` in a detached process (``python -m borea_sim.mission.figures``);
    returns its pid. matplotlib's import and the five PNGs took longer than the 100 s paper mission
    itself (issue 9 section 8: ``borea sim`` start-up); the log and summary.json are already written.
    The process's errors, if any, are in ``out/figures.log`` (removed when empty)."""
    import subprocess

    log = Path(out) / "figures.log"
    code = ("import os, sys; from borea_sim.mission.figures import main; rc = main([sys.argv[1]]); "
            "p = sys.argv[2]; os.path.getsize(p) == 0 and os.remove(p); sys.exit(rc)")
    with open(log, "w", encoding="utf-8") as err:
        proc = subprocess.Popen([sys.executable, "-c", code, str(out), str(log)], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
    return proc.pid


# ---------------------------------------------------------------------------------------------- bench
def cmd_bench(args: argparse.Namespace) -> int:
    from borea_tools.bench.run import run_bench

    return run_bench(args)


# ---------------------------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="borea", description="Borea quadrotor GNC: simulator, node graph, tools")
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("sim", help="fly a scenario in the batch (lockstep, no middleware) simulator")
    s.add_argument("--scenario", help="scenario YAML (e.g. config/scenarios/paper.yaml)")
    s.add_argument("--out", help="output directory (with --replay: default DIR/runs/<id>/)")
    s.add_argument("--replay", metavar="RUN_JSON",
                   help="fly one campaign run again (DIR/runs/<id>.json): log, figures, row checked")
    s.add_argument("--seed", type=non_negative_int, help="noise seed (default: the scenario's)")
    s.add_argument("--duration", type=positive_float, help="seconds to fly (default: the scenario's)")
    s.add_argument("--ideal-sensors", action="store_true", help="noise-free, bias-free sensors")
    s.add_argument("--config", help="config directory (default: the repository's config/)")
    s.add_argument("--sensors", default="rtk", metavar="GRADE",
                   help="sensor grade: rtk | gnss | paper (config/sensor_grades.yaml; default rtk)")
    s.add_argument("--controller", metavar="LAW",
                   help="control law: emc | pid (default: config/gnc.yaml control.law)")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    s.add_argument("--figures", choices=("background", "wait", "none"), default="background",
                   help="the paper's figures: drawn by a background process once the log is written "
                        "(default; the command returns at once), before returning (wait), or not at all")
    s.set_defaults(func=cmd_sim)

    b = sub.add_parser("bench", help="speed and accuracy benchmarks (table, or --json)")
    b.add_argument("--json", action="store_true", help="print the figures as JSON")
    b.add_argument("--out", help="also write the JSON figures to this file")
    b.add_argument("--only", action="append", default=None,
                   help="run only these groups (repeatable; default all: borea_tools.bench.run.GROUPS)")
    b.set_defaults(func=cmd_bench)

    from borea_ros.campaign_cmd import add_campaign_parser

    add_campaign_parser(sub)
    _add_ros_commands(sub)
    return p


def _add_ros_commands(sub: argparse._SubParsersAction) -> None:
    """Node-graph, tool and MAVLink subcommands (defined in borea_ros.commands)."""
    try:
        from borea_ros import commands
    except ImportError:  # pragma: no cover - the commands module ships with the package
        return
    commands.add_subcommands(sub)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # `borea vehicle-emulator ...` owns its whole command line (argparse's REMAINDER cannot take a
    # leading --option), so it is handed over before the top-level parser sees it.
    if argv and argv[0] == "vehicle-emulator":
        from borea_ros.mavlink import emulator_cli

        return emulator_cli.main(argv[1:])
    if argv and argv[0] == "ardupilot-physics":      # the plant as ArduPilot SITL's JSON physics
        from borea_ros.mavlink import ardupilot_physics

        return ardupilot_physics.main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    # BOREA_MIDDLEWARE=auto says which middleware it picked and why (one INFO line)
    logging.getLogger("borea.middleware").setLevel(logging.DEBUG if args.verbose else logging.INFO)
    from borea_sim.config import ConfigError

    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"borea: error: {exc}", file=sys.stderr)
        return exc.code
    except (ConfigError, ValueError, OSError) as exc:  # OSError: e.g. --out names a file, no permission
        print(f"borea: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("borea: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
