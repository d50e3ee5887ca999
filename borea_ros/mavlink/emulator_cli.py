"""``borea vehicle-emulator``: run the Borea flight-board emulator on a MAVLink link.

    borea vehicle-emulator --mavlink URL [--signing-key FILE] [--seed N]
                           [--scenario FILE | --scenario-free] [--config FILE] [--duration S]
        downlink (vehicle → GNC) faults: [--drop P] [--delay-ms D] [--garbage P] [--burst P,R[,LB[,LG]]]
                                         [--duplicate P] [--reorder P] [--outage START:DUR ...]
        uplink (GNC → vehicle) faults:   [--uplink-drop P] [--uplink-delay-ms D] [--uplink-burst P,R]
                                         [--uplink-duplicate P] [--uplink-reorder P]
                                         [--uplink-outage START:DUR ...]

The plant and the sensor suite are the real ``borea_sim`` ones, built lazily from the default config
files (``borea_sim.sim_config.load_sim_config``: vehicle, environment, sensors, site, GNC timing for the
plant step). The vehicle never flies a mission itself (the GNC does); from the scenario
(default ``config/scenarios/paper.yaml``) it takes only where it starts landed (``initial_position_m``,
``initial_yaw_deg``) and the default seed. ``--scenario-free`` uses no scenario at all: landed at O,
heading 0, seed ``--seed`` (default 0). Fault semantics: :mod:`borea_ros.mavlink.faults` (bursts are
Gilbert–Elliott ``P`` Good→Bad, ``R`` Bad→Good per frame; outages in seconds of simulated time). Bad
input (URL, probabilities, burst or outage syntax, key file, config, scenario) → one line on stderr and
exit status 2.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from borea_ros.argtypes import non_negative_float, probability
from borea_sim.board import FlightBoard
from borea_sim.config import ConfigError, config_dir

from .config import MavlinkConfig, load_mavlink_config
from .emulator import LinkFaults, PlantLike, SensorSuiteLike, VehicleEmulator
from .faults import ChannelFaults, parse_burst, parse_outage
from .link import MavLink
from .signing import load_signing_key
from .transport import LinkOpenError

__all__ = ["build_world", "main", "parse_args"]

log = logging.getLogger(__name__)
MS_PER_S = 1000.0
DEFAULT_SCENARIO = "scenarios/paper.yaml"  # relative to config/


class _ArgError(ValueError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, no usage dump, exit 2 via main()
        raise _ArgError(message)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse the command line; raises ``ValueError`` (one line) on bad arguments."""
    p = _Parser(prog="borea vehicle-emulator", description="Borea flight-board emulator (MAVLink 2).")
    p.add_argument("--mavlink", required=True, metavar="URL",
                   help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/X[,BAUD]")
    p.add_argument("--signing-key", metavar="FILE", help="32-byte MAVLink 2 signing key file")
    p.add_argument("--drop", type=probability, default=0.0, metavar="P",
                   help="downlink (outgoing) frame drop probability")
    p.add_argument("--delay-ms", type=non_negative_float, default=0.0, metavar="D", help="downlink delay, ms")
    p.add_argument("--garbage", type=probability, default=0.0, metavar="P",
                   help="probability of injecting garbage before an outgoing frame")
    for prefix, where in (("", "downlink"), ("uplink-", "uplink")):
        if prefix:
            p.add_argument("--uplink-drop", type=probability, default=0.0, metavar="P",
                           help="uplink (incoming) frame drop probability")
            p.add_argument("--uplink-delay-ms", type=non_negative_float, default=0.0, metavar="D",
                           help="uplink delay, ms")
        p.add_argument(f"--{prefix}burst", type=_burst, default=None, metavar="P,R[,LB[,LG]]",
                       help=f"{where} Gilbert-Elliott burst loss: P good->bad, R bad->good per frame, "
                            "loss probability in bad (default 1) and good (default 0)")
        p.add_argument(f"--{prefix}duplicate", type=probability, default=0.0, metavar="P",
                       help=f"{where} frame duplication probability")
        p.add_argument(f"--{prefix}reorder", type=probability, default=0.0, metavar="P",
                       help=f"{where} probability that a frame is held 10 ms and overtaken")
        p.add_argument(f"--{prefix}outage", type=_outage, action="append", default=[], metavar="START:DUR",
                       help=f"{where} outage window, seconds of simulated time (repeatable)")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="seed of plant, sensors and faults (default: the scenario's, or 0)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scenario", metavar="FILE", help="start pose and seed from this scenario "
                       "(default config/scenarios/paper.yaml)")
    where.add_argument("--scenario-free", action="store_true",
                       help="no scenario: start landed at O, heading 0")
    p.add_argument("--config", metavar="FILE", help="MAVLink config (default config/mavlink.yaml)")
    p.add_argument("--duration", type=non_negative_float, metavar="S", help="stop after S simulated seconds")
    p.add_argument("--stack", choices=("borea", "mavsdk"), default="borea",
                   help="the board's MAVLink stack: the project's (default) or MAVSDK's in the autopilot "
                        "role (PyPI mavsdk; no signing, no downlink byte faults)")
    p.add_argument("--mavsdk-ignore-511", action="store_true",
                   help="with --stack mavsdk: never answer SET_MESSAGE_INTERVAL (MAVSDK's default)")
    p.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    return p.parse_args(list(argv))


