"""gcs_bridge node: the vehicle's end of the authenticated ground-station link (Zenoh, mutual TLS).

The DDS graph stays on the vehicle (loopback only). This node is its one door to the ground: it listens on
``listen`` (``tls/ADDR:PORT``) with the vehicle's certificate (``certs_dir``/``identity``.pem) and carries
exactly the routes of ``borea_msgs_schema.gcs_link`` — which Zenoh's access control enforces per
certificate role, so a valid *observer* certificate receives telemetry and cannot command:

- **uplink** (``ground`` role only): every command is checked as the graph checks it before it is
  published on the graph (setpoints: ``borea_sim.guidance.planner.validate_setpoint``, the guidance
  node's own check; arm requests: decoded, the board decides); junk and refusals are counted, logged at
  WARN and never reach the graph;
- **downlink**: the telemetry routes, the 50 Hz streams thinned to their route's ``max_rate_hz``.

**Strangers** are counted and reported on ``/borea/status`` (values ``strangers_refused``,
``refused_<reason>``, ``commands_denied``, ``rejected_peers``, ``last_stranger``): TLS handshakes Zenoh
refused (no certificate, another CA, expired) and messages its access control dropped, both read from
Zenoh's own verdicts (``borea_ros.gcs.zenoh_link.ZenohVerdicts``), and sessions whose certificate (of
this CA) carries no role here.

**Link state** (``link`` value): ``waiting`` (no ground station supervises), ``up``, ``lost``. A supervising
ground station (``borea gcs``) heartbeats; after ``link_timeout_s`` without one the link is lost and
:meth:`GcsBridgeNode.engage_link_failsafe` flies what the supervisor's rule
``borea_sim.supervisor.link_loss.link_loss_target`` decides (hold, then land / return / keep holding:
config/gcs.yaml ``vehicle.failsafe``). When heartbeats return the link is up again (no restart); the vehicle
keeps its failsafe target until the operator sends a new command.
"""

from __future__ import annotations

import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from borea_msgs_schema import cdr
from borea_msgs_schema.gcs_link import DOWNLINK, UPLINK, LinkRoute, access_rules
from borea_msgs_schema.idl.borea_msgs import ArmCommand
from borea_msgs_schema.idl.diagnostic_msgs import DiagnosticArray
from borea_msgs_schema.idl.geometry_msgs import PointStamped
from borea_msgs_schema.topics import FRAME_LOCAL, topic
from borea_ros import convert
from borea_ros.gcs.certs import check_certificate
from borea_ros.gcs.config import load_gcs_config, parse_endpoint
from borea_ros.gcs.heartbeat import decode_heartbeat
from borea_ros.node import OK, WARN, BoreaNode, run_node
from borea_ros.params import NodeParams
from borea_sim.gnc_params import load_gnc
from borea_sim.guidance.planner import SetpointRejected, clamp_to_envelope, validate_setpoint
from borea_sim.supervisor.link_loss import link_loss_target

__all__ = ["GcsBridgeNode", "GcsBridgeParams", "main"]

_ODOMETRY = "/borea/nav/odometry"


@dataclass(frozen=True, kw_only=True)
class GcsBridgeParams(NodeParams):
    """``listen`` (``tls/ADDR:PORT``), ``certs_dir`` (``ca.pem`` + ``<identity>.pem/.key``), ``identity``
    (the vehicle certificate's file stem), ``link_config`` ("" = gcs.yaml of the config folder)."""

    listen: str
    certs_dir: str
    identity: str
    link_config: str

    param_docs: ClassVar[dict[str, str]] = {
        "listen": "ground link endpoint tls/ADDR:PORT (the vehicle's radio/Wi-Fi address)",
        "certs_dir": "folder with ca.pem and the vehicle's <identity>.pem/.key (borea certs)",
        "identity": "file stem of the vehicle's certificate in certs_dir",
        "link_config": "link YAML; '' = gcs.yaml of the config folder",
    }


def _power_of_ten(n: int) -> bool:
    return n > 0 and str(n).rstrip("0") == "1"


_VERDICTS: list = []  # the process' one ZenohVerdicts (Zenoh's log subscriber is global)


