"""The GNC end of the Borea MAVLink contract, middleware-free: what the ``mavlink_bridge`` node wraps.

``poll()`` receives, decodes (via :mod:`.convert`, stamps via :mod:`.timesync`), feeds the
:class:`~.supervisor.Supervisor` and executes its actions (heartbeat, arm commands, stream requests);
``send_rotors()`` forwards a :class:`~borea_sim.signals.RotorCommand` as #139 only when the supervisor
allows it (armed, link healthy, no ``cut`` failsafe) and sends zeros under a ``cut`` failsafe.
The node maps ``PollResult.samples`` to /borea/imu, /borea/mag, /borea/gps/fix, /borea/range,
/borea/battery, /borea/esc and ``status()`` to /borea/status; /borea/cmd/rotors to ``send_rotors``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import NS_PER_S, GpsSample, ImuSample, MagSample, RangeSample, RotorCommand

from . import commands, convert
from .config import MavlinkConfig
from .dialect import MSG_ID
from .link import MavLink
from .samples import BatteryStateSample, EscSample
from .supervisor import (
    AckSeen,
    ArmOutcome,
    ArmRequest,
    Event,
    HeartbeatSeen,
    ImuSeen,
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
    """GNC-side link core (one thread owns it).

    Parameters
    ----------
    link : MavLink
        An (opened or not yet opened) link made with :meth:`MavLink.for_gnc`.
    cfg : MavlinkConfig
        Supervision, streams and time-sync parameters.
    monotonic_ns, stamp_clock_ns : callables
        Clock for timeouts (default ``time.monotonic_ns``) and clock of the stamps published to the
        graph (default ``time.time_ns``, the ROS system clock).
    failsafe : FailsafeMode
        Link-loss failsafe (the bridge passes config/gnc.yaml ``control.failsafe``).
    """

    def __init__(self, link: MavLink, cfg: MavlinkConfig, *, failsafe: FailsafeMode = FailsafeMode.DESCEND,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 stamp_clock_ns: Callable[[], int] = time.time_ns) -> None:
        self.link = link
        self._cfg = cfg
        self._mono = monotonic_ns
        self._stamp_clock = stamp_clock_ns
        self.supervisor = Supervisor(cfg.link, cfg.streams, failsafe)
        self.timesync = TimeSync(cfg.time_sync.policy, round(cfg.time_sync.resync_threshold_s * NS_PER_S))
        self._requests: list[ArmRequest] = []
        self._last = SupervisorOutput((), False, False, FailsafeMode.NONE, False)
        self.counters: dict[str, int] = dict.fromkeys(
            ("ignored", "rejected", "rotor_commands_sent", "rotor_zeros_sent", "rotor_commands_blocked"), 0)

    def _now_s(self) -> float:
        return self._mono() / NS_PER_S

    # -- API ---------------------------------------------------------------------------------------
    def request_arm(self, arm: bool, force: bool = False) -> None:
        """Queue an arm (True) / disarm (False) request (``force``: disarm even in flight); sent by the
        next :meth:`poll`."""
        self._requests.append(ArmRequest(bool(arm), bool(force)))

    def poll(self, timeout_s: float = 0.0) -> PollResult:
        """Receive and decode what arrived (waiting up to ``timeout_s``), supervise, act."""
        msgs = self.link.recv(timeout_s)
        local_ns = self._stamp_clock()
        events: list[Event] = []
        samples: list[Sample] = []
        for msg in msgs:
            try:
                self._decode(msg, local_ns, events, samples)
            except ValueError as exc:
                self.counters["rejected"] += 1
                log.debug("rejected %s: %s", msg.get_type(), exc)
        events.extend(self._requests)
        self._requests.clear()
        out = self.supervisor.update(self._now_s(), events)
        self._last = out
        for action in out.actions:
            self._act(action)
        outcomes = tuple(a for a in out.actions if isinstance(a, ArmOutcome))
        return PollResult(tuple(samples), outcomes, out)

    def send_rotors(self, cmd: RotorCommand) -> bool:
        """Forward a rotor command as #139 if allowed; zeros under a ``cut`` failsafe. True if sent."""
        out = self._last
        target = self._cfg.vehicle
        if out.rotors_allowed and cmd.armed:
            self.link.send(convert.actuator_target_from_rotor(cmd, target))
            self.counters["rotor_commands_sent"] += 1
            return True
        if out.failsafe == FailsafeMode.CUT and out.vehicle_armed:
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
        counters = {f"link.{k}": v for k, v in self.link.counters.items()}
        counters.update({f"bridge.{k}": v for k, v in self.counters.items()})
        counters["bridge.timesync_resyncs"] = self.timesync.resyncs
        return self.supervisor.status(counters)

    # -- internals ---------------------------------------------------------------------------------
    def _stamp(self, msg: Any, local_ns: int) -> int:
        t = convert.vehicle_time_ns(msg)
        return self.timesync.stamp_untimed(local_ns) if t is None else self.timesync.stamp(t, local_ns)

    def _decode(self, msg: Any, local_ns: int, events: list[Event], samples: list[Sample]) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            events.append(HeartbeatSeen(commands.heartbeat_armed(msg)))
        elif kind in ("HIGHRES_IMU", "HIL_SENSOR"):
            imu, mag = convert.imu_mag_from_highres(msg, self._stamp(msg, local_ns))
            if imu is not None:
                samples.append(imu)
                events.append(ImuSeen())
            if mag is not None:
                samples.append(mag)
        elif kind == "GPS_RAW_INT":
            samples.append(convert.gps_from_gps_raw_int(msg, self._stamp(msg, local_ns)))
        elif kind == "HIL_GPS":
            samples.append(convert.gps_from_hil_gps(msg, self._stamp(msg, local_ns)))
        elif kind == "DISTANCE_SENSOR":
            r = convert.range_from_distance_sensor(msg, self._stamp(msg, local_ns))
            if r is None:
                self.counters["ignored"] += 1
            else:
                samples.append(r)
        elif kind == "BATTERY_STATUS":
            samples.append(convert.battery_from_battery_status(msg, self._stamp(msg, local_ns)))
        elif kind == "ESC_TELEMETRY_1_TO_4":
            samples.append(convert.esc_from_esc_telemetry(msg, self._stamp(msg, local_ns)))
        elif kind == "COMMAND_ACK":
            events.append(AckSeen(int(msg.command), int(msg.result)))
        else:
            self.counters["ignored"] += 1

    def _act(self, action: Any) -> None:
        target = self._cfg.vehicle
        if isinstance(action, SendHeartbeat):
            self.link.send(commands.gnc_heartbeat())
        elif isinstance(action, SendArmCommand):
            self.link.send(commands.arm_disarm_command(action.arm, target, action.confirmation, action.force))
        elif isinstance(action, SendMessageInterval):
            self.link.send(commands.message_interval_command(MSG_ID[action.message_name], action.interval_s,
                                                             target))
        elif isinstance(action, ArmOutcome):
            log.info("%s %s after %d attempt(s)", "arm" if action.arm else "disarm", action.outcome,
                     action.attempts)
