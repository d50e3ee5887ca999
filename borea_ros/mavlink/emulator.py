"""``VehicleEmulator``: the vehicle side of the Borea MAVLink contract, as the flight board does it.

The reference implementation of docs/mavlink.md "The board's side of the contract". The board's rules
(arming, command scaling, staleness, command loss and the last-resort fallback) are
:class:`borea_sim.board.FlightBoard`'s, the same object the simulated board (plant_sim) uses.

Each :meth:`VehicleEmulator.step` (one plant step, 5 ms):

1. takes what arrived through the **uplink** fault channel and handles it: GNC HEARTBEAT (kept for the
   arming check), COMMAND_LONG ARM_DISARM (400, param2 = 21196 forces) and SET_MESSAGE_INTERVAL (511)
   answered with COMMAND_ACK, other commands → ``MAV_RESULT_UNSUPPORTED``; #139
   SET_ACTUATOR_CONTROL_TARGET (group 0, controls[0..3] = rotors 1..4, 0..1) given to the board, which
   drops it while disarmed and when its ``time_usec`` is not newer than the newest applied (stale,
   reordered, duplicated);
2. applies the board's voltages: ``u · V_max`` of a fresh command, the board's own fallback (level
   hold, descent) once #139 stopped for ``command_timeout_s`` (config/board.yaml), zero when disarmed;
3. steps the plant, samples the sensor suite, feeds the board's own estimators (IMU, GNSS altitude) and
   streams HIGHRES_IMU (IMU + mag), GPS_RAW_INT, DISTANCE_SENSOR as the suite produces them (decimated by
   any SET_MESSAGE_INTERVAL request), and HEARTBEAT (``system_status`` CRITICAL and ``custom_mode``
   bit 0 while in the fallback; also sent at once on every change of the board's mode),
   ACTUATOR_OUTPUT_STATUS (the applied outputs, ``active`` bit 31 while in the fallback; while armed and
   on every mode change), BATTERY_STATUS, ESC_TELEMETRY_1_TO_4 at their periods, through the
   **downlink** fault channel.

Vehicle time is simulation time: ``time_usec = truth.stamp_ns / 1000`` (the board boots with the plant).
Faults (:class:`LinkFaults`): both directions get a :class:`~.faults.FaultChannel` (outages,
Gilbert–Elliott bursts, drop, duplication, reordering, delay); the downlink also garbage injection
(random bytes or a truncated copy of the frame, sent just before it).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from borea_sim.board import FlightBoard, decide_arm
from borea_sim.signals import NS_PER_S, GpsSample, ImuSample, MagSample, RangeSample, SensorSample, Truth

from . import commands, convert
from .config import MavlinkConfig
from .dialect import (
    ARM_DISARM_FORCE,
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAX_FRAME_LEN,
    MSG_ID,
)
from .dialect import mavlink2 as m
from .faults import ChannelFaults, FaultChannel
from .link import MavLink
from .samples import BatteryStateSample, EscSample

__all__ = ["LinkFaults", "PlantLike", "SensorSuiteLike", "VehicleEmulator"]

log = logging.getLogger(__name__)

NS_PER_US = 1_000
RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
_TRUNCATED_SHARE = 0.5  # share of garbage events that are a truncated copy (the rest: random bytes)
_STREAMED = ("HIGHRES_IMU", "GPS_RAW_INT", "DISTANCE_SENSOR", "BATTERY_STATUS", "ESC_TELEMETRY_1_TO_4",
             "HEARTBEAT", "ACTUATOR_OUTPUT_STATUS")


class PlantLike(Protocol):
    """What the emulator needs from ``borea_sim.plant.dynamics.Plant``."""

    dt_ns: int

    def step(self, voltage_V: np.ndarray) -> None: ...
    def truth(self) -> Truth: ...


class SensorSuiteLike(Protocol):
    """What the emulator needs from ``borea_sim.sensors.suite.SensorSuite``."""

    def sample(self, truth: Truth) -> list[SensorSample]: ...


@dataclass(frozen=True)
class LinkFaults:
    """Fault injection: ``drop_probability``/``delay_s``/``garbage_probability`` on the downlink (the
    emulator's outgoing frames, as before), ``downlink``/``uplink`` for everything else (outages, bursts,
    duplication, reordering; the uplink's drop and delay too)."""

    drop_probability: float = 0.0
    delay_s: float = 0.0
    garbage_probability: float = 0.0
    downlink: ChannelFaults = field(default_factory=ChannelFaults)
    uplink: ChannelFaults = field(default_factory=ChannelFaults)

    def downlink_channel(self) -> ChannelFaults:
        """The downlink's channel faults, with the flat ``drop_probability``/``delay_s`` folded in."""
        d = self.downlink
        return replace(d, drop_probability=d.drop_probability or self.drop_probability,
                       delay_s=d.delay_s or self.delay_s)

    def __post_init__(self) -> None:
        for name in ("drop_probability", "garbage_probability"):
            p = getattr(self, name)
            if not (math.isfinite(p) and 0.0 <= p <= 1.0):
                raise ValueError(f"{name} must be in [0, 1], got {p!r}")
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise ValueError(f"delay_s must be a finite number >= 0, got {self.delay_s!r}")


class VehicleEmulator:
    """The Borea flight board, emulated around a plant and a sensor suite (see module docstring).

    Parameters
    ----------
    link : MavLink
        An opened link made with :meth:`MavLink.for_vehicle` (peer = the GNC).
    plant : PlantLike
        ``step(voltage_V)``, ``truth()``, ``dt_ns``.
    sensors : SensorSuiteLike
        ``sample(truth) -> list[SensorSample]``.
    cfg : MavlinkConfig
        ``cfg.emulator`` timings, ``cfg.gnc`` (whom ACKs are addressed to).
    board : FlightBoard
        The board's rules and state (``borea_sim.stack.build_board``); ``board.v_max_V`` scales.
    faults : LinkFaults
        Fault injection, both directions.
    seed : int
        Seed of the fault-injection random streams.
    """

    def __init__(self, link: MavLink, plant: PlantLike, sensors: SensorSuiteLike, cfg: MavlinkConfig,
                 board: FlightBoard, faults: LinkFaults | None = None, seed: int = 0) -> None:
        self.link = link
        self.plant = plant
        self.sensors = sensors
        self._cfg = cfg
        self._p = cfg.emulator
        self.board = board
        self.v_max_V = board.v_max_V
        self.faults = faults or LinkFaults()
        self._rng = np.random.default_rng(seed)
        self.uplink = FaultChannel[Any](self.faults.uplink, seed + 1)
        self.downlink = FaultChannel[bytes](self.faults.downlink_channel(), seed + 2)
        self.voltage_V = np.zeros(4)
        self._last_gnc_hb_ns: int | None = None
        self.truth: Truth = plant.truth()
        self.t_ns: int = self.truth.stamp_ns
        self._gnc_timeout_ns = round(self._p.gnc_heartbeat_timeout_s * NS_PER_S)
        self.interval_ns: dict[str, int] = {name: self._default_period_ns(name) for name in _STREAMED}
        self._last_sent: dict[str, int] = {}
        self._esc_count = 0
        self._mode = board.mode
        self._own: dict[str, int] = dict.fromkeys(
            ("steps", "commands_rejected", "unsupported_commands", "frames_sent", "garbage_injected",
             "overruns"), 0)

    def add_outage(self, start_s: float, duration_s: float, *, uplink: bool = True,
                   downlink: bool = True) -> None:
        """Cut the link from ``start_s`` (simulation time) for ``duration_s``, one way or both (the
        ``--outage``/``--uplink-outage`` windows, scheduled at run time)."""
        for on, channel in ((uplink, self.uplink), (downlink, self.downlink)):
            if on:
                channel.add_outage(start_s, duration_s)

    @property
    def armed(self) -> bool:
        return self.board.armed

    def arm_flags(self) -> tuple[bool, bool, bool, bool]:
        """(arm, force arm, disarm, force disarm) the board would accept now (:func:`decide_arm`): for a
        MAVLink stack that answers MAV_CMD 400 itself (MAVSDK's ActionServer, :mod:`.mavsdk_board`)."""
        hb = self._last_gnc_hb_ns
        present = hb is not None and self.t_ns - hb <= self._gnc_timeout_ns
        kw = {"armed": self.armed, "on_ground": bool(self.truth.on_ground), "commander_present": present}
        return (decide_arm(True, **kw).accepted, decide_arm(True, force=True, **kw).accepted,
                decide_arm(False, **kw).accepted, decide_arm(False, force=True, **kw).accepted)

    @property
    def command(self) -> np.ndarray:
        return self.board.command_u

    @property
    def counters(self) -> dict[str, int]:
        """The emulator's, the board's (``arms``, ``commands_stale``, ``command_losses``, ...) and the
        fault channels' counters (``uplink.*``, ``downlink.*``; ``frames_dropped`` = downlink losses)."""
        d = self.downlink.counters
        out = {**self._own, **self.board.counters,
               "frames_dropped": d["dropped"] + d["burst_lost"] + d["outage_lost"]}
        out.update({f"uplink.{k}": v for k, v in self.uplink.counters.items()})
        out.update({f"downlink.{k}": v for k, v in d.items()})
        return out

    # -- one plant step ----------------------------------------------------------------------------
    def step(self) -> None:
        """Handle input, apply rotor voltages, step the plant, stream sensors and telemetry."""
        t = self.t_ns
        up = self.uplink
        for msg in self.link.recv(0.0):
            up.offer(msg, t)
        for msg in up.due(t):
            self._handle(msg, t)
        self.voltage_V = self.board.voltages(t, self.plant.dt_ns)
        self.plant.step(self.voltage_V)
        self.truth = self.plant.truth()
        self.t_ns = t = self.truth.stamp_ns
        self._own["steps"] += 1
        samples = self.sensors.sample(self.truth)
        self._feed_board(samples)
        self._stream_samples(samples, t)
        mode_changed = self.board.mode != self._mode
        self._mode = self.board.mode
        if self._due("HEARTBEAT", t) or mode_changed:  # a mode change is told at once, not within 1 s
            self._emit(commands.vehicle_heartbeat(self.armed, fallback=self.board.in_fallback))
        if (self.armed and self._due("ACTUATOR_OUTPUT_STATUS", t)) or mode_changed:
            self._emit(convert.actuator_output_status_from_board(
                t, self.voltage_V / self.v_max_V, self.board.in_fallback))
        if self._due("BATTERY_STATUS", t):
            self._emit(convert.battery_status_from_sample(self._battery_sample(t)))
        if self._due("ESC_TELEMETRY_1_TO_4", t):
            self._emit(convert.esc_telemetry_from_sample(self._esc_sample(t)))
        self._flush_delayed(t)

    def run(self, realtime: bool = True, duration_s: float | None = None,
            stop: threading.Event | None = None) -> int:
        """Step until ``duration_s`` of simulated time or ``stop`` is set; paced by the wall clock.

        Returns the number of steps taken. When ``realtime`` and the loop falls more than
        ``realtime_max_lag_s`` behind, the wall-clock anchor is moved (counted in ``overruns``) instead
        of bursting steps to catch up.
        """
        dt_s = self.plant.dt_ns / NS_PER_S
        n_max = None if duration_s is None else round(duration_s / dt_s)
        n = 0
        anchor = time.perf_counter()
        while (n_max is None or n < n_max) and not (stop is not None and stop.is_set()):
            self.step()
            n += 1
            if not realtime:
                continue
            lag = time.perf_counter() - (anchor + n * dt_s)
            if lag < 0.0:
                time.sleep(-lag)
            elif lag > self._p.realtime_max_lag_s:
                anchor += lag
                self._own["overruns"] += 1
        return n

    # -- input -------------------------------------------------------------------------------------
    def _handle(self, msg: Any, t: int) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self._last_gnc_hb_ns = t
        elif kind == "COMMAND_LONG":
            self._on_command(msg, t)
        elif kind == "TIMESYNC" and int(msg.tc1) == 0:  # answer with the vehicle (boot) time, ns
            self._emit(m.MAVLink_timesync_message(t, int(msg.ts1)))
        elif kind == "SET_ACTUATOR_CONTROL_TARGET":
            try:
                u = convert.rotor_normalized_from_actuator_target(msg)
            except ValueError as exc:
                self._own["commands_rejected"] += 1
                log.debug("rejected #139: %s", exc)
                return
            stamp = int(msg.time_usec) * NS_PER_US or None  # 0 = "not set" (MAVLink): no ordering check
            self.board.command(u, t, stamp)

    def _feed_board(self, samples: list[SensorSample]) -> None:
        """The board's own estimators see its own sensors (IMU, GNSS altitude), as the real board."""
        on_ground = bool(self.truth.on_ground)
        for s in samples:
            if isinstance(s, ImuSample):
                self.board.imu(s.accel_B, s.gyro_B, s.stamp_ns, on_ground)
            elif isinstance(s, GpsSample) and s.status >= 0:
                self.board.altitude(s.altitude_m, s.stamp_ns)

    def _on_command(self, msg: Any, t: int) -> None:
        cmd = int(msg.command)
        if cmd == MAV_CMD_COMPONENT_ARM_DISARM:
            result = self._arm_disarm(float(msg.param1), float(msg.param2), t)
        elif cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(float(msg.param1), float(msg.param2))
        else:
            self._own["unsupported_commands"] += 1
            result = m.MAV_RESULT_UNSUPPORTED
        self._emit(commands.command_ack(cmd, result, self._cfg.gnc))

    def _arm_disarm(self, param1: float, param2: float, t: int) -> int:
        """MAV_CMD 400 → :meth:`FlightBoard.request_arm` (the shared rule); its result is the ACK's."""
        if param1 not in (0.0, 1.0):
            self.board.counters["arm_denied"] += 1
            return m.MAV_RESULT_DENIED
        present = self._last_gnc_hb_ns is not None and t - self._last_gnc_hb_ns <= self._gnc_timeout_ns
        verdict = self.board.request_arm(param1 == 1.0, on_ground=bool(self.truth.on_ground),
                                         force=param2 == ARM_DISARM_FORCE, commander_present=present)
        if not verdict.accepted:
            log.info("%s denied: %s", "arm" if param1 == 1.0 else "disarm", verdict.reason)
        return int(verdict.result)

    def _set_interval(self, param1: float, param2: float) -> int:
        names = {v: k for k, v in MSG_ID.items()}
        name = names.get(int(param1)) if math.isfinite(param1) else None
        if name not in self.interval_ns or not math.isfinite(param2):
            return m.MAV_RESULT_DENIED
        if param2 < 0:  # -1: stop the stream
            self.interval_ns[name] = -1
        elif param2 == 0:  # 0: default rate
            self.interval_ns[name] = self._default_period_ns(name)
        else:
            self.interval_ns[name] = round(param2) * NS_PER_US
        return m.MAV_RESULT_ACCEPTED

    def _default_period_ns(self, name: str) -> int:
        period_s = {"HEARTBEAT": self._p.heartbeat_period_s, "BATTERY_STATUS": self._p.battery_period_s,
                    "ESC_TELEMETRY_1_TO_4": self._p.esc_period_s,
                    "ACTUATOR_OUTPUT_STATUS": self._p.actuator_output_period_s,
                    }.get(name, 0.0)  # sensors: as produced
        return round(period_s * NS_PER_S)

    # -- output ------------------------------------------------------------------------------------
    def _due(self, name: str, t: int) -> bool:
        interval = self.interval_ns[name]
        if interval < 0:
            return False
        last = self._last_sent.get(name)
        if last is not None and t - last < interval:
            return False
        self._last_sent[name] = t
        return True

    def _stream_samples(self, samples: list[SensorSample], t: int) -> None:
        mags = [s for s in samples if isinstance(s, MagSample)]
        for s in samples:
            if isinstance(s, ImuSample):
                mag = next((g for g in mags if g.stamp_ns == s.stamp_ns), None)
                if mag is not None:
                    mags.remove(mag)
                if mag is not None or self._due("HIGHRES_IMU", t):
                    self._emit(convert.highres_imu_from_samples(s, mag))
            elif isinstance(s, GpsSample) and self._due("GPS_RAW_INT", t):
                self._emit(convert.gps_raw_int_from_sample(s))
            elif isinstance(s, RangeSample) and self._due("DISTANCE_SENSOR", t):
                self._emit(convert.distance_sensor_from_sample(s))
        for g in mags:
            self._emit(convert.highres_imu_from_samples(None, g))

    def _battery_sample(self, t: int) -> BatteryStateSample:
        n = self._p.battery_cells
        return BatteryStateSample(stamp_ns=t, voltage_V=self.v_max_V, current_A=math.nan,
                                  charge_consumed_Ah=math.nan, percentage=math.nan, temperature_C=math.nan,
                                  cell_voltage_V=tuple([self.v_max_V / n] * n) if n > 1 else ())

    def _esc_sample(self, t: int) -> EscSample:
        self._esc_count += 1
        return EscSample(stamp_ns=t, rpm=np.asarray(self.truth.rotor_speed, dtype=float) * RAD_S_TO_RPM,
                         voltage_V=np.full(4, self.v_max_V), current_A=np.zeros(4),
                         temperature_C=np.full(4, self._p.esc_temperature_C), count=self._esc_count)

    def _emit(self, msg: Any) -> None:
        data = self.link.pack(msg)
        f = self.faults
        if f.garbage_probability > 0.0 and self._rng.random() < f.garbage_probability:
            self._own["garbage_injected"] += 1
            if self._rng.random() >= _TRUNCATED_SHARE:
                junk = self._rng.integers(0, 256, int(self._rng.integers(1, MAX_FRAME_LEN))).astype(np.uint8)
                self._send(junk.tobytes(), garbage=True)
            else:
                self._send(data[: int(self._rng.integers(1, len(data)))], garbage=True)
        self._send(data)

    def _send(self, data: bytes, garbage: bool = False) -> None:
        if not garbage and self.downlink.faults.active:
            self.downlink.offer(data, self.t_ns)
            self._flush_delayed(self.t_ns)
            return
        delay = self.downlink.faults.delay_s
        if delay > 0.0:  # garbage rides with the frame it precedes: same delay, no loss
            self.downlink._push(self.t_ns + round(delay * NS_PER_S), data)
            return
        self.link.send_raw(data)
        self._own["frames_sent"] += 1

    def _flush_delayed(self, t: int) -> None:
        for data in self.downlink.due(t):
            self.link.send_raw(data)
            self._own["frames_sent"] += 1
