"""The ground station's heartbeat (link-only route ``link/heartbeat``): small JSON, checked on arrival.

``{"seq": n, "sent_ns": wall-clock ns, "mode": "supervise" | "release"}``. A supervising ground station
(``borea gcs``) sends one every ``heartbeat_period_s``; the vehicle's watchdog declares the link lost when
they stop for ``link_timeout_s``. ``release`` (the station quits cleanly) ends the supervision without a
failsafe. One-shot commands (``borea setpoint --via``) send none: they do not supervise the link.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

__all__ = ["Heartbeat", "decode_heartbeat", "encode_heartbeat"]

_MODES = ("supervise", "release")


@dataclass(frozen=True)
class Heartbeat:
    seq: int
    sent_ns: int
    mode: str


def encode_heartbeat(seq: int, sent_ns: int, release: bool = False) -> bytes:
    return json.dumps({"seq": seq, "sent_ns": sent_ns, "mode": _MODES[int(release)]}).encode()


def decode_heartbeat(data: bytes) -> Heartbeat:
    """Raises ValueError (one line) for anything but a well-formed heartbeat."""
    if len(data) > 256:
        raise ValueError(f"heartbeat of {len(data)} bytes (at most 256)")
    try:
        d = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ValueError("heartbeat is not JSON") from None
    if not isinstance(d, dict) or set(d) != {"seq", "sent_ns", "mode"} or d["mode"] not in _MODES or not all(
            isinstance(d[k], int) and not isinstance(d[k], bool) and d[k] >= 0 for k in ("seq", "sent_ns")):
        raise ValueError("malformed heartbeat")
    return Heartbeat(d["seq"], d["sent_ns"], d["mode"])
