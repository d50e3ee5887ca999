"""The GNC end of the Borea MAVLink contract, middleware-free: what the ``mavlink_bridge`` node wraps.

``poll()`` receives, decodes (via :mod:`.convert`, stamps via :mod:`.timesync`), feeds the
:class:`~.supervisor.Supervisor` and executes its actions (heartbeat, arm commands, stream requests);
``send_rotors()`` forwards a :class:`~borea_sim.signals.RotorCommand` as #139 only when the supervisor
allows it (armed, link healthy, no ``cut`` failsafe) and sends zeros under a ``cut`` failsafe.
The node maps ``PollResult.samples`` to /borea/imu, /borea/mag, /borea/gps/fix, /borea/range,
/borea/battery, /borea/esc and ``status()`` to /borea/status; /borea/cmd/rotors to ``send_rotors``.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from borea_sim.signals import NS_PER_S, GpsSample, ImuSample, MagSample, RangeSample, RotorCommand

from . import commands, convert
from .config import MavlinkConfig
from .dialect import MSG_ID
from .link import REJECT_KEYS, MavLink
from .plausibility import implausible
from .samples import BatteryStateSample, EscSample
from .supervisor import (
    AckSeen,
    ArmOutcome,
    ArmRequest,
    Event,
    HeartbeatSeen,
    ImuSeen,
    MessagesSeen,
    SendArmCommand,
    SendHeartbeat,
    SendMessageInterval,
    Status,
    Supervisor,
    SupervisorOutput,
)
from .timesync import TimeSync

__all__ = ["GncLink", "PollResult", "Sample"]

log = logging.getLogger(__name__)

Sample = ImuSample | MagSample | GpsSample | RangeSample | BatteryStateSample | EscSample


@dataclass(frozen=True)
class PollResult:
    """What one :meth:`GncLink.poll` produced."""

    samples: tuple[Sample, ...]
    outcomes: tuple[ArmOutcome, ...]
    output: SupervisorOutput


class GncLink:
    """GNC-side link core.

    Threads: one thread calls :meth:`poll` (receive, supervise); :meth:`send_rotors` may be called
    from another (the rotor-command path): it reads the supervisor's last decision (one attribute read)
    and sends through the link's short transmit lock, so input handling never blocks it.
    :meth:`request_arm` may be called from any thread.

    Parameters
    ----------
    link : MavLink
        An (opened or not yet opened) link made with :meth:`MavLink.for_gnc`.
    cfg : MavlinkConfig
        Supervision, streams and time-sync parameters.
    monotonic_ns, stamp_clock_ns : callables
        Clock for timeouts (default ``time.monotonic_ns``) and clock of the stamps published to the
        graph (default ``time.time_ns``, the ROS system clock).
    """

    def __init__(self, link: MavLink, cfg: MavlinkConfig, *,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 stamp_clock_ns: Callable[[], int] = time.time_ns) -> None:
        self.link = link
        self._cfg = cfg
        self._mono = monotonic_ns
        self._stamp_clock = stamp_clock_ns
        self.supervisor = Supervisor(cfg.link, cfg.streams)
        self.timesync = TimeSync(cfg.time_sync.policy, round(cfg.time_sync.resync_threshold_s * NS_PER_S))
        self._requests: deque[ArmRequest] = deque()
        self._last = SupervisorOutput((), False, False, "none", False)
        self.counters: dict[str, int] = dict.fromkeys(
            ("ignored", "rejected", "implausible", "rotor_commands_sent", "rotor_zeros_sent",
             "rotor_commands_blocked"), 0)
        self.last_rejection = ""

    def _now_s(self) -> float:
        return self._mono() / NS_PER_S

    # -- API ---------------------------------------------------------------------------------------
    def request_arm(self, arm: bool) -> None:
        """Queue an arm (True) / disarm (False) request; it is sent by the next :meth:`poll`."""
        self._requests.append(ArmRequest(bool(arm)))

    def poll(self, timeout_s: float = 0.0) -> PollResult:
        """Receive and decode what arrived (waiting up to ``timeout_s``), supervise, act."""
        msgs = self.link.recv(timeout_s)
        local_ns = self._stamp_clock()
        events: list[Event] = []
        samples: list[tuple[Any, Sample]] = []
        seen: set[str] = set()
        for msg in msgs:
            seen.add(msg.get_type())
            try:
                self._decode(msg, local_ns, events, samples)
            except ValueError as exc:
                self.counters["rejected"] += 1
                self.last_rejection = f"{msg.get_type()}: {exc}"
                log.debug("rejected %s", self.last_rejection)
        good: list[Sample] = []
        for msg, s in samples:
            why = implausible(s, self._cfg.plausibility)
            if why is None:  # stamped only now: a rejected frame must not move the time sync
                good.append(dataclasses.replace(s, stamp_ns=self._stamp(msg, local_ns)))
                if isinstance(s, ImuSample):
                    events.append(ImuSeen())
            else:
                self.counters["implausible"] += 1
                self.last_rejection = why
                log.debug("implausible: %s", why)
        if seen:
            events.append(MessagesSeen(frozenset(seen)))
        while self._requests:
            events.append(self._requests.popleft())
        out = self.supervisor.update(self._now_s(), events)
        self._last = out
        for action in out.actions:
            self._act(action)
        outcomes = tuple(a for a in out.actions if isinstance(a, ArmOutcome))
        return PollResult(tuple(good), outcomes, out)

    def send_rotors(self, cmd: RotorCommand) -> bool:
        """Forward a rotor command as #139 if allowed; zeros under a ``cut`` failsafe. True if sent."""
        out = self._last
        target = self._cfg.vehicle
        if out.rotors_allowed and cmd.armed:
            self.link.send(convert.actuator_target_from_rotor(cmd, target))
            self.counters["rotor_commands_sent"] += 1
            return True
        if out.failsafe == "cut" and out.vehicle_armed:
            zero = RotorCommand(cmd.stamp_ns, np.zeros(4), np.zeros(4), False)
            self.link.send(convert.actuator_target_from_rotor(zero, target))
            self.counters["rotor_zeros_sent"] += 1
            return True
        self.counters["rotor_commands_blocked"] += 1
        return False

    @property
    def output(self) -> SupervisorOutput:
        """The supervisor's latest decision."""
        return self._last

    def status(self) -> Status:
        """/borea/status content: supervisor state + link and decode counters."""
        lc = self.link.counters
        counters = {f"link.{k}": v for k, v in lc.items()}
        counters.update({f"bridge.{k}": v for k, v in self.counters.items()})
        counters["rejected_total"] = (sum(lc[k] for k in REJECT_KEYS) + self.counters["rejected"]
                                      + self.counters["implausible"])
        counters["bridge.timesync_resyncs"] = self.timesync.resyncs
        return self.supervisor.status(counters)

    # -- internals ---------------------------------------------------------------------------------
    def _stamp(self, msg: Any, local_ns: int) -> int:
        t = convert.vehicle_time_ns(msg)
        return self.timesync.stamp_untimed(local_ns) if t is None else self.timesync.stamp(t, local_ns)

    def _decode(self, msg: Any, local_ns: int, events: list[Event], samples: list[tuple[Any, Sample]]
                ) -> None:
        """Events and (message, sample) pairs of one message; samples are stamped after the checks."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            events.append(HeartbeatSeen(commands.heartbeat_armed(msg)))
        elif kind in ("HIGHRES_IMU", "HIL_SENSOR"):
            imu, mag = convert.imu_mag_from_highres(msg, 0)
            samples += [(msg, s) for s in (imu, mag) if s is not None]
        elif kind == "GPS_RAW_INT":
            samples.append((msg, convert.gps_from_gps_raw_int(msg, 0)))
        elif kind == "HIL_GPS":
            samples.append((msg, convert.gps_from_hil_gps(msg, 0)))
        elif kind == "DISTANCE_SENSOR":
            r = convert.range_from_distance_sensor(msg, 0)
            if r is None:
                self.counters["ignored"] += 1
            else:
                samples.append((msg, r))
        elif kind == "BATTERY_STATUS":
            samples.append((msg, convert.battery_from_battery_status(msg, 0)))
        elif kind == "ESC_TELEMETRY_1_TO_4":
            samples.append((msg, convert.esc_from_esc_telemetry(msg, 0)))
        elif kind == "COMMAND_ACK":
            events.append(AckSeen(int(msg.command), int(msg.result)))
        else:
            self.counters["ignored"] += 1

    def _act(self, action: Any) -> None:
        target = self._cfg.vehicle
        if isinstance(action, SendHeartbeat):
            self.link.send(commands.gnc_heartbeat())
        elif isinstance(action, SendArmCommand):
            self.link.send(commands.arm_disarm_command(action.arm, target, action.confirmation))
        elif isinstance(action, SendMessageInterval):
            self.link.send(commands.message_interval_command(MSG_ID[action.message_name], action.interval_s,
                                                             target))
        elif isinstance(action, ArmOutcome):
            log.info("%s %s after %d attempt(s)", "arm" if action.arm else "disarm", action.outcome,
                     action.attempts)
