"""Node-graph and tool subcommands of ``borea`` (added by :func:`add_subcommands` from ``borea_ros.cli``).

``borea run sim``, ``borea setpoint X Y Z``, ``borea topics``, ``borea echo TOPIC``. Every command takes
``--domain-id`` (default ``$ROS_DOMAIN_ID``, else 0). Hardware commands (``run hw``, ``arm``,
``disarm``, ``vehicle-emulator``) have their place at the end of :func:`add_subcommands`.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from collections.abc import Callable
from pathlib import Path

from borea_ros.argtypes import domain_id, namespace, non_negative_int, positive_float

__all__ = ["add_subcommands", "cmd_arm", "cmd_run_hw", "cmd_run_sim", "cmd_setpoint",
           "send_setpoint"]



#: a take-off held by the pre-arm checks for less than this is not printed (power-up initialisation)
_PREARM_QUIET_S = 10.0


def print_flight_summary(s: dict, out: str | Path, header: str | None = None) -> None:
    """The accuracy lines of a flight's ``summary.json`` (``borea sim`` and ``borea run sim`` alike);
    ``header`` replaces the first line (the graph names its mode)."""
    tr, nav, me = s["tracking_error_m"], s["navigation_error_m"], s["model_error_m"]
    fmt = lambda v: " ".join(f"{x:7.3f}" for x in v)  # noqa: E731
    print(header or f"scenario {s['scenario']}  seed {s['seed']}  {s['duration_s']:.1f} s sim in "
          f"{s['wall_s']:.2f} s wall ({s['real_time_factor']:.0f}x real time)")
    print(f"  tracking error   rms [x y z] {fmt(tr['rms'])}  max {fmt(tr['max'])} m")
    print(f"  navigation error rms [x y z] {fmt(nav['rms'])}  max {fmt(nav['max'])} m")
    print(f"  model error      rms [x y z] {fmt(me['rms'])}  max {fmt(me['max'])} m")
    sat = 100 * s["rotor_saturation_fraction"]
    print(f"  max tilt {s['max_tilt_deg']:.1f} deg, rotor saturation {sat:.1f} %")
    env = s.get("wind_envelope") or {}
    if env.get("status") == "exceeded":
        print(f"  wind envelope EXCEEDED at t={env['first_t_s']:.1f} s: guidance gave up the mission and "
              "landed drifting (docs/gnc.md §8)")
    elif env.get("status") == "tilt_limited":
        print(f"  wind envelope: tilt demand limited from t={env['first_t_s']:.1f} s")
    events = s.get("supervisor_events") or []
    armed_at = [e["t_s"] for e in events if e["text"].startswith("pre-arm checks passed")]
    for e in events:
        # a refusal resolved within _PREARM_QUIET_S (navigation initialising at power-up) is not news
        resolved = e["text"].startswith("arming refused") and any(
            e["t_s"] <= t <= e["t_s"] + _PREARM_QUIET_S for t in armed_at)
        if (e["level"] != "INFO" or "touchdown" in e["text"]) and not resolved:
            print(f"  supervisor t={e['t_s']:6.2f} s {e['level']:5s} {e['text']}")
    for tg in s["targets"]:
        mark = "ok " if tg["reached"] else "MISS"
        print(f"  [{mark}] t={tg['t_s']:5.1f} s target {tg['target_m']} error {tg['error_m']:.3f} m")
    for td in (s.get("touchdowns") or {}).get("events", []):  # every ground contact after being airborne
        mark = "ok  " if td["within_limits"] else ("FALL" if td["free_fall"] else "HARD")
        print(f"  [{mark}] t={td['t_s']:5.1f} s touchdown at {td['vertical_speed_m_s']:.2f} m/s vertical, "
              f"{td['ground_speed_m_s']:.2f} m/s ground speed")
    print(f"  outputs in {out}")


def cmd_run_sim(args: argparse.Namespace) -> int:
    from borea_ros.runner import RunOptions, run_graph

    opts = RunOptions(out_dir=args.out, scenario=args.scenario, duration_s=args.duration, seed=args.seed,
                      realtime=args.realtime, ideal_sensors=args.ideal_sensors, domain_id=args.domain_id,
                      sensor_grade=args.sensors, controller=args.controller,
                      config_dir=args.config, show=not args.quiet, middleware=args.middleware,
                      namespace=args.namespace, gcs_link=args.gcs_link, gcs_certs=args.gcs_certs)
    code, run = run_graph(opts)
    s = getattr(run, "summary", None)
    if s is not None and not args.quiet:
        rtf = s.get("real_time_factor")
        header = (f"graph {s['mode']}: {s['duration_s']:.1f} s sim in {s['wall_s']:.2f} s wall"
                  + (f" ({rtf:.1f}x real time)" if rtf else ""))
        if "tracking_error_m" in s:  # a flight was logged (not a run without a scenario that logged nothing)
            print_flight_summary(s, args.out, header)
        else:
            print(f"{header}; outputs in {args.out}")
    return code


def send_setpoint(target: tuple[float, float, float], domain_id: int | None = None,
                  timeout_s: float | None = None, config_dir: str | None = None,
                  namespace: str | None = None, via: dict | None = None) -> tuple[int, str]:
    """Validate, publish one PointStamped on ``/borea/setpoint`` and wait for guidance's acknowledgement.

    Returns
    -------
    (code, message)
        0 accepted; 1 no guidance node answered within ``timeout_s`` (None: config/runner.yaml
        ``commands.setpoint_ack_timeout_s``); 2 rejected by guidance.

    Raises
    ------
    ValueError
        (``SetpointRejected``) the target fails the checks of config/gnc.yaml: nothing is published.
    """
    from borea_ros import convert
    from borea_ros.runner_config import load_runner_config
    from borea_ros.status_request import status_request
    from borea_sim.config import config_file
    from borea_sim.gnc_params import load_gnc
    from borea_sim.guidance.planner import validate_setpoint

    gnc = load_gnc(config_file("gnc.yaml", config_dir))
    waits = load_runner_config(config_file("runner.yaml", config_dir)).commands
    if timeout_s is None:
        timeout_s = waits.setpoint_ack_timeout_s
    target = validate_setpoint(target, gnc.guidance)
    ack: dict[str, str] = {}
    stamp = time.time_ns()

    def on_status(msg) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == "guidance" and values.get("setpoint_stamp_ns") == str(stamp):
                ack.update(values)

    def exchange(backend, pub, deadline: float) -> str | None:
        if not backend.spin_until(lambda: pub.matched_count >= 1, deadline):
            return f"no guidance node answered within {timeout_s:g} s (is `borea run sim` running?)"
        # The first matched reader may be another tool (e.g. the bag recorder) and guidance may match a
        # moment later: resend the same stamped setpoint until guidance acknowledges it (guidance applies
        # a given stamp once and only re-acknowledges repeats).
        msg = convert.setpoint_msg(stamp, target)
        while not ack and time.monotonic() < deadline:
            pub.publish(msg)
            backend.spin_until(lambda: bool(ack), min(deadline, time.monotonic() + waits.setpoint_resend_s))
        return None if ack else f"no guidance node answered within {timeout_s:g} s"

    error = status_request("borea_setpoint", domain_id, namespace, "/borea/setpoint", on_status,
                           timeout_s, exchange, via=via)
    if error:
        return 1, error
    result = ack.get("setpoint_result", "")
    if result != "accepted":
        return 2, f"guidance {result}"
    return 0, f"setpoint ({target[0]:g}, {target[1]:g}, {target[2]:g}) accepted by guidance"


def cmd_setpoint(args: argparse.Namespace) -> int:
    code, message = send_setpoint((args.x, args.y, args.z), args.domain_id, config_dir=args.config,
                                  namespace=args.namespace, via=link_choice(args))
    print(message if code == 0 else f"borea: error: {message}", file=sys.stdout if code == 0 else sys.stderr)
    return code


def link_choice(args: argparse.Namespace) -> dict | None:
    """``--via`` / ``--certs`` / ``--identity`` → the ``open_ground_link`` arguments (None: the DDS graph)."""
    via = getattr(args, "via", None)
    if not via:
        return None
    return {"via": via, "certs": getattr(args, "certs", None), "identity": getattr(args, "identity", None)}


def cmd_topics(args: argparse.Namespace) -> int:
    if link_choice(args):
        from borea_ros.gcs.ground_cli import list_link_topics

        return list_link_topics(link_choice(args))
    from borea_ros.middleware.topic_tools import list_topics

    return list_topics(args.domain_id, include_hidden=args.all)


def cmd_echo(args: argparse.Namespace) -> int:
    from borea_ros.middleware.topic_tools import echo

    return echo(args.topic, count=args.count, domain_id=args.domain_id, timeout_s=args.timeout,
                namespace=args.namespace, via=link_choice(args))


def cmd_urdf(args: argparse.Namespace) -> int:
    """Write the vehicle's URDF (from config/vehicle.yaml) to ``--out`` or stdout."""
    from pathlib import Path

    from borea_ros.urdf import urdf_from_config

    text = urdf_from_config(args.config)
    if args.out:
        Path(args.out).write_text(text)
    else:
        sys.stdout.write(text)
    return 0


