"""`borea ardupilot-physics`: the Borea plant behind ArduPilot SITL's JSON backend, driven here by a
stand-in SITL that speaks the backend's wire format (binary servo frames in, JSON lines out)."""

from __future__ import annotations

import json
import math
import socket
import struct
import subprocess
import sys
import threading

import numpy as np
import pytest

from borea_ros.mavlink.ardupilot_physics import (
    MAGIC_16,
    ArdupilotPhysics,
    parse_servo_frame,
    rotor_commands,
)
from borea_ros.mavlink.config import load_mavlink_config
from tests.test_bridge import ROOT

CFG = load_mavlink_config()
G = 9.80665


def servo(count: int, pwm: list[int], magic: int = MAGIC_16, rate: int = 200) -> bytes:
    return struct.pack("<HHI16H", magic, rate, count, *pwm, *[0] * (16 - len(pwm)))


@pytest.fixture()
def physics():
    from borea_ros.mavlink.emulator_cli import build_world

    plant, _, board, _ = build_world(CFG, 0, None)
    phys = ArdupilotPhysics(plant, CFG.servo_outputs, ("127.0.0.1", 0), board.v_max_V, (0.2, 7.65))
    stop = threading.Event()
    th = threading.Thread(target=phys.serve, kwargs={"realtime": False, "stop": stop}, daemon=True)
    th.start()
    sitl = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sitl.settimeout(5.0)
    yield phys, sitl
    stop.set()
    th.join(5)
    phys.close()
    sitl.close()


def exchange(phys, sitl, data: bytes) -> dict:
    sitl.sendto(data, phys.address)
    line = sitl.recv(65536).decode()
    assert line.startswith("\n") and line.endswith("\n")          # as SITL's parser wants it
    _sitl_parse(line)
    return json.loads(line)


def _sitl_parse(line: str) -> None:
    """What SITL's JSON reader does (libraries/SITL/SIM_JSON.cpp, read here to learn the format): find
    `key"` then skip the `":`, and scan the value right there: vectors as "[%lf, %lf, %lf]"."""
    import re

    for key, n in (("gyro", 3), ("accel_body", 3), ("position", 3), ("velocity", 3), ("quaternion", 4)):
        i = line.index(f'"{key}"') + len(key) + 3                 # past `"key":`
        m = re.match(r"\[" + r",\s*".join([r"(-?[0-9.e+-]+)"] * n) + r"\]", line[i:])
        assert m is not None, (key, line[i:i + 40])               # sscanf would fail: SITL stops


def test_servo_frames_parse_and_scale_with_the_configured_pwm_range():
    f = parse_servo_frame(servo(7, [1000, 1500, 2000, 1250]))
    assert f is not None and f.frame_count == 7 and f.frame_rate_hz == 200
    assert np.allclose(rotor_commands(f, CFG.servo_outputs), [0.0, 0.5, 1.0, 0.25])
    assert parse_servo_frame(b"\x00" * 40) is None                   # wrong magic
    assert parse_servo_frame(servo(1, [1500])[:-2]) is None          # wrong length
    assert parse_servo_frame(b"") is None
    f32 = struct.pack("<HHI32H", 29569, 400, 3, *[1500] * 32)
    assert len(parse_servo_frame(f32).pwm_us) == 32


def test_landed_state_then_a_climb_in_ned_frd(physics):
    phys, sitl = physics
    s = exchange(phys, sitl, servo(1, [1000] * 4))
    assert set(s) >= {"timestamp", "imu", "position", "velocity", "quaternion", "rng_1"}
    assert np.allclose(s["imu"]["accel_body"], [0, 0, -G], atol=0.05)    # at rest: specific force up (FRD)
    assert np.allclose(s["position"], [0, 0, 0], atol=0.01)
    q = s["quaternion"]                                                   # ENU heading 0 = east: NED yaw +90°
    yaw = math.degrees(math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2)))
    assert abs(yaw - 90.0) < 0.5 and s["rng_1"] == pytest.approx(0.2)
    t_prev = s["timestamp"]
    for k in range(2, 402):                                               # 2 s at full thrust
        s = exchange(phys, sitl, servo(k, [2000] * 4))
        assert s["timestamp"] == pytest.approx(t_prev + 0.005)            # one plant step per frame
        t_prev = s["timestamp"]
    assert s["position"][2] < -1.0 and s["velocity"][2] < -1.0            # climbing: down negative
    assert s["rng_1"] == pytest.approx(min(7.65, -s["position"][2]), rel=0.02)
    n = phys.counters["steps"]
    s2 = exchange(phys, sitl, servo(401, [2000] * 4))                     # SITL re-sends the same frame
    assert phys.counters["steps"] == n and s2["timestamp"] == s["timestamp"]
    sitl.sendto(b"junk" * 10, phys.address)                               # junk: counted, no reply
    s3 = exchange(phys, sitl, servo(402, [2000] * 4))
    assert phys.counters["junk"] == 1 and s3["timestamp"] > s["timestamp"]


def test_cli_bad_input_is_one_line_and_exit_2():
    p = subprocess.run([sys.executable, "-m", "borea_ros.cli", "ardupilot-physics", "--bind", "nonsense"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().count("\n") == 0 and "HOST:PORT" in p.stderr


def test_sitl_frame_rate_sets_its_clock_and_the_plant_keeps_its_5ms_step(physics):
    """SITL asks for 400 Hz (its main loop; slower fails its pre-arm "Main loop slow"): 2.5 ms a frame,
    one plant step every second frame."""
    phys, sitl = physics
    stamps = [exchange(phys, sitl, servo(k, [1000] * 4, rate=400))["timestamp"] for k in range(1, 41)]
    assert np.allclose(np.diff(stamps), 0.0025) and phys.counters["steps"] == 20
