"""The raw MAVLink link recorded as a ``.tlog``: what MAVLink users analyse after a flight.

Format (the one QGroundControl, MAVProxy and pymavlink's ``mavlogfile`` use): every frame is preceded
by its receive/send time, a big-endian uint64 of microseconds since the Unix epoch. No header. pymavlink
reads it with ``mavutil.mavlink_connection("x.tlog")`` (and ``mavlogdump.py``, MAVExplorer).

:class:`TlogWriter` gets every CRC-valid frame the link received — accepted *and* rejected (foreign
source, wrong address, bad signature, implausible content...) — and every frame it sent; junk bytes
that form no frame are counted by the link, not recorded. Writes are buffered (flushed every
``flush_period_s``) and thread-safe (the receive thread and the rotor-command path both write).
A write error closes the recorder with one log line; the link is never stopped by its recorder.
"""

from __future__ import annotations

import contextlib
import logging
import struct
import threading
import time
from pathlib import Path

__all__ = ["TlogWriter"]

log = logging.getLogger(__name__)
_STAMP = struct.Struct(">Q")
US_PER_S = 1_000_000


class TlogWriter:
    """Append-only ``.tlog`` recorder (see the module docstring)."""

    def __init__(self, path: str | Path, flush_period_s: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab", buffering=1 << 16)  # noqa: SIM115 - closed in close()
        self._lock = threading.Lock()
        self._flush_period_s = flush_period_s
        self._last_flush = time.monotonic()
        self.frames = 0

    def write(self, frame: bytes, t_us: int | None = None) -> None:
        """Record one frame at ``t_us`` (default: now)."""
        stamp = time.time_ns() // 1000 if t_us is None else int(t_us)
        with self._lock:
            if self._f is None:
                return
            try:
                self._f.write(_STAMP.pack(stamp) + frame)
                self.frames += 1
                now = time.monotonic()
                if now - self._last_flush >= self._flush_period_s:
                    self._f.flush()
                    self._last_flush = now
            except OSError as exc:
                log.error("tlog %s: %s; recording stopped", self.path, exc.strerror or exc)
                self._close()

    def _close(self) -> None:
        if self._f is not None:
            with contextlib.suppress(OSError):
                self._f.close()
            self._f = None

    def close(self) -> None:
        """Flush and close (idempotent)."""
        with self._lock:
            self._close()