class GcsBridgeNode(BoreaNode):
    params_type = GcsBridgeParams
    hardware_id = "gcs_link"

    def __init__(self, name, backend, params) -> None:
        import zenoh

        super().__init__(name, backend, params)
        cfg_dir = params.config_path()
        self.link = load_gcs_config(params.link_config or cfg_dir / "gcs.yaml")
        self.guidance = load_gnc(cfg_dir / "gnc.yaml").guidance
        if not params.listen:
            raise ValueError("no ground-link endpoint: give listen:=tls/ADDR:PORT (borea run ... --gcs-link)")
        host, port = parse_endpoint(params.listen, self.link.link.port)
        self.endpoint = f"tls/{host}:{port}" if ":" not in host else f"tls/[{host}]:{port}"
        certs = Path(params.certs_dir or ".")
        ca, cert, key = certs / "ca.pem", certs / f"{params.identity}.pem", certs / f"{params.identity}.key"
        check_certificate(cert, ca, key)  # expired, another CA, wrong key, open key file: one line
        self.lock = threading.RLock()
        self.state = "waiting"
        self.last_hb: float | None = None    # monotonic time of the last supervising heartbeat
        self.lost_at: float | None = None    # monotonic time the link was declared lost
        self.onset_m: tuple[float, float, float] | None = None
        self.failsafe_phase = "none"
        self.failsafe_target: tuple[float, float, float] | None = None
        self.failsafe_stamp = 0
        self.failsafe_delay_s: float | None = None  # timeout expiry -> guidance acknowledged the failsafe
        self.link_losses = self.reconnects = 0
        self.refused: dict[str, int] = {}
        self.denied = self.forwarded = self.rejected_commands = self.rejected_peers = 0
        self.last_stranger = "none"
        self.sessions: dict[str, tuple[str, str]] = {}  # zid -> (role, common name)
        self.last_sent: dict[str, float] = {}
        self.last_odometry: bytes | None = None
        self.p_up = {r.topic: self.pub(r.topic) for r in UPLINK if r.graph_topic}
        for r in DOWNLINK:
            backend.create_raw_subscription(topic(r.topic), lambda d, _t, r=r: self.downlink(r, d))
        self.message = f"ground link on {self.endpoint}: waiting for a ground station"
        self.publish_status()  # the status writers are created here, in the spin thread
        if not _VERDICTS:
            from borea_ros.gcs.zenoh_link import ZenohVerdicts

            _VERDICTS.append(ZenohVerdicts(lambda *a: None, lambda *a: None))
        _VERDICTS[0].on_refused, _VERDICTS[0].on_denied = self.on_refused, self.on_denied
        from borea_ros.gcs.zenoh_link import vehicle_config

        acl = access_rules(self.link.link.key_prefix, self.link.roles())
        try:
            self.session = zenoh.open(vehicle_config(self.endpoint, ca, cert, key, acl,
                                                     self.link.link.lease_s))
        except zenoh.ZError as exc:
            raise ValueError(f"cannot listen for the ground link on {self.endpoint}: "
                             f"{str(exc).split(' at ')[0]}") from None
        self.z_pub = {r.topic: self.session.declare_publisher(self.link.key(r.topic), express=True)
                      for r in DOWNLINK}
        self.z_sub = [self.session.declare_subscriber(self.link.key(r.topic),
                                                      lambda s, r=r: self.uplink(r, s)) for r in UPLINK]
        self.z_links = self.session.info.declare_link_events_listener(self.on_link, history=True)
        backend.create_timer(self.link.vehicle.watchdog_period_s, self.watchdog)
        self.log.info("ground link listening on %s (certificate %s)", self.endpoint, cert)

    # --- downlink: graph -> ground ------------------------------------------------------------------
    def downlink(self, route: LinkRoute, data: bytes) -> None:
        name = route.topic
        if name == _ODOMETRY:
            self.last_odometry = data
        if name == "/borea/status" and self.failsafe_stamp and self.failsafe_delay_s is None:
            self._check_failsafe_ack(data)
        if route.max_rate_hz is not None:
            now = time.monotonic()
            if now - self.last_sent.get(name, -1e9) < 1.0 / route.max_rate_hz:
                return
            self.last_sent[name] = now
        self.z_pub[name].put(data)

    # --- uplink: ground -> graph (a Zenoh thread) --------------------------------------------------
    def uplink(self, route: LinkRoute, sample) -> None:
        data = bytes(sample.payload.to_bytes())
        try:
            if route.check == "heartbeat":
                self.on_heartbeat(decode_heartbeat(data))
                return
            if route.check == "setpoint":
                msg = cdr.deserialize(data, PointStamped)
                if msg.header.frame_id not in ("", FRAME_LOCAL):
                    raise SetpointRejected(f"frame_id {msg.header.frame_id!r} is not '{FRAME_LOCAL}'")
                validate_setpoint((msg.point.x, msg.point.y, msg.point.z), self.guidance)
            elif route.check == "arm":
                cdr.deserialize(data, ArmCommand)
        except (ValueError, TypeError, IndexError, SetpointRejected) as exc:
            with self.lock:
                self.rejected_commands += 1
                n = self.rejected_commands
            reason = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
            self.log.warning("ground link: %s refused (%s); %d refused so far", route.topic, reason, n)
            self.publish_status()
            return
        self.p_up[route.topic].publish_cdr(data)
        with self.lock:
            self.forwarded += 1

    def on_heartbeat(self, hb) -> None:
        now = time.monotonic()
        with self.lock:
            if hb.mode == "release":
                self.last_hb, was = None, self.state
                self.state = "waiting"
                if was != "waiting":
                    self.log.info("ground station released the link: no supervision, no failsafe")
                    self._set_message()
                return
            self.last_hb = now
            if self.state == "up":
                return
            back = self.state == "lost"
            self.state = "up"
            if back:
                self.reconnects += 1
                self.log.warning("ground link back after %.1f s; the vehicle keeps its failsafe target "
                                 "(%s) until the operator commands", now - (self.lost_at or now),
                                 self.failsafe_phase)
            else:
                self.log.info("ground station supervises the link")
            self.lost_at = None
            self._set_message()
        self.publish_status()

    # --- the watchdog (spin thread) -----------------------------------------------------------------
    def watchdog(self) -> None:
        now = time.monotonic()
        timeout = self.link.link.link_timeout_s
        with self.lock:
            if self.state == "up" and self.last_hb is not None and now - self.last_hb > timeout:
                self.state, self.lost_at = "lost", self.last_hb + timeout
                self.link_losses += 1
                self.onset_m = self._position()
                self.failsafe_phase, self.failsafe_target = "none", None
                self.log.error("ground link LOST: no heartbeat for %.2f s; failsafe %s after %.1f s of hold",
                               now - self.last_hb, self.link.vehicle.failsafe.action,
                               self.link.vehicle.failsafe.hold_s)
            if self.state != "lost" or self.onset_m is None:
                if self.state == "lost" and self.onset_m is None:
                    self.onset_m = self._position()  # no estimate yet: wait for one
                return
            phase, target = link_loss_target(self.link.vehicle.failsafe, now - self.lost_at, self.onset_m,
                                             self._position() or self.onset_m)
        if (phase, target) != (self.failsafe_phase, self.failsafe_target):
            self.engage_link_failsafe(phase, target)

    def engage_link_failsafe(self, phase: str, target: tuple[float, float, float]) -> None:
        """Fly ``target`` for the link-loss ``phase``: the one place the link's failsafe reaches the graph
        (a setpoint the guidance node validates and flies, like any operator's)."""
        safe = validate_setpoint(clamp_to_envelope(target, self.guidance), self.guidance)
        stamp = time.time_ns()
        with self.lock:
            self.failsafe_phase, self.failsafe_target = phase, target
            self.failsafe_stamp, self.failsafe_delay_s = stamp, None
            self._set_message()
        self.p_up["/borea/setpoint"].publish(convert.setpoint_msg(stamp, safe))
        self.log.warning("ground link lost: failsafe %s -> target (%.2f, %.2f, %.2f)", phase, *safe)
        self.publish_status()

    def _check_failsafe_ack(self, data: bytes) -> None:
        for st in DiagnosticArray.deserialize(data).status:
            if st.name != "guidance":
                continue
            values = {kv.key: kv.value for kv in st.values}
            if values.get("setpoint_stamp_ns") == str(self.failsafe_stamp) and self.lost_at is not None:
                self.failsafe_delay_s = time.monotonic() - self.lost_at
                self.log.warning("failsafe %s acknowledged by guidance %.3f s after the link timeout (%s)",
                                 self.failsafe_phase, self.failsafe_delay_s, values.get("setpoint_result"))

    def _position(self) -> tuple[float, float, float] | None:
        data = self.last_odometry
        if data is None:
            return None
        p = cdr.deserialize(data, topic(_ODOMETRY).idl_type).pose.pose.position
        return float(p.x), float(p.y), float(p.z)

    # --- strangers ----------------------------------------------------------------------------------
    def on_refused(self, reason: str, text: str) -> None:
        with self.lock:
            self.refused[reason] = n = self.refused.get(reason, 0) + 1
            self.last_stranger = f"TLS handshake refused ({reason}): {text}"[:200]
        if _power_of_ten(n):
            self.log.warning("stranger refused at the TLS handshake (%s: %s); %d such so far", reason, text,
                             n)
        self.publish_status()

    def on_denied(self, common_name: str, key: str, what: str) -> None:
        with self.lock:
            self.denied += 1
            n = self.denied
            self.last_stranger = f"{what} on {key} denied to {common_name or 'a peer'} (access control)"
        if _power_of_ten(n):
            self.log.warning("access control denied %s on %s to %s; %d denied so far", what, key,
                             common_name or "a peer", n)
        self.publish_status()

    def on_link(self, event) -> None:
        import zenoh

        link = event.link
        zid, cn = str(link.zid), link.auth_identifier or ""
        role = self.link.role_of(cn)
        with self.lock:
            if event.kind == zenoh.SampleKind.PUT:
                self.sessions[zid] = (role or "none", cn)
                if role is None or role == "vehicle":
                    self.rejected_peers += 1
                    self.last_stranger = f"session from {link.dst} with certificate {cn!r}: no role here"
            else:
                self.sessions.pop(zid, None)
        if event.kind == zenoh.SampleKind.PUT:
            if role in ("ground", "observer"):
                self.log.info("%s %s connected from %s", role, cn, link.dst)
            else:
                self.log.warning("peer %s from %s has a certificate of this CA but no role here: it may "
                                 "neither command nor watch", cn or "?", link.dst)
        self.publish_status()

    # --- status -------------------------------------------------------------------------------------
    def _set_message(self) -> None:
        if self.state == "lost":
            self.level = WARN
            self.message = f"ground link LOST: failsafe {self.failsafe_phase}"
        elif self.state == "up":
            self.level, self.message = OK, f"ground link up on {self.endpoint}"
        else:
            self.level, self.message = OK, f"ground link on {self.endpoint}: waiting for a ground station"

    def publish_status(self, *args, **kwargs) -> None:
        with self.lock:
            super().publish_status(*args, **kwargs)

    def status_values(self) -> dict[str, str]:
        roles = [r for r, _ in self.sessions.values()]
        refused = sum(self.refused.values())
        age = "none" if self.last_hb is None else f"{time.monotonic() - self.last_hb:.2f}"
        out = {"link": self.state, "endpoint": self.endpoint, "heartbeat_age_s": age,
               "ground_sessions": str(roles.count("ground")),
               "observer_sessions": str(roles.count("observer")),
               "strangers_refused": str(refused + self.rejected_peers),
               "rejected_peers": str(self.rejected_peers),
               "commands_denied": str(self.denied), "commands_forwarded": str(self.forwarded),
               "commands_rejected": str(self.rejected_commands), "link_losses": str(self.link_losses),
               "reconnects": str(self.reconnects), "failsafe": self.failsafe_phase,
               "last_stranger": self.last_stranger}
        for reason, n in sorted(self.refused.items()):
            out[f"refused_{reason}"] = str(n)
        if self.failsafe_delay_s is not None:
            out["failsafe_delay_s"] = f"{self.failsafe_delay_s:.3f}"
        return out

    def close(self) -> None:
        session = getattr(self, "session", None)
        if session is not None:
            try:
                session.close()
            except Exception as exc:  # closing on the way out: say it, do not mask the exit
                self.log.warning("ground link close: %s", exc)


def main(argv=None) -> int:
    return run_node(GcsBridgeNode, "gcs_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
