"""``borea certs``, ``borea gcs`` and ``borea topics --via``: the link's own commands.

``borea certs DIR --vehicle-address ADDR``: the link's CA and the vehicle / ground / observer certificates
(``borea_ros.gcs.certs``); ``--issue ROLE [--label L]`` one more, ``--rotate STEM`` renews one (its old
subjectAltNames kept unless given), ``--show`` lists them with their expiry. Nothing is overwritten
without ``--force``.

``borea gcs --via tls/HOST:PORT``: the ground station's watch of the link. It *supervises* the link
(heartbeats: the vehicle's watchdog flies the failsafe when they stop) and prints, once a second, the
link state seen from here (``up`` while the vehicle's link status arrives, ``lost`` when it stops,
``connecting`` before), the vehicle's own link state, failsafe and stranger counts, and the estimate.
Ctrl-C (or ``--duration``) releases the link cleanly: no failsafe.
"""

from __future__ import annotations

import argparse
import datetime as dt
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["add_link_commands", "list_link_topics", "run_gcs"]


# --- borea certs ---------------------------------------------------------------------------------------
def cmd_certs(args: argparse.Namespace) -> int:
    from cryptography import x509

    from borea_ros.gcs import certs as link_certs
    from borea_ros.gcs.config import load_gcs_config

    cfg = load_gcs_config(args.link_config)
    folder = Path(args.dir)
    if args.days is not None and args.days < 1:
        raise link_certs.CertError(f"--days {args.days}: a certificate must be valid for at least one day")
    days = args.days or cfg.certs.valid_days
    if args.show:
        return _show(folder)
    if args.rotate:
        stem = args.rotate
        old = folder / f"{stem}.pem"
        cert = link_certs.load_certificate(old)
        cn = cert.subject.get_attributes_for_oid(x509.oid.NameOID.COMMON_NAME)[0].value
        role = link_certs.role_of_common_name(str(cn))
        if role is None:
            raise link_certs.CertError(f"{old}: common name {cn!r} carries no Borea role")
        label = str(cn)[len(f"borea-{role}"):].lstrip("-")
        names = args.address or _sans(cert)
        issued = link_certs.issue(folder, role, names, days, label=label, rotate=True, file_stem=stem)
        print(f"rotated {stem}: new key and certificate ({issued.common_name}, valid until "
              f"{issued.not_after:%Y-%m-%d}); the old pair is {stem}.pem.old / {stem}.key.old")
        print(f"  install {issued.cert.name} and {issued.key.name} where the old ones were, then restart "
              "that end")
        return 0
    ca_cert, _, created = link_certs.ensure_ca(folder, cfg.certs.ca_valid_days, force=args.force)
    print(("created" if created else "using") + f" the link CA {ca_cert} (its key ca.key stays on this "
          "machine)")
    if args.issue:
        todo = [(args.issue, args.label, args.address or [])]
    else:
        if not args.vehicle_address:
            raise link_certs.CertError("give the vehicle's address (--vehicle-address ADDR): its certificate "
                                       "must name the address or host name the ground station connects to")
        todo = [("vehicle", "", args.vehicle_address), ("ground", "", args.address or []),
                ("observer", "", args.address or [])]
    for role, label, names in todo:
        issued = link_certs.issue(folder, role, names, days, label=label, force=args.force)
        print(f"  {issued.cert.name} + {issued.key.name} (0600): {issued.common_name}, valid until "
              f"{issued.not_after:%Y-%m-%d}")
    print("vehicle: ca.pem vehicle.pem vehicle.key -> borea run ... --gcs-link tls/ADDR:PORT --gcs-certs DIR")
    print("ground station: ca.pem ground.pem ground.key -> borea ... --via tls/ADDR:PORT --certs DIR")
    return 0


def _sans(cert: Any) -> list[str]:
    from cryptography import x509

    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return []
    return [str(v) for v in san.get_values_for_type(x509.DNSName)] + [
        str(v) for v in san.get_values_for_type(x509.IPAddress)]


def _show(folder: Path) -> int:
    from cryptography import x509

    from borea_ros.gcs import certs as link_certs

    pems = sorted(folder.glob("*.pem"))
    if not pems:
        raise link_certs.CertError(f"{folder}: no certificates (borea certs {folder} --vehicle-address ADDR "
                                   "makes them)")
    now = dt.datetime.now(dt.UTC)
    for p in pems:
        cert = link_certs.load_certificate(p)
        cn = cert.subject.get_attributes_for_oid(x509.oid.NameOID.COMMON_NAME)[0].value
        left = (cert.not_valid_after_utc - now).days
        state = "EXPIRED" if left < 0 else f"{left} days left"
        print(f"{p.name:16s} {cn!s:28s} until {cert.not_valid_after_utc:%Y-%m-%d} ({state}) "
              f"{' '.join(_sans(cert))}")
    return 0


# --- borea topics --via ------------------------------------------------------------------------------------
def list_link_topics(via: dict, wait_s: float = 2.5) -> int:
    """The downlinked topics that carry data within ``wait_s``, ``name [type]``, sorted."""
    from borea_msgs_schema.gcs_link import DOWNLINK
    from borea_msgs_schema.topics import topic
    from borea_ros.gcs.ground import open_ground_link

    link = open_ground_link(**via)
    try:
        for r in DOWNLINK:
            link.create_raw_subscription(topic(r.topic), lambda d, t: None)
        link.spin_until(lambda: False, time.monotonic() + wait_s)
        for name in sorted(link.received):
            print(f"{name} [{topic(name).ros_type}]")
    finally:
        link.shutdown()
    return 0


