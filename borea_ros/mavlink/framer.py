"""Split received bytes into MAVLink 2 frames with bounded work per byte; nothing is decoded here.

pymavlink's own parser trusts the length byte of whatever follows a start marker: a corrupted or
truncated frame, or a garbage ``0xFD``, swallows the bytes of the good frames after it (and on UDP the
state even spills into the next datagram). The framer of round 1 instead tried a full pymavlink
decode at every marker and skipped one byte on failure: correct, but one 64 KB datagram of ``0xFE``
cost about a second (issue 10). This one is correct *and* bounded:

* only ``0xFD`` (MAVLink 2) starts a frame. MAVLink 1 frames (``0xFE``) are junk here: the Borea
  contract is MAVLink 2 (signing exists only there), so a ``0xFE`` run costs one ``find`` per datagram;
* a candidate must pass header checks that cost nothing per byte — incompat flags 0 or SIGNED, a
  message id the dialect knows, a payload length 1..the message's full length (MAVLink 2 truncates
  trailing zeros but never the first byte). For a large buffer these checks run vectorised (numpy)
  over every marker at once, so a ``0xFD`` run or random bytes cost a few array operations;
* a candidate that passes and is complete gets its CRC (CRC-16/MCRF4XX with the message's CRC_EXTRA,
  ``fastcrc``, a pymavlink dependency: ~0.4 µs a frame) checked; only CRC-valid frames leave the framer;
* after a valid frame the scan resumes behind it; after a failed candidate at the next marker: a good
  frame right after junk is still found;
* a UDP datagram is parsed on its own (``feed_datagram``): a candidate running past its end is junk and
  the datagram is counted ``truncated``; at most ``max_frames`` frames are taken from one datagram (the
  rest counted ``frames_capped``). A byte stream (TCP, serial) keeps an unfinished tail for the next
  read unless a later candidate in that tail is already a complete valid frame (then the tail start is
  junk and parsing moves on: no stall).

The framer returns :class:`RawFrame` (bytes + header fields); signing, source, address and decode are
the link's (:mod:`.link`), so a frame the link rejects is never unpacked.

Counters (shared dict, incremented in place): ``bad_data`` (junk runs: consecutive bytes that belong to
no valid frame), ``junk_bytes``, ``bad_crc`` (candidates that passed the header checks but not the CRC),
``truncated`` (datagrams holding a candidate that runs past their end), ``frames_capped``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from fastcrc import crc16

from .dialect import CRC_LEN, HEADER_LEN_V2, IFLAG_SIGNED, SIGNATURE_LEN, STX_V2, mavlink2

__all__ = ["FRAMER_COUNTER_KEYS", "Framer", "RawFrame"]

FRAMER_COUNTER_KEYS = ("bad_data", "junk_bytes", "bad_crc", "truncated", "frames_capped")

_ID_SPACE = 1 << 16          # every id of the dialect is < 65536 (the wire field has 24 bits)
_VECTOR_MIN_BYTES = 512      # below this a Python find() loop is cheaper than numpy's set-up


def _tables() -> tuple[np.ndarray, dict[int, int], dict[int, int]]:
    max_len = np.zeros(_ID_SPACE, dtype=np.int16)   # 0 = unknown id
    lengths: dict[int, int] = {}
    extras: dict[int, int] = {}
    for msgid, cls in mavlink2.mavlink_map.items():
        if msgid >= _ID_SPACE:  # pragma: no cover - not in pymavlink 2.4.x
            continue
        max_len[msgid] = cls.unpacker.size
        lengths[msgid] = cls.unpacker.size
        extras[msgid] = cls.crc_extra
    return max_len, lengths, extras


_MAX_LEN, _LENGTHS, _CRC_EXTRA = _tables()
_mcrf4xx = crc16.mcrf4xx


class RawFrame(NamedTuple):
    """One CRC-valid MAVLink 2 frame and its header fields (a tuple: cheap to build per frame)."""

    data: bytes
    msgid: int
    src_system: int
    src_component: int
    signed: bool


def _header_ok(buf: bytes | bytearray, i: int) -> bool:
    """Header checks of a candidate at ``i`` (at least a full header available)."""
    flags = buf[i + 2]
    if flags & ~IFLAG_SIGNED:
        return False
    msgid = buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16
    length = buf[i + 1]
    return 1 <= length <= _LENGTHS.get(msgid, 0)


def _candidates(buf: bytes | bytearray) -> list[int]:
    """Marker positions that pass the header checks, or whose header is not complete yet."""
    n = len(buf)
    if n < _VECTOR_MIN_BYTES:
        out: list[int] = []
        i = buf.find(STX_V2)
        while i >= 0:
            if i + HEADER_LEN_V2 > n or _header_ok(buf, i):
                out.append(i)
            i = buf.find(STX_V2, i + 1)
        return out
    a = np.frombuffer(buf, dtype=np.uint8)
    pos = np.flatnonzero(a == STX_V2)
    if pos.size == 0:
        return []
    tail = pos[pos + HEADER_LEN_V2 > n]          # header incomplete: the stream decides later
    p = pos[: pos.size - tail.size]
    p = p[a[p + 2] <= IFLAG_SIGNED]               # incompat flags 0 or SIGNED (a 0xFD run stops here)
    p = p[a[p + 9] == 0]                          # message id < 65536
    msgid = a[p + 7].astype(np.int64) | a[p + 8].astype(np.int64) << 8
    length = a[p + 1].astype(np.int16)
    p = p[(length >= 1) & (length <= _MAX_LEN[msgid])]
    return p.tolist() + tail.tolist()


def _valid_frame(buf: bytes | bytearray, i: int, n: int) -> RawFrame | bool | None:
    """The frame at ``i``: a RawFrame if complete and CRC-valid, False if the CRC fails, None if the
    buffer ends before the frame does."""
    if i + HEADER_LEN_V2 > n:
        return None
    length = buf[i + 1]
    signed = buf[i + 2] & IFLAG_SIGNED
    end = i + HEADER_LEN_V2 + length
    total = HEADER_LEN_V2 + length + CRC_LEN + (SIGNATURE_LEN if signed else 0)
    if i + total > n:
        return None
    msgid = buf[i + 7] | buf[i + 8] << 8 | buf[i + 9] << 16
    crc = _mcrf4xx(bytes((_CRC_EXTRA[msgid],)), _mcrf4xx(bytes(buf[i + 1:end])))
    if crc != buf[end] | buf[end + 1] << 8:
        return False
    return RawFrame(bytes(buf[i:i + total]), msgid, buf[i + 5], buf[i + 6], bool(signed))


class Framer:
    """Frame splitter (CRC-checked, not decoded); one instance per byte stream, or per link for datagrams.

    Parameters
    ----------
    counters : dict
        Shared counters (see the module docstring), incremented in place.
    max_frames : int
        Most frames taken from one datagram (or one stream chunk).
    """

    def __init__(self, counters: dict[str, int], max_frames: int = 1 << 30) -> None:
        self._counters = counters
        for k in FRAMER_COUNTER_KEYS:
            counters.setdefault(k, 0)
        self._max_frames = max_frames
        self._pending = bytearray()
        self._in_junk = False

    def reset(self) -> None:
        """Forget any partial frame (a new datagram, or a reconnected stream)."""
        self._pending = bytearray()
        self._in_junk = False

    def feed_datagram(self, data: bytes) -> list[RawFrame]:
        """Parse one UDP datagram on its own (no state shared with other datagrams)."""
        self._in_junk = False
        frames, _ = self._scan(data, final=True)
        self._in_junk = False
        return frames

    def feed_stream(self, data: bytes) -> list[RawFrame]:
        """Parse the next chunk of a byte stream; an unfinished frame is kept for the next call."""
        self._pending += data
        frames, used = self._scan(self._pending, final=False)
        del self._pending[:used]
        return frames

    # -- internals ---------------------------------------------------------------------------
    def _junk(self, nbytes: int) -> None:
        if nbytes <= 0:
            return
        self._counters["junk_bytes"] += nbytes
        if not self._in_junk:
            self._counters["bad_data"] += 1
            self._in_junk = True

    def _scan(self, buf: bytes | bytearray, final: bool) -> tuple[list[RawFrame], int]:
        out: list[RawFrame] = []
        n = len(buf)
        pos = 0                       # bytes before pos are consumed (frames or junk)
        truncated = False
        cands = _candidates(buf)
        for k, i in enumerate(cands):
            if i < pos:               # inside a frame already taken
                continue
            frame = _valid_frame(buf, i, n)
            if frame is None:         # runs past the end of what we have
                if final:
                    truncated = True
                    continue
                if any(_valid_frame(buf, j, n) for j in cands[k + 1:]):
                    continue          # a later complete frame: this tail start is junk
                self._junk(i - pos)
                return out, i         # keep the unfinished candidate for the next read
            if frame is False:
                self._counters["bad_crc"] += 1
                continue
            if len(out) >= self._max_frames:
                self._counters["frames_capped"] += 1
                break
            self._junk(i - pos)
            out.append(frame)
            self._in_junk = False
            pos = i + len(frame.data)
        if truncated:
            self._counters["truncated"] += 1
        self._junk(n - pos)           # what is left holds no candidate: junk (a stream keeps nothing)
        return out, n