def cmd_run_hw(args: argparse.Namespace) -> int:
    from borea_ros.hw_runner import HwOptions, run_hw

    opts = HwOptions(mavlink_url=args.mavlink, signing_key=args.signing_key, out_dir=args.out,
                     domain_id=args.domain_id, config_dir=args.config, duration_s=args.duration,
                     show=not args.quiet, insecure=args.insecure, gcs_link=args.gcs_link,
                     gcs_certs=args.gcs_certs)
    code, run = run_hw(opts)
    s = getattr(run, "summary", None)
    if s is not None and not args.quiet:
        print(f"hw run: {s['wall_s']:.1f} s, {s['control_ticks']} control ticks; outputs in {args.out}")
    return code


def cmd_arm(args: argparse.Namespace) -> int:
    from borea_ros.hw_runner import send_arm

    code, message = send_arm(args.arm, args.domain_id, args.timeout, force=getattr(args, "force", False),
                             progress=lambda line: print(line, file=sys.stderr, flush=True),
                             namespace=args.namespace, via=link_choice(args))
    print(message if code == 0 else f"borea: error: {message}", file=sys.stdout if code == 0 else sys.stderr)
    return code


def _not_available(what: str) -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        print(f"borea: {what} is not available in this build", file=sys.stderr)
        return 2
    return run


