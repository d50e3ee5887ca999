"""Zenoh sessions of the link (mutual TLS, scouting off) and what Zenoh itself says about refused peers.

Both sides speak only ``tls/HOST:PORT`` with a certificate of the link's CA (``borea_ros.gcs.certs``):
the vehicle listens in ``peer`` mode with the access control of ``borea_msgs_schema.gcs_link``; a ground
station connects in ``client`` mode. Multicast and gossip scouting are off: nothing is discovered, a peer
must know the vehicle's address.

**Refusals Zenoh makes where Python cannot see them** — a TLS handshake that fails (no certificate,
another CA, expired) and a message the access control drops — are written by Zenoh's own log (Rust
``tracing``, to the process' stdout). :class:`ZenohVerdicts` reads that log from a pipe put in place of
fd 1 and turns the lines into counts (the gcs_bridge reports them on /borea/status); other lines go on
to the real stdout. The line formats are Zenoh 1.10's (``zenoh_link_tls::unicast`` WARN "invalid peer
certificate: …" / "peer sent no certificates"; ``…interceptor::access_control`` TRACE "… is unauthorized
to Put (ingress) on KEY", told apart from the evaluation burst Zenoh logs when a peer declares a key);
tests/test_gcs_link.py fails if a Zenoh release changes them.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import sys
import threading
from collections.abc import Callable
from pathlib import Path

__all__ = ["REFUSAL_REASONS", "ZenohVerdicts", "ground_config", "vehicle_config"]

#: Log filter of the vehicle: Zenoh's warnings, and the access control's verdicts (TRACE is its only
#: level; ~1 line per message on the link, read by one thread).
_VEHICLE_LOG = "warn,zenoh::net::routing::interceptor::access_control=trace"
#: TLS handshake refusals: our name of the reason ← the rustls error in Zenoh's WARN line.
REFUSAL_REASONS: tuple[tuple[str, str], ...] = (
    ("no_certificate", "peer sent no certificates"), ("expired", "certificate expired"),
    ("not_yet_valid", "not valid yet"), ("unknown_ca", "BadSignature"), ("unknown_ca", "UnknownIssuer"),
    ("no_tls", "tls handshake eof"))
#: Pipe buffer of the log (bytes): ~4000 lines of backlog before a line is dropped.
_PIPE_BYTES = 1 << 20
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_VERDICT = re.compile(r"is unauthorized to (?P<what>.+? \((?:ingress|egress)\)) on (?P<key>\S+)")
_CN = re.compile(r"CertCommonName\(([^)]*)\)")
#: In the evaluation burst of a declared key, the denied kinds that come just before each kind (Reply is
#: denied to everyone: the link serves no queries; Put is denied to an observer, allowed to a ground role).
_BURST_BEFORE = {"Put (ingress)": ("Reply (ingress)",),
                 "Delete (ingress)": ("Put (ingress)", "Reply (ingress)")}


def _tls(ca: Path, cert: Path, key: Path, listen: bool) -> dict:
    side = "listen" if listen else "connect"
    return {"root_ca_certificate": str(ca), "enable_mtls": True, f"{side}_private_key": str(key),
            f"{side}_certificate": str(cert), "verify_name_on_connect": True}


def _lease(lease_s: float) -> dict:
    return {"lease": int(lease_s * 1000), "keep_alive": 4}  # Zenoh's default: 4 keep-alives per lease


def vehicle_config(listen: str, ca: Path, cert: Path, key: Path, access_control: dict, lease_s: float):
    """The vehicle's session: listens on ``listen`` (``tls/ADDR:PORT``), mTLS, the access control."""
    import zenoh

    c = {"mode": "peer", "listen": {"endpoints": [listen]}, "connect": {"endpoints": []},
         "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
         "transport": {"link": {"tls": _tls(ca, cert, key, listen=True), "tx": _lease(lease_s)}},
         "access_control": access_control, "adminspace": {"enabled": False}}
    return zenoh.Config.from_json5(json.dumps(c))


def ground_config(endpoint: str, ca: Path, cert: Path, key: Path, timeout_s: float, lease_s: float = 3.0):
    """A ground station's session: a client of the vehicle at ``endpoint``; it reconnects by itself."""
    import zenoh

    c = {"mode": "client",
         "connect": {"endpoints": [endpoint], "timeout_ms": int(timeout_s * 1000), "exit_on_failure": True,
                     "retry": {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2.0}},
         "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
         "transport": {"link": {"tls": _tls(ca, cert, key, listen=False), "tx": _lease(lease_s)}}}
    return zenoh.Config.from_json5(json.dumps(c))


class ZenohVerdicts:
    """Reads Zenoh's log (fd 1 → a pipe) and calls ``on_refused(reason, line)`` for each refused TLS
    handshake and ``on_denied(common_name, key, what)`` for each message the access control dropped.

    Install once per process, before the first session opens (Zenoh's log subscriber is global).
    """

    def __init__(self, on_refused: Callable[[str, str], None],
                 on_denied: Callable[[str, str, str], None]) -> None:
        import zenoh

        self.on_refused, self.on_denied = on_refused, on_denied
        self._prev: tuple[str | None, str] = (None, "")
        self._out = os.dup(1)  # the real stdout: everything that is not a verdict goes on there
        r, w = os.pipe()
        with contextlib.suppress(OSError, AttributeError):  # room for bursts (Linux: up to 1 MiB)
            fcntl.fcntl(w, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
        # never block a Zenoh thread on its log: if this reader falls 1 MiB behind, lines are dropped
        os.set_blocking(w, False)
        sys.stdout.flush()
        os.dup2(w, 1)
        os.close(w)
        self._r = r
        self._thread = threading.Thread(target=self._read, name="zenoh-log", daemon=True)
        self._thread.start()
        os.environ.pop("RUST_LOG", None)  # our filter: the verdicts must be in the log
        zenoh.init_log_from_env_or(_VEHICLE_LOG)

    def _read(self) -> None:
        with os.fdopen(self._r, "rb", buffering=0) as pipe:
            buf = b""
            while True:
                chunk = pipe.read(65536)
                if not chunk:
                    return
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for raw in lines:
                    self._line(raw)

    def _line(self, raw: bytes) -> None:
        if b"access_control" in raw and b"unauthorized" not in raw:
            return  # an authorized verdict: one per message on the link, nothing to count or print
        text = _ANSI.sub("", raw.decode("utf-8", "replace"))
        if "access_control" in text:
            m = _VERDICT.search(text) if "unauthorized" in text else None
            if m:
                what, key = m.group("what"), m.group("key")
                # when a peer declares a key, the access control evaluates every kind of message on it
                # once, in a fixed order (... Reply, Put, Delete ...): those lines are not messages
                burst = self._prev[1] == key and self._prev[0] in _BURST_BEFORE.get(what, ())
                self._prev = (what, key)
                if what in ("Put (ingress)", "Delete (ingress)") and not burst:
                    cn = _CN.search(text)
                    self.on_denied(cn.group(1) if cn else "", key, what.split(" ")[0])
            return  # the authorized verdicts: one per message, not for the console
        if "zenoh_link_tls" in text and ("invalid peer certificate" in text
                                         or any(v in text for _, v in REFUSAL_REASONS)):
            reason = next((k for k, v in REFUSAL_REASONS if v in text), "other")
            self.on_refused(reason, text.split(": ", 1)[-1].split(". Hint")[0].strip())
            return
        if "Gossip is disabled" in text:
            return  # expected: scouting is off on purpose
        with contextlib.suppress(OSError):
            os.write(self._out, raw + b"\n")
