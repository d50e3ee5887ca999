"""``borea ardupilot-physics``: the Borea plant as ArduPilot SITL's physics (SITL's JSON backend).

Stock ArduPilot SITL started with ``--model JSON`` (``-f json:HOST``) sends, once per physics frame, a
binary servo frame to UDP port 9002 — ``uint16 magic`` (18458 for 16 channels, 29569 for 32),
``uint16 frame_rate``, ``uint32 frame_count``, ``uint16 pwm[16|32]`` (µs), little-endian — and waits
for one JSON line back with the state at the end of that frame (ArduPilot's
``libraries/SITL/examples/JSON/readme.md``): ``timestamp`` (s), ``imu.gyro`` (rad/s, FRD),
``imu.accel_body`` (specific force, m/s², FRD), ``position`` and ``velocity`` (NED, m, m/s, from SITL's
home), ``quaternion`` (NED←FRD, w x y z) and the optional ``rng_1`` (m, rangefinder 1). ArduPilot then
simulates its own IMU, compass, barometer and GNSS from that state, runs its EKF and streams MAVLink.

Here each servo frame is one plant step (5 ms, Table 2) with rotor voltages ``u_k · V_max``, ``u_k`` from
the PWM of servo ``first_channel + k − 1`` scaled by ``config/mavlink.yaml`` ``servo_outputs`` (the same
numbers the Lua board writes, hardware/ardupilot/): the wind, drag, rotor dynamics and ground contact are
the Borea plant's (eqs. 1–14). ``rng_1`` is the Borea ultrasound's geometric range (height over the flat
ground along the body's down axis, within its min/max).

Pacing: the JSON backend is lockstep — SITL sends a frame, waits for the state, advances its clock by
the frame and sleeps to keep ``SIM_SPEEDUP`` (``Aircraft::sync_frame_time``: it also catches up up to
0.1 s it fell behind). So by default the server answers at once and SITL's frames set the pace
(``realtime=False``); a second wall-clock pacer here only added its own lag (measured: SITL's clock 2.5 %
slow at load 10–20). ``realtime=True`` (``--wall-clock``) paces each frame by the wall clock itself,
for a SITL run with ``SIM_SPEEDUP`` 0 or a peer that does not pace.

Pure parts (:func:`parse_servo_frame`, :func:`state_json`) are tested on their own; junk on the port is
counted (``junk``), never raised.
"""

from __future__ import annotations

import json
import logging
import socket
import struct
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from borea_sim.signals import NS_PER_S, Truth

from .config import ServoOutputParams
from .frames_ned import enu_to_ned, flu_to_frd, quat_enu_flu_to_ned_frd

__all__ = ["ArdupilotPhysics", "ServoFrame", "main", "parse_servo_frame", "state_json"]

log = logging.getLogger(__name__)

MAGIC_16 = 18458          # SIM_JSON: 16 servo channels
MAGIC_32 = 29569          # SIM_JSON: 32 channels (SERVO_32_ENABLE = 1)
_HEADER = struct.Struct("<HHI")
DEFAULT_PORT = 9002       # SITL's JSON backend sends here
MIN_RATE_HZ, MAX_RATE_HZ = 50, 2000   # a frame rate outside is not SITL's (SIM_RATE_HZ): the plant's step


@dataclass(frozen=True)
class ServoFrame:
    """One SITL output frame."""

    frame_rate_hz: int
    frame_count: int
    pwm_us: tuple[int, ...]


def parse_servo_frame(data: bytes) -> ServoFrame | None:
    """A SITL servo frame, or None for anything else (wrong magic or length)."""
    if len(data) < _HEADER.size:
        return None
    magic, rate, count = _HEADER.unpack_from(data)
    n = {MAGIC_16: 16, MAGIC_32: 32}.get(magic)
    if n is None or len(data) != _HEADER.size + 2 * n:
        return None
    return ServoFrame(rate, count, struct.unpack_from(f"<{n}H", data, _HEADER.size))