def _emulator_main(args: argparse.Namespace) -> int:
    from borea_ros.mavlink import emulator_cli

    return emulator_cli.main(args.rest)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register the graph and tool commands on ``borea``'s subparsers (types from ``borea_ros.cli``)."""

    def gcs_link(p: argparse.ArgumentParser) -> None:
        p.add_argument("--gcs-link", metavar="tls/ADDR:PORT",
                       help="also start the authenticated ground-station link (gcs_bridge) listening there")
        p.add_argument("--gcs-certs", metavar="DIR",
                       help="the vehicle's link certificates (ca.pem, vehicle.pem/.key; default "
                            "config/ros/gcs_bridge.yaml certs_dir)")

    def via(p: argparse.ArgumentParser) -> None:
        p.add_argument("--via", metavar="tls/HOST:PORT|FILE",
                       help="over the authenticated ground link to the vehicle, not the local DDS graph")
        p.add_argument("--certs", metavar="DIR",
                       help="this station's certificates (default: $BOREA_CERTS, else config/gcs.yaml "
                            "ground.certs_dir)")
        p.add_argument("--identity", metavar="NAME",
                       help="certificate file stem in --certs (default: config/gcs.yaml ground.identity)")

    def domain(p: argparse.ArgumentParser, ns: bool = True) -> None:
        p.add_argument("--domain-id", type=domain_id, default=None,
                       help="ROS domain id (default: $ROS_DOMAIN_ID, else 0)")
        if ns:
            p.add_argument("--namespace", type=namespace, default=None,
                           help="ROS namespace of the vehicle (uav1): two vehicles share one domain")

    run = sub.add_parser("run", help="run the ROS 2 node graph (sim) or the vehicle link (hw)")
    run_sub = run.add_subparsers(dest="target", required=True, metavar="TARGET")
    s = run_sub.add_parser("sim", help="every node its own process; lockstep sim time unless --realtime")
    s.add_argument("--scenario", help="scenario YAML (default: none, wait landed at O for setpoints)")
    s.add_argument("--realtime", action="store_true", help="pace the plant by the wall clock")
    s.add_argument("--duration", type=positive_float,
                   help="seconds to fly (default: the scenario's, else forever)")
    s.add_argument("--out", default="out/graph",
                   help="output directory: bag/, log.csv, summary.json, figures")
    s.add_argument("--seed", type=non_negative_int, help="noise seed (default: the scenario's)")
    s.add_argument("--ideal-sensors", action="store_true", help="noise-free, bias-free sensors")
    s.add_argument("--sensors", default="rtk", metavar="GRADE",
                   help="sensor grade: rtk | gnss | paper (config/sensor_grades.yaml; default rtk)")
    s.add_argument("--controller", metavar="LAW",
                   help="control law: emc | pid (default: config/gnc.yaml control.law)")
    s.add_argument("--config", help="config directory (default: the repository's config/)")
    s.add_argument("-q", "--quiet", action="store_true", help="no live node status")
    s.add_argument("--middleware", metavar="SPEC",
                   help="dds | rclpy | auto for every node, or per node: navigation=rclpy,control=rclpy "
                        "(others: $BOREA_MIDDLEWARE, else dds; the runner's recorder is 'recorder')")
    domain(s)
    gcs_link(s)
    s.set_defaults(func=cmd_run_sim)
    # `borea run hw` (MAVLink bridge to the vehicle) is added here by the bridge part.
    hw = run_sub.add_parser("hw", help="run the graph against the vehicle over MAVLink")
    hw.add_argument("--mavlink", required=True, metavar="URL",
                    help="udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/X[,BAUD]")
    hw.add_argument("--signing-key", metavar="FILE", help="32-byte MAVLink 2 signing key file")
    hw.add_argument("--insecure", action="store_true",
                    help="allow an unsigned link on a non-loopback address (a warning is logged)")
    hw.add_argument("--out", default="out/hw", help="output directory: bag/, summary.json")
    hw.add_argument("--duration", type=positive_float, help="stop after S seconds (default: until Ctrl-C)")
    hw.add_argument("--config", help="config directory (default: the repository's config/)")
    hw.add_argument("-q", "--quiet", action="store_true", help="no live node status")
    domain(hw, ns=False)
    gcs_link(hw)
    hw.set_defaults(func=cmd_run_hw)

    sp = sub.add_parser("setpoint", help="send one target position (ENU, m) to the guidance node")
    sp.add_argument("x", type=float)
    sp.add_argument("y", type=float)
    sp.add_argument("z", type=float)
    sp.add_argument("--config", help="config directory (default: the repository's config/)")
    domain(sp)
    via(sp)
    sp.set_defaults(func=cmd_setpoint)

    t = sub.add_parser("topics", help="list the live topics and their types")
    t.add_argument("-a", "--all", action="store_true", help="include hidden/DDS-only topics")
    domain(t, ns=False)
    via(t)
    t.set_defaults(func=cmd_topics)

    u = sub.add_parser("urdf", help="print (or --out FILE) the vehicle URDF built from config/vehicle.yaml")
    u.add_argument("--config", help="config directory (default: the repository's config/)")
    u.add_argument("-o", "--out", help="write to this file instead of stdout")
    u.set_defaults(func=cmd_urdf)

    e = sub.add_parser("echo", help="print the messages of a topic")
    e.add_argument("topic")
    e.add_argument("--count", type=non_negative_int, help="stop after N messages")
    e.add_argument("--timeout", type=positive_float, help="give up after S seconds")
    domain(e)
    via(e)
    e.set_defaults(func=cmd_echo)

    from borea_ros.gcs.ground_cli import add_link_commands

    add_link_commands(sub, via)

    # --- hardware / MAVLink commands (bridge part): replace these stubs -----------------------------
    for name in ("arm", "disarm"):
        p = sub.add_parser(name, help=f"{name} the vehicle (bridge or plant_sim); exit 0 once acknowledged")
        p.add_argument("--timeout", type=positive_float, default=None,
                       help="seconds to wait for the acknowledgement (default: config/runner.yaml "
                            "commands.arm_timeout_s, 15)")
        if name == "disarm":
            p.add_argument("--force", action="store_true",
                           help="disarm even in flight (the motors stop: the vehicle falls); "
                                "MAV_CMD_COMPONENT_ARM_DISARM param2 = 21196")
        domain(p)
        via(p)
        p.set_defaults(func=cmd_arm, arm=name == "arm")
    if "vehicle-emulator" not in sub.choices:
        # found, not imported (pymavlink): `borea vehicle-emulator` is handed over by cli.main before parsing
        try:
            found = importlib.util.find_spec("borea_ros.mavlink.emulator_cli") is not None
        except ImportError:
            found = False
        ve = sub.add_parser("vehicle-emulator", help="Borea flight-board emulator on a MAVLink link",
                            add_help=not found)
        if found:
            ve.add_argument("rest", nargs=argparse.REMAINDER)
            ve.set_defaults(func=_emulator_main)
        else:
            ve.set_defaults(func=_not_available("`borea vehicle-emulator`"))
