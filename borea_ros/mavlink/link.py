"""One MAVLink 2 link to one peer: open from a URL, send (signed), receive (verified, filtered, counted).

``MavLink`` never blocks in its constructor (it only parses the URL); :meth:`MavLink.open` opens the
transport (bounded by ``open_timeout_s``). Received bytes go through :class:`~.framer.Framer` (one
independent parse per UDP datagram, a persistent one for TCP/serial streams; CRC-checked, not decoded),
then, cheapest first, through

1. size and age: a datagram over ``max_datagram_bytes`` is dropped unparsed (``oversized``), and so is
   one that waited in the kernel longer than ``max_input_age_s`` (``stale_input``, enabled by
   :meth:`MavLink.shed_stale_input`: the bridge does): when input arrives faster than the bridge gets CPU
   for it, old datagrams are shed instead of queueing latency;
2. signing (if a key is set): unsigned, wrongly signed and replayed frames are dropped and counted;
3. the source filter: only frames from the configured peer (system, component; component 0 = any) pass;
4. address pinning (``udpin``): the address of the peer's first HEARTBEAT is pinned; frames under the
   peer's ids from any other address are dropped (``wrong_address``); frames before that heartbeat
   are dropped (``unpinned``). A new address is pinned (``repinned``) only by a heartbeat after the
   pinned one was silent for ``heartbeat_timeout_s``. Replies go to the pinned address only;
5. decode (pymavlink unpack; ``undecodable`` if it fails), then the destination filter: frames whose
   ``target_system``/``target_component`` name someone else are dropped (0 = broadcast is accepted).

Work per :meth:`MavLink.recv` is bounded: at most ``max_rx_bytes_per_poll`` bytes are read (the rest
waits in the kernel for the next call, ``rx_budget_hits``) and at most ``max_frames_per_datagram`` frames
are taken from one datagram (``frames_capped``). ``counters`` (a plain dict, for /borea/status) holds
every drop reason; nothing is dropped silently.

Threads: one thread receives; :meth:`send` (pack + write) may be called from any thread (it holds a
short transmit lock, never the receive path). A :class:`~.tlog.TlogWriter` given as ``tlog`` records
every CRC-valid frame received (accepted or not) and every frame sent.
"""

from __future__ import annotations

import threading
import time
from types import TracebackType
from typing import Any

from .config import LinkParams, MavlinkConfig, NodeId, SigningParams
from .dialect import mavlink2
from .framer import FRAMER_COUNTER_KEYS, Framer, RawFrame
from .signing import SigningState
from .transport import Address, Transport, make_transport, wait_readable
from .url import Endpoint, parse_url

__all__ = ["COUNTER_KEYS", "REJECT_KEYS", "MavLink"]

COUNTER_KEYS = (
    "rx_chunks", "rx_bytes", "rx_frames", "accepted", *FRAMER_COUNTER_KEYS, "oversized", "stale_input",
    "rx_budget_hits",
    "unsigned", "bad_signature", "replayed", "foreign_source", "unpinned", "wrong_address", "repinned",
    "undecodable", "not_for_us", "tx_frames", "tx_bytes", "tx_failed",
)
#: Counters of frames (or datagrams) received and dropped; their sum is what /borea/status calls rejected.
REJECT_KEYS = ("oversized", "stale_input", "bad_crc", "frames_capped", "unsigned", "bad_signature",
               "replayed", "foreign_source", "unpinned", "wrong_address", "undecodable", "not_for_us")
_HEARTBEAT_ID = 0