def rotor_commands(frame: ServoFrame, p: ServoOutputParams) -> np.ndarray:
    """(4,) normalised rotor commands from the servo PWM (0 µs = output off = 0)."""
    pwm = np.array(frame.pwm_us[p.first_channel - 1: p.first_channel + 3], dtype=float)
    u = (pwm - p.pwm_min_us) / float(p.pwm_max_us - p.pwm_min_us)
    return np.where(pwm > 0, np.clip(u, 0.0, 1.0), 0.0)


def state_json(truth: Truth, t0_ns: int, range_m: float | None = None,
               timestamp_s: float | None = None) -> str:
    """The JSON line SITL takes (NED/FRD, SI units; ``timestamp`` in s since ``t0_ns`` unless given)."""
    q = quat_enu_flu_to_ned_frd(truth.quat_LB)
    state: dict[str, Any] = {
        "timestamp": (truth.stamp_ns - t0_ns) / NS_PER_S if timestamp_s is None else timestamp_s,
        "imu": {"gyro": flu_to_frd(truth.omega_B).tolist(),
                "accel_body": flu_to_frd(truth.specific_force_B).tolist()},
        "position": enu_to_ned(truth.position_L).tolist(),
        "velocity": enu_to_ned(truth.velocity_L).tolist(),
        "quaternion": [float(x) for x in q],
    }
    if range_m is not None:
        state["rng_1"] = float(range_m)
    # SITL's parser is not a JSON parser: it finds `"key":` and sscanf()s the value right after the colon
    # ("[%lf, %lf, %lf]"), so no space may follow a colon (json.dumps' default ": " breaks every vector)
    return "\n" + json.dumps(state, separators=(",", ":")) + "\n"


def ultrasound_range_m(truth: Truth, min_m: float, max_m: float) -> float:
    """Height over flat ground along the body's down axis (the down-looking ultrasound), in [min, max]."""
    x, y = float(truth.quat_LB[1]), float(truth.quat_LB[2])
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)          # body z·world z
    h = max(0.0, float(truth.position_L[2]))
    r = h / cos_tilt if cos_tilt > 0.1 else max_m
    return float(min(max(r, min_m), max_m))


class ArdupilotPhysics:
    """Serve the Borea plant to one SITL instance on UDP (see the module docstring)."""

    def __init__(self, plant: Any, servo: ServoOutputParams, bind: tuple[str, int], v_max_V: float,
                 range_limits_m: tuple[float, float], max_lag_s: float = 0.5) -> None:
        self.plant = plant
        self.servo = servo
        self.v_max_V = v_max_V
        self.range_limits_m = range_limits_m
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.settimeout(0.5)
        self.address = self.sock.getsockname()
        self.t0_ns = plant.truth().stamp_ns
        self.counters = dict.fromkeys(("frames", "junk", "repeated", "resets", "steps", "socket_errors"), 0)
        self._last_count: int | None = None
        self.u = np.zeros(4)
        self.max_lag_s = max_lag_s  # further behind the wall clock: re-anchor (emulator.realtime_max_lag_s)

    def serve(self, realtime: bool = False, duration_s: float | None = None,
              stop: threading.Event | None = None) -> None:
        dt_s = self.plant.dt_ns / NS_PER_S
        anchor: float | None = None
        truth = self.plant.truth()
        sim_s = plant_s = 0.0
        while not (stop is not None and stop.is_set()):
            if duration_s is not None and sim_s >= duration_s:
                return
            try:
                data, peer = self.sock.recvfrom(1024)
            except TimeoutError:
                continue
            except OSError as exc:                    # e.g. an ICMP error reported on the socket
                self.counters["socket_errors"] += 1
                log.debug("recv: %s", exc)
                continue
            frame = parse_servo_frame(data)
            if frame is None:
                self.counters["junk"] += 1
                continue
            self.counters["frames"] += 1
            if self._last_count is not None and frame.frame_count == self._last_count:
                self.counters["repeated"] += 1        # SITL re-sent after a silence: same state again
            else:
                if self._last_count is not None and frame.frame_count < self._last_count:
                    self.counters["resets"] += 1      # SITL restarted: it starts from our current state
                self.u = rotor_commands(frame, self.servo)
                # SITL runs its main loop at the frame rate it asks for (its prearm checks want >= its
                # 400 Hz loop): each frame advances SITL's time by 1/frame_rate; the plant keeps its
                # 5 ms step (Table 2) and steps whenever SITL's time has passed its next step
                rate = frame.frame_rate_hz
                period = 1.0 / rate if MIN_RATE_HZ <= rate <= MAX_RATE_HZ else dt_s
                sim_s += period
                while plant_s + dt_s <= sim_s + 1e-9:
                    self.plant.step(self.u * self.v_max_V)
                    plant_s += dt_s
                    self.counters["steps"] += 1
                truth = self.plant.truth()
                if realtime:
                    now = time.perf_counter()
                    anchor = now if anchor is None or now - anchor > self.max_lag_s else anchor + period
                    if anchor > now:
                        time.sleep(anchor - now)
            self._last_count = frame.frame_count
            rng = ultrasound_range_m(truth, *self.range_limits_m)
            try:
                self.sock.sendto(state_json(truth, self.t0_ns, rng, sim_s).encode(), peer)
            except OSError as exc:                    # SITL went away: it re-sends when it is back
                self.counters["socket_errors"] += 1
                log.debug("send to %s: %s", peer, exc)

    def close(self) -> None:
        self.sock.close()


