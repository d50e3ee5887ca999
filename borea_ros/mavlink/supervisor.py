"""GNC-side link supervision as a pure state machine (no I/O, no clock): ``update(now_s, events)``.

What it decides (docs/mavlink.md, "Supervision"):

* **Link health** — healthy iff a vehicle HEARTBEAT arrived within ``heartbeat_timeout_s`` *and* an
  IMU sample within ``imu_stale_timeout_s`` of *watched* time: an :class:`OwnStall` event (the caller
  was not running for ``gap_s``: a stalled process or machine; GncLink sends it when two polls are more
  than ``own_stall_s`` apart) is no evidence that the vehicle went silent, so that time does not count
  (the frames of that time are still in the socket, or the vehicle really is silent and the next
  ``imu_stale_timeout_s`` of polling says so). On (re)contact it sends its own heartbeat at once and asks
  for the sensor streams (MAV_CMD_SET_MESSAGE_INTERVAL), one request outstanding at a time (the ACK
  names only the command, so it belongs to the one request in flight). A stream is *ok* once its request
  was ACCEPTED and the message was seen (:class:`MessagesSeen`); a lost ACK, a TEMPORARILY_REJECTED or
  a stream not seen ``stream_retry_s`` after its ACK (plus three intervals) is requested again, up to
  ``stream_retries`` times; a DENIED/UNSUPPORTED/FAILED answer or the retries used up make the stream
  ``denied``/``missing``: an ERROR naming the message (it recovers by itself if the message shows up).
  A stream whose requests were never acknowledged (all ``stream_retries`` used up) but whose message
  flows is ``unacked``: OK, not asked again, with a one-time note in :attr:`Supervisor.notes` (MAVSDK in
  the autopilot role never answers 511 by itself).
* **Arming state** — from the vehicle heartbeats (``base_mode`` bit 128) and, between heartbeats, from an
  accepted ARM/DISARM ACK.
* **Arm/disarm requests** — COMMAND_LONG 400 with ``confirmation`` 0, resent with ``confirmation``
  +1 every ``ack_timeout_s`` up to ``ack_retries`` times; outcome ``acked`` (MAV_RESULT_ACCEPTED),
  ``denied`` (any other final result; IN_PROGRESS only extends the wait; TEMPORARILY_REJECTED is retried
  like a lost ACK and becomes ``denied`` when the retries are used up), ``timeout``, ``refused`` (arming
  asked while the link stayed down for ``arm_link_wait_s``: an arm request while the link is down
  *waits* that long for it; nothing is sent meanwhile) or ``superseded`` (a newer request replaced it).
  Disarm is never refused or delayed.
* **Failsafe** — if the link becomes unhealthy while the vehicle is armed: ``cut`` (rotor commands
  replaced by zeros) or ``descend`` (control keeps flying, descending on its last estimate); a
  :class:`FailsafeRequest` (battery low: ``descend``) latches one too. Latched until the *operator*
  clears it: an arm request on a healthy link, or an accepted disarm request. A vehicle heartbeat never
  clears it (a spoofed or rebooted "disarmed" heartbeat must not hand control back). The mode is
  :class:`borea_sim.guidance.failsafe.FailsafeMode`, given by the caller (the bridge: config/gnc.yaml
  ``control.failsafe``, the one key).
* **Blind-flight bound** — under ``descend``, control flies on an estimate without measurements while
  the IMU is silent. After ``link.blind_descent_max_s`` of IMU silence the rotor commands stop
  (``rotors_allowed`` false, counted in ``blind_handovers``): the board's own fallback (docs/mavlink.md
  "The board's side") then flies from its IMU after its command timeout, instead of the GNC flying blind
  forever. When the IMU comes back, commands resume (the failsafe stays latched: control keeps
  descending).
* **Heartbeat pacing** — a ``SendHeartbeat`` action every ``heartbeat_period_s``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from borea_sim.guidance.failsafe import FailsafeMode

from .config import LinkParams, StreamIntervals
from .dialect import MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_SET_MESSAGE_INTERVAL
from .dialect import mavlink2 as m

__all__ = [
    "ERROR",
    "OK",
    "WARN",
    "AckSeen",
    "ArmOutcome",
    "ArmRequest",
    "FailsafeRequest",
    "HeartbeatSeen",
    "ImuSeen",
    "MessagesSeen",
    "OwnStall",
    "SendArmCommand",
    "SendHeartbeat",
    "SendMessageInterval",
    "Status",
    "Supervisor",
    "SupervisorOutput",
]

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR = 0, 1, 2

Outcome = Literal["acked", "denied", "timeout", "refused", "superseded"]
_BAD_OUTCOMES = ("denied", "timeout", "refused")


# -- events (inputs) -------------------------------------------------------------------------------
@dataclass(frozen=True)
class HeartbeatSeen:
    """A HEARTBEAT from the vehicle."""

    armed: bool


@dataclass(frozen=True)
class ImuSeen:
    """An IMU sample from the vehicle."""


@dataclass(frozen=True)
class OwnStall:
    """We (the caller) were not running for ``gap_s``: that time does not age the vehicle's streams."""

    gap_s: float