class MavLink:
    """A MAVLink 2 link (pymavlink v2.0 ``ardupilotmega`` dialect) to one peer.

    Parameters
    ----------
    url : str
        pymavlink-style connection string (see :mod:`.url`); invalid → ``ValueError`` (one line).
    own : NodeId
        Our system/component id (frames we send carry it).
    peer : NodeId
        The only source accepted (component 0 = any component of that system).
    params : LinkParams
        Timeouts and bounds (``open_timeout_s``, ``reconnect_period_s``, ``max_messages_per_recv``...).
    signing : SigningParams
        Timestamp policy and new-stream window.
    link_id : int
        Our outgoing signature link id.
    signing_key : bytes or None
        32-byte secret: sign outgoing frames and accept only correctly signed, fresh ones.
    tlog : TlogWriter or None
        Raw recorder of the link (``.tlog``, readable by pymavlink's log tools).
    """

    def __init__(self, url: str, *, own: NodeId, peer: NodeId, params: LinkParams, signing: SigningParams,
                 link_id: int, signing_key: bytes | None = None, tlog: Any = None) -> None:
        self.endpoint: Endpoint = parse_url(url, params.serial_default_baud)
        self.url = url
        self.own = own
        self.peer = peer
        self._params = params
        self._transport: Transport = make_transport(self.endpoint,
                                                    reconnect_period_s=params.reconnect_period_s)
        self.counters: dict[str, int] = dict.fromkeys(COUNTER_KEYS, 0)
        self._framer = Framer(self.counters, params.max_frames_per_datagram)
        self._decoder = mavlink2.MAVLink(None)  # no key: signatures are checked by SigningState
        self._decoder.robust_parsing = True
        self._tx_lock = threading.Lock()
        self.tlog = tlog
        self.pinned: Address | None = None
        self._pinned_seen = 0.0
        self._pin_timeout_s = params.heartbeat_timeout_s
        self._max_age_ns: int | None = None   # load shedding off unless shed_stale_input() (the bridge)
        self._mav = mavlink2.MAVLink(None, own.system_id, own.component_id)
        self._mav.robust_parsing = True
        self._signing: SigningState | None = None
        if signing_key is not None:
            self._signing = SigningState(signing_key, link_id, signing.timestamp_policy,
                                         signing.new_stream_window_s, self._mav.signing)
        self._open = False

    # -- construction helpers ------------------------------------------------------------------
    @classmethod
    def for_gnc(cls, url: str, cfg: MavlinkConfig, signing_key: bytes | None = None, tlog: Any = None
                ) -> MavLink:
        """The GNC (bridge) end: we are ``cfg.gnc``, the peer is ``cfg.vehicle``."""
        return cls(url, own=cfg.gnc, peer=cfg.vehicle, params=cfg.link, signing=cfg.signing,
                   link_id=cfg.signing.gnc_link_id, signing_key=signing_key, tlog=tlog)

    @classmethod
    def for_vehicle(cls, url: str, cfg: MavlinkConfig, signing_key: bytes | None = None) -> MavLink:
        """The vehicle (emulator) end: we are ``cfg.vehicle``, the peer is ``cfg.gnc``."""
        return cls(url, own=cfg.vehicle, peer=cfg.gnc, params=cfg.link, signing=cfg.signing,
                   link_id=cfg.signing.vehicle_link_id, signing_key=signing_key)

    # -- lifecycle -----------------------------------------------------------------------------
    def open(self) -> MavLink:
        """Open the transport (may block up to ``open_timeout_s``); raises ``LinkOpenError`` (OSError)."""
        if not self._open:
            self._transport.open(self._params.open_timeout_s)
            self._framer.reset()
            self._open = True
        return self

    def close(self) -> None:
        """Close the transport (idempotent)."""
        if self._open:
            self._transport.close()
            self._open = False

    def __enter__(self) -> MavLink:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._open

    @property
    def signed(self) -> bool:
        """True when a signing key is configured."""
        return self._signing is not None

    @property
    def local_address(self) -> tuple[str, int] | None:
        """Bound (host, port) of a socket transport, e.g. to learn an ephemeral ``udpin:...:0`` port."""
        return self._transport.local_address() if self._open else None

    def filenos(self) -> list[int]:
        """File descriptors to wait on for input (for an external select loop; may change on reconnect)."""
        return self._transport.filenos() if self._open else []

    @property
    def encoder(self) -> Any:
        """The pymavlink ``MAVLink`` object (for ``*_encode`` helpers; do not ``send`` through it)."""
        return self._mav

    def shed_stale_input(self, max_age_s: float) -> None:
        """Drop UDP datagrams that waited longer than ``max_age_s`` in the kernel, unparsed (a realtime
        consumer that fell behind sheds load instead of queueing latency; counted ``stale_input``)."""
        self._max_age_ns = round(max_age_s * 1e9)

    # -- sending -------------------------------------------------------------------------------
    def pack(self, msg: Any) -> bytes:
        """Serialise ``msg`` as our next frame (sequence number, signature) without sending it."""
        with self._tx_lock:
            return self._pack(msg)

    def _pack(self, msg: Any) -> bytes:
        if self._signing is not None:
            self._signing.before_send()
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        return buf

    def send_raw(self, data: bytes) -> bool:
        """Write already packed bytes; False (and ``tx_failed`` counted) if nothing could be sent."""
        with self._tx_lock:
            return self._write(data)

    def _write(self, data: bytes) -> bool:
        if not self._open:
            raise RuntimeError(f"MAVLink link {self.url} is not open")
        ok = self._transport.write(data)
        if ok:
            self.counters["tx_frames"] += 1
            self.counters["tx_bytes"] += len(data)
            if self.tlog is not None:
                self.tlog.write(data)
        else:
            self.counters["tx_failed"] += 1
        return ok

    def send(self, msg: Any) -> bool:
        """Pack and send one message (thread-safe: one short transmit lock)."""
        with self._tx_lock:
            return self._write(self._pack(msg))

    # -- receiving -----------------------------------------------------------------------------
    def recv(self, timeout_s: float = 0.0) -> list[Any]:
        """Accepted messages now available, waiting up to ``timeout_s`` for the first one.

        Returns at most ``max_messages_per_recv`` messages after reading at most
        ``max_rx_bytes_per_poll`` bytes; ``timeout_s = 0`` polls.
        """
        if not self._open:
            raise RuntimeError(f"MAVLink link {self.url} is not open")
        out = self._drain()
        if out or timeout_s <= 0.0:
            return out
        deadline = time.monotonic() + timeout_s
        while not out:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                break
            if wait_readable(self._transport.filenos(), remaining):
                out = self._drain()
        return out

    def _drain(self) -> list[Any]:
        out: list[Any] = []
        p = self._params
        used = 0
        datagram = self._transport.datagram
        if self._transport.reconnected():
            self._framer.reset()
        while len(out) < p.max_messages_per_recv:
            if used >= p.max_rx_bytes_per_poll:
                self.counters["rx_budget_hits"] += 1
                break
            chunks = self._transport.read()
            if not chunks:
                break
            now_ns = time.time_ns()
            for data, source, rx_ns in chunks:
                used += len(data)
                self.counters["rx_chunks"] += 1
                self.counters["rx_bytes"] += len(data)
                if datagram and len(data) > p.max_datagram_bytes:
                    self.counters["oversized"] += 1
                    continue
                if rx_ns is not None and self._max_age_ns is not None and now_ns - rx_ns > self._max_age_ns:
                    self.counters["stale_input"] += 1    # load shedding: we are behind; skip unparsed
                    continue
                frames = self._framer.feed_datagram(data) if datagram else self._framer.feed_stream(data)
                now = time.monotonic()
                for f in frames:
                    msg = self._accept(f, source, now)
                    if msg is not None:
                        out.append(msg)
        return out

    def _accept(self, f: RawFrame, source: Address | None, now: float) -> Any | None:
        c = self.counters
        c["rx_frames"] += 1
        if self.tlog is not None:
            self.tlog.write(f.data)
        if self._signing is not None:
            verdict = self._signing.verify(f.data, f.src_system, f.src_component)
            if verdict != "ok":
                c[verdict] += 1
                return None
        if f.src_system != self.peer.system_id or (
                self.peer.component_id != 0 and f.src_component != self.peer.component_id):
            c["foreign_source"] += 1
            return None
        if source is not None and not self._pinned_ok(f, source, now):
            return None
        try:
            msg = self._decoder.decode(bytearray(f.data))
        except Exception:  # pymavlink raises MAVError (or struct.error): never crash the link on input
            msg = None
        if msg is None or isinstance(msg, mavlink2.MAVLink_unknown) or msg.get_type() == "BAD_DATA":
            c["undecodable"] += 1
            return None
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.own.system_id) or tc not in (0, self.own.component_id):
            c["not_for_us"] += 1
            return None
        c["accepted"] += 1
        return msg

    def _pinned_ok(self, f: RawFrame, source: Address, now: float) -> bool:
        """Address pinning of a datagram link whose sources we see (``udpin``)."""
        c = self.counters
        if self.pinned is None or now - self._pinned_seen > self._pin_timeout_s:
            if f.msgid != _HEARTBEAT_ID:
                c["unpinned"] += 1
                return False
            if self.pinned is not None and source != self.pinned:
                c["repinned"] += 1
            self.pinned = source
            self._transport.note_peer(source)
        elif source != self.pinned:
            c["wrong_address"] += 1
            return False
        self._pinned_seen = now
        return True
