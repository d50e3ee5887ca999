"""The ground side of the link: what ``borea setpoint / arm / disarm / topics / echo --via`` and ``borea gcs``
use instead of the DDS graph.

:class:`GroundLink` is a Zenoh client of the vehicle (mutual TLS, this station's certificate) that offers
the part of the middleware ``Backend`` the CLI tools are written against (``create_subscription``,
``create_publisher``, ``spin_until``, ``shutdown``, ...), so ``borea setpoint --via tls/HOST:PORT`` runs the
very code of ``borea setpoint``: the same local validation, the same wait for guidance's acknowledgement
in ``/borea/status``. Only the routes of ``borea_msgs_schema.gcs_link`` exist here: subscribing to a topic
that is not downlinked, or publishing one that is not uplinked, is a one-line error. Callbacks run in the
thread that spins, one at a time (the backends' execution model); Zenoh's threads only queue samples.

``--via`` is ``tls/HOST:PORT`` (certificates from ``--certs DIR`` / ``$BOREA_CERTS`` / config/gcs.yaml
``ground.certs_dir``, identity ``--identity`` or ``ground.identity``), or a ground-link YAML file::

    endpoint: tls/192.168.1.10:7447
    certs_dir: /home/op/.borea/certs
    identity: ground

Bad input is one line: no such certificate, an expired one, a key that is not its own, an unreachable
vehicle, a handshake the vehicle refused.
"""

from __future__ import annotations

import logging
import os
import queue
import re
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from borea_msgs_schema import cdr
from borea_msgs_schema.gcs_link import DOWNLINK, HEARTBEAT, UPLINK
from borea_ros.gcs.certs import check_certificate
from borea_ros.gcs.config import GcsConfig, load_gcs_config, parse_endpoint
from borea_sim.config import ConfigError, load_yaml

__all__ = ["CERTS_ENV", "GroundEndpoint", "GroundLink", "open_ground_link", "resolve_via"]

#: Environment override of the ground station's certificate folder.
CERTS_ENV = "BOREA_CERTS"
_log = logging.getLogger("borea.gcs")


@dataclass(frozen=True)
class GroundEndpoint:
    endpoint: str
    host: str
    port: int
    certs_dir: Path
    identity: str


def resolve_via(via: str, certs: str | None = None, identity: str | None = None,
                config: GcsConfig | None = None) -> GroundEndpoint:
    """``--via`` (``tls/HOST:PORT`` or a ground-link YAML file) + ``--certs``/``--identity`` → the endpoint.

    Raises ValueError / ConfigError (one line)."""
    cfg = config or load_gcs_config()
    file_certs = file_identity = None
    text = str(via)
    if not text.startswith("tls/"):
        p = Path(text)
        if not p.is_file() and re.match(r"^[a-z]+/[^/]", text) and not p.parent.is_dir():
            parse_endpoint(text, cfg.link.port)  # e.g. udp/HOST:PORT: says tls/ is the only transport
        if not p.is_file():
            raise ValueError(f"--via {text!r}: neither tls/HOST:PORT nor a ground-link YAML file")
        data = load_yaml(p)
        if not isinstance(data, dict) or "endpoint" not in data or not set(data) <= {
                "endpoint", "certs_dir", "identity"}:
            raise ConfigError(f"{p}: expected endpoint: tls/HOST:PORT (and optional certs_dir, identity)")
        text = str(data["endpoint"])
        file_certs = data.get("certs_dir")
        if file_certs:
            file_certs = str((p.parent / os.path.expanduser(str(file_certs))).resolve())
        file_identity = data.get("identity")
    host, port = parse_endpoint(text, cfg.link.port)
    folder = certs or os.environ.get(CERTS_ENV) or file_certs or cfg.ground.certs_dir
    ident = identity or file_identity or cfg.ground.identity
    endpoint = f"tls/[{host}]:{port}" if ":" in host else f"tls/{host}:{port}"
    return GroundEndpoint(endpoint, host, port, Path(os.path.expanduser(str(folder))), str(ident))


class _LinkPublisher:
    def __init__(self, link: GroundLink, spec: Any, zpub: Any) -> None:
        self.spec, self._link, self._z = spec, link, zpub

    def publish(self, msg: Any) -> None:
        self._z.put(cdr.serialize(msg))

    def publish_cdr(self, data: bytes) -> None:
        self._z.put(bytes(data))

    @property
    def matched_count(self) -> int:
        """1 once the vehicle's subscriber is known here (the access control shows it to the ground role
        only)."""
        return int(bool(self._z.matching_status))


