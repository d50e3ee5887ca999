"""The GNC end of the Borea MAVLink contract, middleware-free: what the ``mavlink_bridge`` node wraps.

``poll()`` receives, decodes (via :mod:`.convert`, stamps via :mod:`.timesync`), feeds the
:class:`~.supervisor.Supervisor` and executes its actions (heartbeat, arm commands, stream requests);
``send_rotors()`` forwards a :class:`~borea_sim.signals.RotorCommand` as #139 only when the supervisor
allows it (armed, link healthy, no ``cut`` failsafe) and sends zeros under a ``cut`` failsafe.
The node maps ``PollResult.samples`` to /borea/imu, /borea/mag, /borea/gps/fix, /borea/range,
/borea/battery, /borea/esc, /borea/board/rotors (the outputs the board applies, ACTUATOR_OUTPUT_STATUS)
and ``status()`` to /borea/status; /borea/cmd/rotors to ``send_rotors``.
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

from borea_sim.guidance.failsafe import FailsafeMode
from borea_sim.signals import NS_PER_S, GpsSample, ImuSample, MagSample, RangeSample, RotorCommand

from . import commands, convert
from .config import MavlinkConfig
from .dialect import MSG_ID
from .dialect import mavlink2 as m
from .link import REJECT_KEYS, MavLink
from .plausibility import implausible
from .samples import BatteryStateSample, BoardOutputSample, EscSample
from .sensor_health import SensorHealth, describe, sensor_name
from .supervisor import (
    ERROR,
    WARN,
    AckSeen,
    ArmOutcome,
    ArmRequest,
    Event,
    FailsafeRequest,
    HeartbeatSeen,
    ImuSeen,
    MessagesSeen,
    OwnStall,
    SendArmCommand,
    SendHeartbeat,
    SendMessageInterval,
    Status,
    Supervisor,
    SupervisorOutput,
)
from .timesync import TimeSync, TimesyncEstimator

__all__ = ["GncLink", "PollResult", "Sample"]

_LANDED = {m.MAV_LANDED_STATE_UNDEFINED: "undefined", m.MAV_LANDED_STATE_ON_GROUND: "on_ground",
           m.MAV_LANDED_STATE_IN_AIR: "in_air", m.MAV_LANDED_STATE_TAKEOFF: "takeoff",
           m.MAV_LANDED_STATE_LANDING: "landing"}
#: MAV_SEVERITY → logging level (EMERGENCY..ERROR are errors; NOTICE and INFO are info).
_SEVERITY_TO_LOG = {0: logging.CRITICAL, 1: logging.CRITICAL, 2: logging.CRITICAL, 3: logging.ERROR,
                    4: logging.WARNING, 5: logging.INFO, 6: logging.INFO, 7: logging.DEBUG}
_STATUSTEXT_CHUNK = 50      # STATUSTEXT.text length: a full chunk means more may follow

log = logging.getLogger(__name__)

Sample = ImuSample | MagSample | GpsSample | RangeSample | BatteryStateSample | EscSample | BoardOutputSample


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
    failsafe : FailsafeMode
        Link-loss failsafe (the bridge passes config/gnc.yaml ``control.failsafe``).
    logger : logging.Logger, optional
        Where operator-facing events go (the bridge passes its node logger, which reaches /rosout);
        default this module's logger.
    """

    def __init__(self, link: MavLink, cfg: MavlinkConfig, *, failsafe: FailsafeMode = FailsafeMode.DESCEND,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 stamp_clock_ns: Callable[[], int] = time.time_ns,
                 logger: logging.Logger | None = None) -> None:
        self.link = link
        self.log = logger or log
        self._cfg = cfg
        self._mono = monotonic_ns
        self._stamp_clock = stamp_clock_ns
        self.supervisor = Supervisor(cfg.link, cfg.streams, failsafe)
        ts = cfg.time_sync
        self.timesync = TimeSync(ts.policy, round(ts.resync_threshold_s * NS_PER_S), ts.max_drift_ppm)
        self.timesync.timesync = self.clock = TimesyncEstimator(round(ts.timesync_max_rtt_s * NS_PER_S),
                                                                ts.timesync_window)
        #: UNIX-epoch stamps (a GNSS time, e.g. ArduPilot's GPS_RAW_INT after its fix) are another clock:
        #: their own receive-time offset, so they never re-sync the boot clock (config epoch_min_s)
        self.epoch_sync = TimeSync("first_sample_offset", round(ts.resync_threshold_s * NS_PER_S),
                                   ts.max_drift_ppm)
        self._epoch_min_ns = round(ts.epoch_min_s * NS_PER_S)
        pl = cfg.plausibility
        self.sensor_health = SensorHealth(pl.dead_stream_warn_s, pl.dead_stream_error_s)
        self._next_timesync_s = 0.0
        self.altitude = convert.AltitudeReference()
        self.vehicle_info: dict[str, str] = {"landed_state": "unknown", "board_mode": "unknown"}
        #: the board flies its own fallback (HEARTBEAT custom_mode bit 0, ACTUATOR_OUTPUT_STATUS bit 31):
        #: the GNC's commands are not applied, the last :class:`BoardOutputSample` is (section 1b)
        self.board_fallback = False
        self.board_outputs: BoardOutputSample | None = None
        self._battery_low_since: float | None = None
        self._requests: deque[ArmRequest] = deque()
        self._last = SupervisorOutput((), False, False, FailsafeMode.NONE, False)
        self.counters: dict[str, int] = dict.fromkeys(
            ("ignored", "rejected", "implausible", "other_instance", "statustext", "rotor_commands_sent",
             "rotor_zeros_sent", "rotor_commands_blocked"), 0)
        self.last_rejection = ""
        self._texts: dict[int, str] = {}
        self._poll_end_s: float | None = None   # end of the last poll (own-stall detection)
        self._ardupilot = False                  # the board's heartbeat says MAV_AUTOPILOT_ARDUPILOTMEGA

    def _now_s(self) -> float:
        return self._mono() / NS_PER_S

    # -- API ---------------------------------------------------------------------------------------
    def request_arm(self, arm: bool, force: bool = False) -> None:
        """Queue an arm (True) / disarm (False) request (``force``: disarm even in flight); sent by the
        next :meth:`poll`."""
        self._requests.append(ArmRequest(bool(arm), bool(force)))

    def poll(self, timeout_s: float = 0.0) -> PollResult:
        """Receive and decode what arrived (waiting up to ``timeout_s``), supervise, act.

        Polls further apart than ``link.own_stall_s`` (end of one to start of the next) tell the
        supervisor that we were not running (:class:`OwnStall`): that time does not age the vehicle's
        heartbeat and IMU, since it says nothing about the vehicle (docs/mavlink.md section 6)."""
        events: list[Event] = []
        start_s = self._now_s()
        if self._poll_end_s is not None and start_s - self._poll_end_s > self._cfg.link.own_stall_s:
            events.append(OwnStall(start_s - self._poll_end_s))
        msgs = self.link.recv(timeout_s)
        local_ns = self._stamp_clock()
        samples: list[tuple[Any, Sample]] = []
        seen: set[str] = set()
        for msg in msgs:
            seen.add(msg.get_type())
            try:
                self._decode(msg, local_ns, events, samples)
            except ValueError as exc:
                self.counters["rejected"] += 1
                self.last_rejection = f"{msg.get_type()}: {exc}"
                self.sensor_health.rejected(msg.get_type(), str(exc), start_s)
                log.debug("rejected %s", self.last_rejection)
        good: list[Sample] = []
        for msg, s in samples:
            why = implausible(s, self._cfg.plausibility)
            if why is None:  # stamped only now: a rejected frame must not move the time sync
                good.append(dataclasses.replace(s, stamp_ns=self._stamp(msg, local_ns)))
                self.sensor_health.accepted(sensor_name(s))
                self.sensor_health.accepted(msg.get_type())
                if isinstance(s, ImuSample):
                    events.append(ImuSeen())
                elif isinstance(s, BoardOutputSample):
                    self.board_outputs = good[-1]
            else:
                self.counters["implausible"] += 1
                self.last_rejection = why
                self.sensor_health.rejected(sensor_name(s), why, start_s)
                log.debug("implausible: %s", why)
        if seen:
            events.append(MessagesSeen(frozenset(seen)))
        now_s = self._now_s()
        events += self._battery_check(now_s, good)
        while self._requests:
            events.append(self._requests.popleft())
        out = self.supervisor.update(now_s, events)
        self._last = out
        self._report_health(now_s)
        for action in out.actions:
            self._act(action)
        if self.supervisor.link_healthy and now_s >= self._next_timesync_s:
            self._next_timesync_s = now_s + self._cfg.time_sync.timesync_period_s
            self.link.send(m.MAVLink_timesync_message(0, self._stamp_clock()))
        outcomes = tuple(a for a in out.actions if isinstance(a, ArmOutcome))
        self._poll_end_s = self._now_s()
        return PollResult(tuple(good), outcomes, out)

    def send_rotors(self, cmd: RotorCommand) -> bool:
        """Forward a rotor command as #139 if allowed; zeros under a ``cut`` failsafe. True if sent."""
        out = self._last
        target = self._cfg.vehicle
        if self.clock.ready:  # #139 time_usec on the vehicle's clock (TIMESYNC), else on ours
            cmd = dataclasses.replace(cmd, stamp_ns=max(0, self.clock.to_vehicle_ns(cmd.stamp_ns)))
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
        lc = self.link.counters
        counters = {f"link.{k}": v for k, v in lc.items()}
        counters.update({f"bridge.{k}": v for k, v in self.counters.items()})
        counters["rejected_total"] = (sum(lc[k] for k in REJECT_KEYS) + self.counters["rejected"]
                                      + self.counters["implausible"])
        counters["bridge.timesync_resyncs"] = self.timesync.resyncs
        counters["bridge.timesync_round_trips"] = self.clock.accepted
        counters["bridge.timesync_rejected"] = self.clock.rejected
        st = self.supervisor.status(counters)
        dead = self.sensor_health.problems()
        if dead:                       # a dead sensor escalates the level; a worse state keeps its message
            level = max(st.level, *(lv for lv, _ in dead))
            lines = "; ".join(line for _, line in dead)
            ok_before = st.level < WARN
            msg = lines if ok_before else f"{st.message}; {lines}"
            st = dataclasses.replace(st, level=level, message=msg)
        extra = dict(self.vehicle_info)
        extra.update({f"sensor.{k}": v for k, v in self.sensor_health.states().items()})
        if self.clock.ready:
            extra["timesync_offset_ms"] = f"{self.clock.offset_ns(self._stamp_clock()) / 1e6:.3f}"
            extra["timesync_drift_ppm"] = f"{self.clock.drift_ppm:.1f}"
            extra["timesync_rtt_ms"] = f"{(self.clock.rtt_ns or 0) / 1e6:.3f}"
        extra["altitude_reference"] = self.altitude.reference or "none"
        return dataclasses.replace(st, values=st.values + tuple(extra.items()))

    # -- internals ---------------------------------------------------------------------------------
    def _stamp(self, msg: Any, local_ns: int) -> int:
        """Time of validity on our clock. No vehicle time (absent, 0 = "not set", or SERVO_OUTPUT_RAW's
        32-bit µs that wraps every 71.6 min): the receive time. A UNIX-epoch time: its own offset."""
        t = None if msg.get_type() == "SERVO_OUTPUT_RAW" else convert.vehicle_time_ns(msg)
        if t is None:
            return self.timesync.stamp_untimed(local_ns)
        if t >= self._epoch_min_ns:
            return self.timesync.stamp_untimed(self.epoch_sync.stamp(t, local_ns))
        return self.timesync.stamp(t, local_ns)

    def _report_health(self, now_s: float) -> None:
        """Dead sensor streams and one-time supervisor notes → the node log (WARN/ERROR at the change)."""
        for name, d, old in self.sensor_health.update(now_s):
            if d.level == ERROR:
                self.log.error("%s", describe(name, d))
            elif d.level == WARN and old < WARN:
                self.log.warning("%s", describe(name, d))
            elif d.level < WARN:
                self.log.info("%s: samples accepted again, or the stream stopped", name)
        while self.supervisor.notes:
            self.log.info("%s", self.supervisor.notes.pop(0))

    @staticmethod
    def _gps_velocity(msg: Any, s: Sample | None, samples: list[tuple[Any, Sample]]) -> None:
        """The receiver's Doppler velocity beside its fix, when the frame carries one (issue 17 item 4)."""
        if s is not None:
            samples.append((msg, s))

    def _decode(self, msg: Any, local_ns: int, events: list[Event], samples: list[tuple[Any, Sample]]
                ) -> None:
        """Events and (message, sample) pairs of one message; samples are stamped after the checks."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            armed = commands.heartbeat_armed(msg)
            events.append(HeartbeatSeen(armed))
            self._ardupilot = int(msg.autopilot) == m.MAV_AUTOPILOT_ARDUPILOTMEGA
            fallback = (int(msg.custom_mode) == self._cfg.servo_outputs.ardupilot_fallback_mode
                        if self._ardupilot else commands.heartbeat_fallback(msg))
            self._board_mode(armed and fallback)
        elif kind == "SERVO_OUTPUT_RAW":
            s = convert.board_outputs_from_servo_output_raw(msg, 0, self._cfg.servo_outputs,
                                                            self.board_fallback)
            if s is None:
                self.counters["other_instance"] += 1
            else:
                samples.append((msg, s))
        elif kind == "ACTUATOR_OUTPUT_STATUS":
            s = convert.board_outputs_from_actuator_output_status(msg, 0)
            self._board_mode(s.fallback)
            samples.append((msg, s))
        elif kind in ("HIGHRES_IMU", "HIL_SENSOR") and not self._instance_ok(msg, self._cfg.inputs.imu_id):
            return
        elif kind in ("HIGHRES_IMU", "HIL_SENSOR"):
            imu, mag = convert.imu_mag_from_highres(msg, 0)
            samples += [(msg, s) for s in (imu, mag) if s is not None]
        elif kind in convert.SCALED_IMU_INSTANCE:       # the instance is in the message's name
            if convert.SCALED_IMU_INSTANCE[kind] != self._cfg.inputs.imu_id:
                self.counters["other_instance"] += 1
                return
            imu, mag = convert.imu_mag_from_scaled_imu(msg, 0)
            samples += [(msg, s) for s in (imu, mag) if s is not None]
        elif kind == "GPS_RAW_INT":
            uere = self._cfg.inputs.gps_uere_m
            samples.append((msg, convert.gps_from_gps_raw_int(msg, 0, uere, self.altitude.altitude_m(msg))))
            self._gps_velocity(msg, convert.gps_velocity_from_gps_raw_int(msg, 0), samples)
        elif kind == "HIL_GPS":
            samples.append((msg, convert.gps_from_hil_gps(msg, 0, self._cfg.inputs.gps_uere_m)))
            self._gps_velocity(msg, convert.gps_velocity_from_hil_gps(msg, 0), samples)
        elif kind == "DISTANCE_SENSOR" and not self._instance_ok(msg, self._cfg.inputs.distance_sensor_id):
            return
        elif kind == "DISTANCE_SENSOR":
            r = convert.range_from_distance_sensor(msg, 0)
            if r is None:
                self.counters["ignored"] += 1
            else:
                samples.append((msg, r))
        elif kind == "BATTERY_STATUS" and not self._instance_ok(msg, self._cfg.inputs.battery_id):
            return
        elif kind == "BATTERY_STATUS":
            samples.append((msg, convert.battery_from_battery_status(msg, 0)))
        elif kind == "ESC_TELEMETRY_1_TO_4":
            samples.append((msg, convert.esc_from_esc_telemetry(msg, 0)))
        elif kind == "COMMAND_ACK":
            events.append(AckSeen(int(msg.command), int(msg.result)))
        elif kind == "TIMESYNC":
            self._on_timesync(msg, local_ns)
        elif kind == "STATUSTEXT":
            self._on_statustext(msg)
        elif kind == "SYS_STATUS":
            self._on_sys_status(msg)
        elif kind == "EXTENDED_SYS_STATE":
            self.vehicle_info["landed_state"] = _LANDED.get(int(msg.landed_state), "unknown")
        else:
            self.counters["ignored"] += 1

    def _board_mode(self, fallback: bool) -> None:
        if fallback != self.board_fallback:
            what = ("board flies its own fallback (it lost our commands)" if fallback
                    else "board flies our commands again (hand-back)")
            self.log.log(logging.ERROR if fallback else logging.INFO, "vehicle: %s", what)
        self.board_fallback = fallback
        self.vehicle_info["board_mode"] = "fallback" if fallback else "commanded"

    def _instance_ok(self, msg: Any, wanted: int) -> bool:
        if int(getattr(msg, "id", 0)) == wanted:
            return True
        self.counters["other_instance"] += 1
        return False

    def _on_timesync(self, msg: Any, local_ns: int) -> None:
        """TIMESYNC: a reply (tc1 != 0) feeds the estimator; a request from the vehicle is answered."""
        if int(msg.tc1) == 0:
            self.link.send(m.MAVLink_timesync_message(self._stamp_clock(), int(msg.ts1)))
        else:
            self.clock.observe(int(msg.ts1), int(msg.tc1), local_ns)

    def _on_statustext(self, msg: Any) -> None:
        """STATUSTEXT → the node log at its severity (chunks of one ``id`` are joined)."""
        self.counters["statustext"] += 1
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text = text.rstrip("\x00")
        key = int(getattr(msg, "id", 0))
        if key:
            self._texts[key] = self._texts.get(key, "") + text
            if len(text) == _STATUSTEXT_CHUNK:          # more chunks follow
                return
            text = self._texts.pop(key)
        level = _SEVERITY_TO_LOG.get(int(msg.severity), logging.INFO)
        self.log.log(level, "vehicle: %s", text)
        self.vehicle_info["last_statustext"] = text

    def _on_sys_status(self, msg: Any) -> None:
        """SYS_STATUS: unhealthy enabled sensors, load and comm drop rate to /borea/status."""
        enabled = int(msg.onboard_control_sensors_enabled) & int(msg.onboard_control_sensors_present)
        bad = enabled & ~int(msg.onboard_control_sensors_health)
        self.vehicle_info["vehicle_sensors_unhealthy"] = f"0x{bad:08x}"
        self.vehicle_info["vehicle_load_pct"] = f"{int(msg.load) / 10:.1f}"
        self.vehicle_info["vehicle_drop_rate_pct"] = f"{int(msg.drop_rate_comm) / 100:.2f}"

    def _battery_check(self, now_s: float, samples: list[Sample]) -> list[Event]:
        """BATTERY_STATUS below the land thresholds for ``debounce_s`` → a latched ``descend`` failsafe."""
        p = self._cfg.battery
        for s in samples:
            if not isinstance(s, BatteryStateSample):
                continue
            cells = s.cell_voltage_V or ()
            low_v = bool(cells) and min(cells) < p.land_cell_voltage_V
            low_pct = not np.isnan(s.percentage) and s.percentage < p.land_remaining
            if not (low_v or low_pct):
                self._battery_low_since = None
                continue
            if self._battery_low_since is None:
                self._battery_low_since = now_s
            if now_s - self._battery_low_since >= p.debounce_s and self.supervisor.vehicle_armed:
                why = (f"battery low: cell {min(cells):.2f} V < {p.land_cell_voltage_V:g} V" if low_v
                       else f"battery low: {s.percentage:.0%} < {p.land_remaining:.0%}")
                self.vehicle_info["battery"] = why
                return [FailsafeRequest(FailsafeMode.DESCEND, why + " (landing)")]
        return []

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
            self.log.info("%s %s after %d attempt(s)", "arm" if action.arm else "disarm", action.outcome,
                          action.attempts)