def _mavsdk_link(args: argparse.Namespace, cfg: MavlinkConfig, key: bytes | None, faults: LinkFaults) -> Any:
    """The board's link through MAVSDK (:mod:`.mavsdk_board`); what it cannot do is refused in one line."""
    from .mavsdk_board import MavsdkLink

    if key is not None:
        raise ValueError("--stack mavsdk cannot sign (MAVSDK's C++ core has no MAVLink 2 signing)")
    d = faults.downlink_channel()
    if faults.garbage_probability > 0.0 or d.active:
        raise ValueError("--stack mavsdk: downlink faults act on bytes, which MAVSDK encodes itself")
    return MavsdkLink(args.mavlink, cfg, ack_message_interval=not args.mavsdk_ignore_511)


def _burst(text: str):
    try:
        return parse_burst(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _outage(text: str):
    try:
        return parse_outage(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def faults_from_args(args: argparse.Namespace) -> LinkFaults:
    """The :class:`LinkFaults` of the command line (values already validated by argparse)."""
    down = ChannelFaults(duplicate_probability=args.duplicate, reorder_probability=args.reorder,
                         burst=args.burst, outages=tuple(args.outage))
    up = ChannelFaults(drop_probability=args.uplink_drop, delay_s=args.uplink_delay_ms / MS_PER_S,
                       duplicate_probability=args.uplink_duplicate, reorder_probability=args.uplink_reorder,
                       burst=args.uplink_burst, outages=tuple(args.uplink_outage))
    return LinkFaults(args.drop, args.delay_ms / MS_PER_S, args.garbage, downlink=down, uplink=up)


def build_world(cfg: MavlinkConfig, seed: int | None, scenario_path: str | Path | None
                ) -> tuple[PlantLike, SensorSuiteLike, FlightBoard, int]:
    """The real plant and sensor suite (imported lazily), the flight board's rules and the seed used.

    ``scenario_path`` None means scenario-free (landed at O, heading 0, seed default 0).
    """
    try:
        from borea_sim.mission.scenario import load_scenario
        from borea_sim.plant.dynamics import Plant
        from borea_sim.sensors.suite import SensorSuite
        from borea_sim.sim_config import load_sim_config
        from borea_sim.stack import build_board
    except ImportError as exc:
        raise ValueError(f"plant/sensor models not available: {exc}") from None
    sim = load_sim_config()
    position, yaw_rad = (0.0, 0.0, 0.0), 0.0
    if scenario_path is not None:
        scenario = load_scenario(scenario_path)
        position, yaw_rad = scenario.initial_position_m, math.radians(scenario.initial_yaw_deg)
        seed = scenario.seed if seed is None else seed
    seed = 0 if seed is None else seed
    timing = sim.gnc.timing
    plant = Plant(sim.vehicle, sim.environment, timing.plant_dt_s, seed)
    plant.reset(position, yaw_rad)
    sensors = SensorSuite(sim.sensors, sim.site, timing.plant_dt_ns, seed, ideal=False)
    return plant, sensors, build_board(sim), seed


def main(argv: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """Entry point of ``borea vehicle-emulator``; returns the process exit status."""
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except ValueError as exc:
        print(f"borea vehicle-emulator: {exc}", file=sys.stderr)
        return 2
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        cfg = load_mavlink_config(args.config)
        key = load_signing_key(args.signing_key) if args.signing_key else None
        faults = faults_from_args(args)
        scenario = None if args.scenario_free else (args.scenario or config_dir() / DEFAULT_SCENARIO)
        plant, sensors, board, seed = build_world(cfg, args.seed, scenario)
        if args.stack == "mavsdk":
            link = _mavsdk_link(args, cfg, key, faults)
        else:
            link = MavLink.for_vehicle(args.mavlink, cfg, key)
            link.open()
    except (ConfigError, ValueError, LinkOpenError, RuntimeError) as exc:
        print(f"borea vehicle-emulator: {exc}", file=sys.stderr)
        return 2
    emulator = VehicleEmulator(link, plant, sensors, cfg, board, faults, seed=seed)
    if args.stack == "mavsdk":
        link.arm_rule = emulator.arm_flags
    # the board is its own computer; beside the graph on one machine it gets the graph's scheduling
    # (config/realtime.yaml, this thread), or a busy machine starves the "vehicle" (IMU silent)
    from borea_ros.realtime import describe_policy, elevate, load_realtime

    elevate(load_realtime().scheduling.for_vehicle())
    if args.stack == "mavsdk":
        link.share_scheduling()
    log.info("vehicle emulator on %s (stack %s, signed=%s, seed=%d, faults %s, scheduling %s)", args.mavlink,
             args.stack, getattr(link, "signed", False), seed, faults,
             describe_policy(threading.get_native_id()))
    try:
        emulator.run(realtime=True, duration_s=args.duration, stop=stop)
    except KeyboardInterrupt:
        log.info("interrupted")
    finally:
        link.close()
        log.info("counters: emulator %s link %s", emulator.counters, link.counters)
    return 0


if __name__ == "__main__":
    sys.exit(main())