class GroundLink:
    """A ground station's Zenoh session to the vehicle (see the module docstring)."""

    def __init__(self, ep: GroundEndpoint, cfg: GcsConfig, session: Any, common_name: str = "") -> None:
        from borea_ros.gcs.certs import role_of_common_name

        self.ep, self.cfg, self.session = ep, cfg, session
        #: This station's certificate name and the role it carries (the vehicle decides; this only spares
        #: an observer a command that would never be answered)
        self.common_name, self.role = common_name, role_of_common_name(common_name)
        self.logger = _log
        self.namespace = "/"
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._entities: list[Any] = []
        self._shutdown = False
        self.received: dict[str, int] = {}
        self.bytes_received: dict[str, int] = {}

    # --- the Backend subset ---------------------------------------------------------------------------
    def _route(self, spec: Any, routes: tuple, what: str):
        r = next((r for r in routes if r.topic == spec.name), None)
        if r is None:
            allowed = ", ".join(x.topic for x in routes if x.graph_topic)
            raise ValueError(f"{spec.name} is not {what} on the ground link (allowed: {allowed})")
        return r

    def create_raw_subscription(self, spec: Any, callback: Callable[[bytes, int], None]) -> Any:
        self._route(spec, DOWNLINK, "downlinked")
        key = self.cfg.key(spec.name)

        def on_sample(sample: Any, name: str = spec.name) -> None:
            data = bytes(sample.payload.to_bytes())
            self.received[name] = self.received.get(name, 0) + 1
            self.bytes_received[name] = self.bytes_received.get(name, 0) + len(data)
            self._queue.put((callback, data, time.time_ns()))

        sub = self.session.declare_subscriber(key, on_sample)
        self._entities.append(sub)
        return sub

    def create_subscription(self, spec: Any, callback: Callable[[Any], None]) -> Any:
        idl = spec.idl_type
        return self.create_raw_subscription(spec, lambda data, _t: callback(cdr.deserialize(data, idl)))

    def create_publisher(self, spec: Any) -> _LinkPublisher:
        r = self._route(spec, UPLINK, "uplinked")
        if self.role not in r.roles:
            raise ValueError(f"this station's certificate ({self.common_name}) may watch, not command: "
                             f"{spec.name} is for {' / '.join(r.roles)} certificates")
        pub = self.session.declare_publisher(self.cfg.key(spec.name), express=True)
        self._entities.append(pub)
        return _LinkPublisher(self, spec, pub)

    def heartbeat_publisher(self) -> Any:
        pub = self.session.declare_publisher(self.cfg.key(HEARTBEAT), express=True)
        self._entities.append(pub)
        return pub

    def now_ns(self) -> int:
        return time.time_ns()

    def spin_once(self, timeout_s: float = 0.1) -> bool:
        try:
            cb, data, t = self._queue.get(timeout=max(0.0, timeout_s))
        except queue.Empty:
            return False
        cb(data, t)
        while True:  # everything else that is already here
            try:
                cb, data, t = self._queue.get_nowait()
            except queue.Empty:
                return True
            cb(data, t)

    def spin_until(self, done: Callable[[], bool], deadline: float, step_s: float = 0.05) -> bool:
        while not done() and not self._shutdown and (left := deadline - time.monotonic()) > 0.0:
            self.spin_once(min(step_s, left))
        return done()

    def spin(self, until: Callable[[], bool] | None = None) -> None:
        while not self._shutdown and not (until is not None and until()):
            self.spin_once(0.05)

    @property
    def is_shutdown(self) -> bool:
        return self._shutdown

    @property
    def connected(self) -> bool:
        """A Zenoh session to the vehicle is open now (the client reconnects by itself)."""
        try:
            return bool(list(self.session.info.peers_zid()) or list(self.session.info.routers_zid()))
        except Exception:  # a closed session
            return False

    def shutdown(self) -> None:
        if self._shutdown:
            return
        self._shutdown = True
        try:
            self.session.close()
        except Exception as exc:  # closing on the way out
            _log.debug("ground link close: %s", exc)


def open_ground_link(via: str, certs: str | None = None, identity: str | None = None,
                     link_config: str | None = None) -> GroundLink:
    """Check this station's certificate, reach the vehicle and open the session.

    Raises
    ------
    ValueError
        One line: bad endpoint or file, a certificate problem, the vehicle unreachable or refusing us.
    """
    import zenoh

    cfg = load_gcs_config(link_config)
    ep = resolve_via(via, certs, identity, cfg)
    d = ep.certs_dir
    ca, cert, key = d / "ca.pem", d / f"{ep.identity}.pem", d / f"{ep.identity}.key"
    own = check_certificate(cert, ca, key)
    timeout = cfg.link.connect_timeout_s
    try:
        session = zenoh.open(_ground_config(ep, ca, cert, key, timeout, cfg.link.lease_s))
    except zenoh.ZError:
        try:  # which of the two: nobody listens there, or the vehicle refused us
            with socket.create_connection((ep.host, ep.port), timeout=min(timeout, 2.0)):
                pass
        except OSError as exc:
            raise ValueError(f"the vehicle at {ep.endpoint} is unreachable: {exc.strerror or exc}") from None
        raise ValueError(f"the vehicle at {ep.endpoint} refused this station's TLS handshake or did not "
                         f"answer within {timeout:g} s (is {cert} signed by the vehicle's CA, and does the "
                         f"vehicle's certificate name {ep.host}?)") from None
    from cryptography.x509.oid import NameOID

    cn = own.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return GroundLink(ep, cfg, session, str(cn[0].value) if cn else "")


def _ground_config(ep: GroundEndpoint, ca: Path, cert: Path, key: Path, timeout: float, lease_s: float):
    from borea_ros.gcs.zenoh_link import ground_config

    return ground_config(ep.endpoint, ca, cert, key, timeout, lease_s)