def main(argv: Sequence[str] | None = None, stop: threading.Event | None = None) -> int:
    """``borea ardupilot-physics``; returns the exit status (2 with one line on bad input)."""
    import argparse

    from borea_sim.config import ConfigError, config_dir
    from borea_sim.sim_config import load_sim_config

    from .config import load_mavlink_config
    from .emulator_cli import build_world

    p = argparse.ArgumentParser(prog="borea ardupilot-physics",
                                description="The Borea plant as ArduPilot SITL's physics (--model JSON).")
    p.add_argument("--bind", default=f"127.0.0.1:{DEFAULT_PORT}", metavar="HOST:PORT",
                   help="where SITL's servo frames arrive (SITL sends to port 9002)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scenario", metavar="FILE",
                       help="start pose and seed (default config/scenarios/paper.yaml)")
    where.add_argument("--scenario-free", action="store_true", help="landed at O, heading 0")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S simulated seconds")
    p.add_argument("--wall-clock", action="store_true",
                   help="pace the frames by the wall clock here (default: SITL paces the lockstep itself)")
    p.add_argument("--config", metavar="FILE",
                   help="MAVLink config (servo_outputs; default config/mavlink.yaml)")
    try:
        args = p.parse_args(sys.argv[1:] if argv is None else list(argv))
    except SystemExit as exc:
        return int(exc.code or 0)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        host, _, port = args.bind.rpartition(":")
        if not host or not port.isdigit():
            raise ValueError(f"--bind: expected HOST:PORT, got {args.bind!r}")
        cfg = load_mavlink_config(args.config)
        scenario = None if args.scenario_free else (args.scenario or config_dir() / "scenarios/paper.yaml")
        plant, _sensors, board, seed = build_world(cfg, args.seed, scenario)
        us = load_sim_config().sensors.ultrasound            # the Borea ultrasound's range (sensors.yaml)
        phys = ArdupilotPhysics(plant, cfg.servo_outputs, (host, int(port)), board.v_max_V,
                                (us.min_range_m, us.max_range_m), cfg.emulator.realtime_max_lag_s)
    except (ConfigError, ValueError, OSError, OverflowError) as exc:   # OverflowError: a port > 65535
        print(f"borea ardupilot-physics: {exc}", file=sys.stderr)
        return 2
    log.info("Borea plant serving SITL JSON on %s:%d (seed %d); start SITL with --model JSON",
             *phys.address, seed)
    try:
        phys.serve(realtime=args.wall_clock, duration_s=args.duration, stop=stop)
    except KeyboardInterrupt:
        pass
    finally:
        phys.close()
        log.info("counters %s", phys.counters)
    return 0


if __name__ == "__main__":
    sys.exit(main())