@dataclass(frozen=True)
class AckSeen:
    """A COMMAND_ACK from the vehicle."""

    command: int
    result: int


@dataclass(frozen=True)
class ArmRequest:
    """Control/operator asks to arm (True) or disarm (False)."""

    arm: bool
    force: bool = False  # disarm in flight (MAV_CMD 400 param2 = 21196)


@dataclass(frozen=True)
class MessagesSeen:
    """Names of the vehicle messages accepted since the last update (stream supervision)."""

    names: frozenset[str]


@dataclass(frozen=True)
class FailsafeRequest:
    """A condition outside the link (battery) asks for a failsafe; ``reason`` goes to the status."""

    mode: FailsafeMode
    reason: str


Event = HeartbeatSeen | ImuSeen | AckSeen | ArmRequest | MessagesSeen | FailsafeRequest | OwnStall


# -- actions (outputs) -----------------------------------------------------------------------------
@dataclass(frozen=True)
class SendHeartbeat:
    """Send our HEARTBEAT now."""


@dataclass(frozen=True)
class SendArmCommand:
    """Send COMMAND_LONG ARM_DISARM with this confirmation counter."""

    arm: bool
    confirmation: int
    force: bool = False


@dataclass(frozen=True)
class SendMessageInterval:
    """Send COMMAND_LONG SET_MESSAGE_INTERVAL for one stream."""

    message_name: str
    interval_s: float


@dataclass(frozen=True)
class ArmOutcome:
    """Final outcome of an arm/disarm request."""

    arm: bool
    outcome: Outcome
    attempts: int
    result: int | None = None


Action = SendHeartbeat | SendArmCommand | SendMessageInterval | ArmOutcome


@dataclass(frozen=True)
class SupervisorOutput:
    """Result of one :meth:`Supervisor.update`."""

    actions: tuple[Action, ...]
    link_healthy: bool
    vehicle_armed: bool
    failsafe: FailsafeMode
    rotors_allowed: bool


@dataclass(frozen=True)
class Status:
    """What goes into /borea/status (diagnostic_msgs/DiagnosticStatus: level, message, values)."""

    level: int
    message: str
    values: tuple[tuple[str, str], ...]


@dataclass
class _Pending:
    arm: bool
    attempts: int
    deadline_s: float
    last_result: int | None = None
    force: bool = False


@dataclass
class _Stream:
    """Supervision of one requested stream."""

    name: str
    interval_s: float
    state: Literal["pending", "requested", "acked", "ok", "unacked", "denied", "missing"] = "pending"
    attempts: int = 0
    due_s: float = 0.0            # next request (pending) / ACK deadline (requested) / seen deadline (acked)
    last_seen_s: float | None = None
    result: int | None = None


_STREAM_FINAL_DENY = (m.MAV_RESULT_DENIED, m.MAV_RESULT_UNSUPPORTED, m.MAV_RESULT_FAILED)
_SEEN_INTERVALS = 3.0     # a stream is "seen late" after its ACK by stream_retry_s + 3 intervals