# --- borea gcs -----------------------------------------------------------------------------------------
def run_gcs(via: dict, duration_s: float | None = None, out: Callable[[str], None] | None = None) -> int:
    """Supervise the link and print its state once a second (see the module docstring); exit code 0.

    The Zenoh client reconnects by itself; when the vehicle's status has not arrived for two leases, the
    session is opened again from scratch (a reconnect that found the vehicle still holding the dead
    session). The first open must succeed: a bad certificate or an unreachable vehicle is one line."""
    from borea_msgs_schema.topics import topic
    from borea_ros.gcs.ground import open_ground_link
    from borea_ros.gcs.heartbeat import encode_heartbeat

    out = out or (lambda line: print(line, flush=True))
    state: dict[str, Any] = {"bridge": None, "seen": None, "odom": None, "guidance": {}}
    stop = [False]

    def on_status(msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == "gcs_bridge":
                state["bridge"], state["seen"] = (st.message, values), time.monotonic()
            elif st.name == "guidance":
                state["guidance"] = values

    def on_odom(msg: Any) -> None:
        p = msg.pose.pose.position
        state["odom"] = (p.x, p.y, p.z)

    def connect() -> tuple[Any, Any]:
        link = open_ground_link(**via)
        link.create_subscription(topic("/borea/status"), on_status)
        link.create_subscription(topic("/borea/nav/odometry"), on_odom)
        return link, link.heartbeat_publisher()

    link, hb = connect()
    cfg = link.cfg.link
    previous = {s: signal.signal(s, lambda *_: stop.__setitem__(0, True))
                for s in (signal.SIGINT, signal.SIGTERM)}
    seq = 0
    try:
        start = time.monotonic()
        next_beat = next_line = last_open = start
        while not stop[0] and not (duration_s is not None and time.monotonic() - start >= duration_s):
            now = time.monotonic()
            if now >= next_beat:
                if not isinstance(link, _Closed):
                    hb.put(encode_heartbeat(seq, time.time_ns()))
                seq += 1
                next_beat = now + cfg.heartbeat_period_s
            seen = state["seen"]
            silent = now - (seen if seen is not None else last_open)
            if silent > 2 * cfg.lease_s and now - last_open > 2 * cfg.lease_s:
                last_open = now
                link.shutdown()
                try:
                    link, hb = connect()
                except ValueError as exc:
                    out(f"link lost | reconnecting: {exc}")
                    link = _Closed(link)
            if now >= next_line:
                next_line = now + 1.0
                here = ("connecting" if seen is None
                        else "up" if now - seen <= cfg.link_timeout_s else "lost")
                line = f"link {here}"
                if state["bridge"] is not None:
                    _, v = state["bridge"]
                    line += (f" | vehicle: link {v.get('link')} failsafe {v.get('failsafe')} strangers "
                             f"refused {v.get('strangers_refused')} commands denied "
                             f"{v.get('commands_denied')}")
                g = state["guidance"]
                if g:
                    line += f" | target {g.get('target_m')} phase {g.get('phase', '-')}"
                if state["odom"] is not None:
                    line += " | position " + " ".join(f"{c:.2f}" for c in state["odom"])
                out(line)
            link.spin_once(max(0.0, min(next_beat, next_line) - time.monotonic()))
        if not isinstance(link, _Closed):
            hb.put(encode_heartbeat(seq, time.time_ns(), release=True))
            time.sleep(0.1)  # let the release leave before the session closes
        out("link released")
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        link.shutdown()
    return 0


class _Closed:
    """Stands in for a link that could not be opened again yet (``run_gcs`` retries)."""

    def __init__(self, old: Any) -> None:
        self.cfg = old.cfg

    def spin_once(self, timeout_s: float) -> bool:
        time.sleep(timeout_s)
        return False

    def shutdown(self) -> None:
        pass


def cmd_gcs(args: argparse.Namespace) -> int:
    from borea_ros.commands import link_choice

    return run_gcs(link_choice(args), args.duration)


def add_link_commands(sub: argparse._SubParsersAction,
                      via: Callable[[argparse.ArgumentParser], None]) -> None:
    from borea_ros.argtypes import positive_float

    c = sub.add_parser("certs", help="make the ground link's CA and vehicle / ground / observer certificates")
    c.add_argument("dir", help="certificate folder (created 0700; keys 0600)")
    c.add_argument("--vehicle-address", action="append", metavar="ADDR|NAME",
                   help="address or host name the ground station connects to (repeatable; subjectAltName)")
    c.add_argument("--address", action="append", metavar="ADDR|NAME",
                   help="subjectAltName of the certificate(s) issued besides the vehicle's (repeatable)")
    c.add_argument("--issue", metavar="ROLE", help="issue one more certificate: vehicle | ground | observer")
    c.add_argument("--label", default="",
                   help="with --issue: common name borea-ROLE-LABEL, files ROLE-LABEL.*")
    c.add_argument("--rotate", metavar="STEM",
                   help="renew STEM.pem/.key (e.g. ground): the old pair is kept as *.old")
    c.add_argument("--days", type=int, help="validity in days (default config/gcs.yaml certs.valid_days)")
    c.add_argument("--show", action="store_true", help="list the certificates and their expiry")
    c.add_argument("--force", action="store_true", help="overwrite existing keys and certificates")
    c.add_argument("--link-config", help="link YAML (default config/gcs.yaml)")
    c.set_defaults(func=cmd_certs)

    g = sub.add_parser("gcs", help="ground station: supervise the link to the vehicle and show its state")
    g.add_argument("--duration", type=positive_float, help="stop (releasing the link) after S seconds")
    via(g)
    g.set_defaults(func=cmd_gcs)