class Supervisor:
    """The GNC end's link/arming/failsafe state machine (see module docstring).

    Parameters
    ----------
    link : LinkParams
        Timeouts, retries, heartbeat period, blind-flight bound.
    streams : StreamIntervals
        Stream intervals requested on (re)contact.
    failsafe : FailsafeMode
        CUT or DESCEND on link loss while armed (the bridge passes config/gnc.yaml
        ``control.failsafe``; the default is that key's default).
    """

    def __init__(self, link: LinkParams, streams: StreamIntervals,
                 failsafe: FailsafeMode = FailsafeMode.DESCEND) -> None:
        if failsafe == FailsafeMode.NONE:
            raise ValueError("the link failsafe mode must be cut or descend")
        self._p = link
        self._mode = FailsafeMode(failsafe)
        self._stream_intervals = streams.by_message_name()
        self._stream_alternative = streams.alternative
        self.streams: dict[str, _Stream] = {}
        self._last_hb: float | None = None
        self._last_imu: float | None = None
        self._last_hb_sent: float | None = None
        self._contact = False
        self._healthy = False
        self._was_healthy = False
        self._armed = False
        self._failsafe = FailsafeMode.NONE
        self._failsafe_reason = ""
        self._blind = False
        self._pending: _Pending | None = None
        self._arm_wait_until: float | None = None
        self._last_outcome: ArmOutcome | None = None
        self._now = 0.0
        #: one-time notes for the node log (a stream that flows unacknowledged); the caller drains them
        self.notes: list[str] = []
        self._noted: set[str] = set()
        self.counts: dict[str, int] = dict.fromkeys(
            ("heartbeats", "imu", "arm_commands_sent", "acked", "denied", "timeouts", "refused",
             "superseded", "stray_acks", "stream_requests", "stream_acks", "link_lost", "failsafes",
             "failsafes_cleared", "arm_waits", "blind_handovers", "own_stalls"), 0)

    # -- queries -------------------------------------------------------------------------------
    @property
    def link_healthy(self) -> bool:
        return self._healthy

    @property
    def vehicle_armed(self) -> bool:
        return self._armed

    @property
    def failsafe(self) -> FailsafeMode:
        return self._failsafe

    @property
    def arm_pending(self) -> bool:
        return self._pending is not None

    def _health(self, now_s: float) -> tuple[bool, bool]:
        hb_ok = self._last_hb is not None and now_s - self._last_hb <= self._p.heartbeat_timeout_s
        imu_ok = self._last_imu is not None and now_s - self._last_imu <= self._p.imu_stale_timeout_s
        return hb_ok, imu_ok

    # -- the state machine -----------------------------------------------------------------------
    def update(self, now_s: float, events: Iterable[Event] = ()) -> SupervisorOutput:
        """Advance to ``now_s`` (monotonic seconds) after ``events`` (in arrival order)."""
        self._now = now_s
        actions: list[Action] = []
        for ev in events:
            self._on_event(now_s, ev, actions)
        self._on_timers(now_s, actions)
        self._on_health(now_s)
        nominal = self._healthy and self._failsafe == FailsafeMode.NONE
        allowed = self._armed and (nominal or (self._failsafe == FailsafeMode.DESCEND and not self._blind))
        return SupervisorOutput(tuple(actions), self._healthy, self._armed, self._failsafe, allowed)

    def _on_event(self, now_s: float, ev: Event, actions: list[Action]) -> None:
        c = self.counts
        if isinstance(ev, OwnStall):  # time we did not watch does not age the vehicle's streams
            c["own_stalls"] += 1
            if self._last_hb is not None:
                self._last_hb += ev.gap_s
            if self._last_imu is not None:
                self._last_imu += ev.gap_s
        elif isinstance(ev, HeartbeatSeen):
            c["heartbeats"] += 1
            hb_ok, _ = self._health(now_s)
            self._last_hb = now_s
            if not self._contact or not hb_ok:
                self._contact = True
                actions.append(SendHeartbeat())  # let the vehicle know us at once (arming needs it)
                self._last_hb_sent = now_s
                self.streams = {name: _Stream(name, iv, due_s=now_s)
                                for name, iv in self._stream_intervals.items()}
            self._armed = ev.armed           # never clears a latched failsafe (the operator does)
        elif isinstance(ev, ImuSeen):
            c["imu"] += 1
            self._last_imu = now_s
        elif isinstance(ev, MessagesSeen):
            for name in ev.names:
                st = self.streams.get(name)
                if st is not None:
                    st.last_seen_s = now_s
                    if st.state in ("acked", "missing"):
                        st.state = "ok"
        elif isinstance(ev, AckSeen):
            self._on_ack(now_s, ev, actions)
        elif isinstance(ev, ArmRequest):
            self._on_request(now_s, ev, actions)
        elif isinstance(ev, FailsafeRequest) and (
                self._failsafe == FailsafeMode.NONE
                or (self._failsafe == FailsafeMode.DESCEND and ev.mode == FailsafeMode.CUT)):
            self._failsafe, self._failsafe_reason = ev.mode, ev.reason
            c["failsafes"] += 1

    def _on_ack(self, now_s: float, ev: AckSeen, actions: list[Action]) -> None:
        c = self.counts
        if ev.command == MAV_CMD_SET_MESSAGE_INTERVAL:
            c["stream_acks"] += 1
            self._on_stream_ack(now_s, ev.result)
            return
        if ev.command != MAV_CMD_COMPONENT_ARM_DISARM or self._pending is None:
            c["stray_acks"] += 1
            return
        p = self._pending
        if ev.result == m.MAV_RESULT_IN_PROGRESS:
            p.deadline_s = now_s + self._p.ack_timeout_s
            return
        if ev.result == m.MAV_RESULT_TEMPORARILY_REJECTED and p.attempts <= self._p.ack_retries:
            p.last_result = ev.result  # retried at the deadline like a lost ACK
            return
        if ev.result == m.MAV_RESULT_ACCEPTED:
            self._armed = p.arm
            if not p.arm:
                self._clear_failsafe()
            self._finish(actions, ArmOutcome(p.arm, "acked", p.attempts, ev.result), "acked")
        else:
            self._finish(actions, ArmOutcome(p.arm, "denied", p.attempts, ev.result), "denied")

    def _on_request(self, now_s: float, ev: ArmRequest, actions: list[Action]) -> None:
        if self._pending is not None:
            old = self._pending
            self._finish(actions, ArmOutcome(old.arm, "superseded", old.attempts), "superseded")
        self._arm_wait_until = None
        hb_ok, imu_ok = self._health(now_s)
        if ev.arm and not (hb_ok and imu_ok):
            if self._p.arm_link_wait_s <= 0.0:
                self._finish(actions, ArmOutcome(True, "refused", 0), "refused")
                return
            self._arm_wait_until = now_s + self._p.arm_link_wait_s  # sent once the link is up
            self.counts["arm_waits"] += 1
            return
        self._send_request(now_s, ev.arm, actions, ev.force)

    def _send_request(self, now_s: float, arm: bool, actions: list[Action], force: bool = False) -> None:
        if arm:
            self._clear_failsafe()            # the operator takes the vehicle back
        self._pending = _Pending(arm, 1, now_s + self._p.ack_timeout_s, force=force)
        actions.append(SendArmCommand(arm, 0, force))
        self.counts["arm_commands_sent"] += 1

    def _clear_failsafe(self) -> None:
        if self._failsafe != FailsafeMode.NONE:
            self._failsafe, self._failsafe_reason = FailsafeMode.NONE, ""
            self.counts["failsafes_cleared"] += 1

    @property
    def arm_waiting(self) -> bool:
        """An arm request is waiting for the link to come up."""
        return self._arm_wait_until is not None

    # -- streams ---------------------------------------------------------------------------------
    def _stream_in_flight(self) -> _Stream | None:
        return next((st for st in self.streams.values() if st.state == "requested"), None)

    def _on_stream_ack(self, now_s: float, result: int) -> None:
        st = self._stream_in_flight()
        if st is None:
            self.counts["stray_acks"] += 1
            return
        st.result = result
        if result == m.MAV_RESULT_ACCEPTED:
            seen_recently = st.last_seen_s is not None and now_s - st.last_seen_s <= self._seen_window(st)
            st.state = "ok" if seen_recently else "acked"
            st.due_s = now_s + self._seen_window(st)
        elif result in _STREAM_FINAL_DENY and (alt := self._stream_alternative(st.name)) is not None:
            self._replace_stream(st, alt, now_s, result)
        elif result in _STREAM_FINAL_DENY:
            st.state = "denied"
        else:                                  # TEMPORARILY_REJECTED, IN_PROGRESS...: ask again later
            self._stream_retry(st, now_s)

    def _replace_stream(self, st: _Stream, alt: str, now_s: float, result: int) -> None:
        """The vehicle denied ``st``: ask for its alternative (config ``imu_messages``) in its place."""
        self.streams = {(alt if k == st.name else k): (_Stream(alt, st.interval_s, due_s=now_s)
                                                       if k == st.name else v)
                        for k, v in self.streams.items()}
        self.notes.append(f"stream {st.name} denied by the vehicle (MAV_RESULT {result}): asking for {alt} "
                          "instead")

    def _seen_window(self, st: _Stream) -> float:
        return self._p.stream_retry_s + _SEEN_INTERVALS * st.interval_s

    def _flowing(self, st: _Stream, now_s: float) -> bool:
        return st.last_seen_s is not None and now_s - st.last_seen_s <= self._seen_window(st)

    def _stream_retry(self, st: _Stream, now_s: float) -> None:
        if st.attempts > self._p.stream_retries and st.result is None and self._flowing(st, now_s):
            st.state = "unacked"                       # never an ACK, but the data flows: 511 is ignored
            if st.name not in self._noted:
                self._noted.add(st.name)
                self.notes.append(f"stream {st.name} flows but its SET_MESSAGE_INTERVAL was never "
                                  f"acknowledged ({st.attempts} requests; the board does not answer "
                                  "MAV_CMD 511): it runs at the board's own rate")
        elif st.attempts > self._p.stream_retries:
            st.state = "missing"
        else:
            st.state, st.due_s = "pending", now_s + self._p.stream_retry_s

    def _stream_timers(self, now_s: float, actions: list[Action]) -> None:
        if not self._contact:
            return
        for st in self.streams.values():
            flowing = self._flowing(st, now_s)
            if st.state == "requested" and now_s >= st.due_s:
                self._stream_retry(st, now_s)          # ACK lost
            elif st.state == "acked" and now_s >= st.due_s:
                self._stream_retry(st, now_s)          # ACKed but the message never came
            elif st.state in ("ok", "unacked") and not flowing:
                st.attempts = 0                        # it stopped (vehicle reset?): ask again
                st.state, st.due_s = "pending", now_s
        if self._stream_in_flight() is not None:
            return
        for st in self.streams.values():
            if st.state == "pending" and now_s >= st.due_s:
                st.state, st.attempts = "requested", st.attempts + 1
                st.due_s = now_s + self._p.ack_timeout_s
                actions.append(SendMessageInterval(st.name, st.interval_s))
                self.counts["stream_requests"] += 1
                return

    def stream_problems(self) -> list[str]:
        """One line per denied or missing stream (ERROR on /borea/status)."""
        out = []
        for st in self.streams.values():
            if st.state == "denied":
                out.append(f"stream {st.name} denied by the vehicle (MAV_RESULT {st.result})")
            elif st.state == "missing":
                out.append(f"stream {st.name} missing after {st.attempts} request(s)")
        return out

    def _finish(self, actions: list[Action], outcome: ArmOutcome, key: str) -> None:
        actions.append(outcome)
        self._last_outcome = outcome
        self._pending = None
        self.counts[key] += 1

    def _on_timers(self, now_s: float, actions: list[Action]) -> None:
        if self._arm_wait_until is not None:
            hb_ok, imu_ok = self._health(now_s)
            if hb_ok and imu_ok:
                self._arm_wait_until = None
                self._send_request(now_s, True, actions)
            elif now_s >= self._arm_wait_until:
                self._arm_wait_until = None
                self._finish(actions, ArmOutcome(True, "refused", 0), "refused")
        self._stream_timers(now_s, actions)
        p = self._pending
        if p is not None and now_s >= p.deadline_s:
            if p.attempts <= self._p.ack_retries:
                actions.append(SendArmCommand(p.arm, p.attempts, p.force))  # confirmation = attempts so far
                p.attempts += 1
                p.deadline_s = now_s + self._p.ack_timeout_s
                self.counts["arm_commands_sent"] += 1
            elif p.last_result is not None:  # every answer was TEMPORARILY_REJECTED
                self._finish(actions, ArmOutcome(p.arm, "denied", p.attempts, p.last_result), "denied")
            else:
                self._finish(actions, ArmOutcome(p.arm, "timeout", p.attempts), "timeouts")
        period = self._p.heartbeat_period_s
        if self._last_hb_sent is None or now_s - self._last_hb_sent >= period:
            actions.append(SendHeartbeat())
            # keep a steady 1 Hz grid unless we fell a whole period behind
            late = self._last_hb_sent is not None and now_s - self._last_hb_sent < 2 * period
            self._last_hb_sent = self._last_hb_sent + period if late else now_s

    def _on_health(self, now_s: float) -> None:
        hb_ok, imu_ok = self._health(now_s)
        healthy = hb_ok and imu_ok
        if self._healthy and not healthy:
            self.counts["link_lost"] += 1
            if self._armed and self._failsafe == FailsafeMode.NONE:
                self._failsafe, self._failsafe_reason = self._mode, "link lost while armed"
                self.counts["failsafes"] += 1
        blind = (self._failsafe == FailsafeMode.DESCEND and self._last_imu is not None
                 and now_s - self._last_imu > self._p.blind_descent_max_s)
        if blind and not self._blind:
            self.counts["blind_handovers"] += 1
        self._blind = blind
        if not hb_ok:
            self._contact = False
        self._was_healthy = self._was_healthy or healthy
        self._healthy = healthy

    # -- status ------------------------------------------------------------------------------------
    def status(self, counters: Mapping[str, int] | None = None) -> Status:
        """Level (OK/WARN/ERROR), message and key/values for /borea/status."""
        hb_ok, _ = self._health(self._now)
        problems = self.stream_problems() if self._contact else []
        if self._failsafe != FailsafeMode.NONE and self._blind:
            blind_s = self._p.blind_descent_max_s
            level, msg = ERROR, (f"failsafe {self._failsafe.label}: IMU silent > {blind_s:g} s, rotor "
                                 "commands stopped: the board's own fallback flies")
        elif self._failsafe != FailsafeMode.NONE:
            level, msg = ERROR, f"failsafe {self._failsafe.label}: {self._failsafe_reason}"
        elif not self._healthy and self._armed:
            level, msg = ERROR, "link lost while armed"
        elif problems:
            level, msg = ERROR, "; ".join(problems)
        elif not self._healthy:
            if self._last_hb is None:
                what = "waiting for vehicle heartbeat"
            elif not hb_ok:
                what = "vehicle heartbeat lost"
            else:
                what = "IMU stream stale" if self._last_imu is not None else "waiting for IMU stream"
            if self._arm_wait_until is not None:
                what += f"; arm waits for the link (up to {self._p.arm_link_wait_s:g} s)"
            level, msg = WARN, what
        elif self._last_outcome is not None and self._last_outcome.outcome in _BAD_OUTCOMES:
            o = self._last_outcome
            level, msg = WARN, f"{'arm' if o.arm else 'disarm'} {o.outcome}"
        else:
            level, msg = OK, "armed" if self._armed else "link healthy, disarmed"
        values: list[tuple[str, str]] = [
            ("link_healthy", str(self._healthy).lower()), ("vehicle_armed", str(self._armed).lower()),
            ("failsafe", self._failsafe.label), ("failsafe_mode", self._mode.label),
            ("blind", str(self._blind).lower()),
            ("last_arm_outcome", self._last_outcome.outcome if self._last_outcome else "none"),
            ("arm_waiting", str(self._arm_wait_until is not None).lower()),
        ]
        values += [(f"stream.{st.name}", st.state) for st in self.streams.values()]
        values += [(k, str(v)) for k, v in self.counts.items()]
        if counters:
            values += [(k, str(v)) for k, v in counters.items()]
        return Status(level, msg, tuple(values))
