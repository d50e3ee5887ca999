"""mavlink_bridge: sample → ROS conversions, and the live node against the emulator (UDP, pty serial)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from borea_ros.mavlink.ros_msgs import battery_to_msg, esc_to_msg
from borea_ros.mavlink.samples import BatteryStateSample, EscSample

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_battery_and_esc_messages():
    b = battery_to_msg(BatteryStateSample(7, 12.6, 3.0, math.nan, 0.8, math.nan, (4.2, 4.2, 4.2)))
    assert b.header.stamp.nanosec == 7 and b.voltage == 12.6 and b.current == -3.0 and b.percentage == 0.8
    assert math.isnan(b.charge) and math.isnan(b.temperature) and b.cell_voltage == [4.2, 4.2, 4.2]
    e = esc_to_msg(EscSample(5, np.array([6000.0, 6100, 6200, 6300]), np.full(4, 12.6), np.zeros(4),
                             np.full(4, 25.0), 2**32 + 3))
    assert e.rpm == [6000.0, 6100.0, 6200.0, 6300.0] and e.count == 3 and e.temperature_c == [25.0] * 4


# --- live: bridge process + in-process emulator ------------------------------------------------------
class Vehicle:
    """The emulator in a thread of the test process (its plant is readable for assertions)."""

    def __init__(self, url: str, key: bytes | None = None, drop: float = 0.0,
                 start_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        from borea_ros.mavlink.config import load_mavlink_config
        from borea_ros.mavlink.emulator import LinkFaults, VehicleEmulator
        from borea_ros.mavlink.emulator_cli import build_world
        from borea_ros.mavlink.link import MavLink

        cfg = load_mavlink_config()
        self.plant, sensors, board, _ = build_world(cfg, 0, None)
        self.plant.reset(start_m, 0.0)  # landed at start_m (L about config/site.yaml), heading 0
        self.link = MavLink.for_vehicle(url, cfg, key).open()
        faults = LinkFaults(drop, 0.0, 0.0)
        self.emu = VehicleEmulator(self.link, self.plant, sensors, cfg, board, faults, seed=0)
        self.stop = threading.Event()
        run = lambda: self.emu.run(realtime=True, stop=self.stop)  # noqa: E731
        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        self.link.close()


def start_bridge(domain: int, url: str, key_file: str = "") -> subprocess.Popen:
    cmd = [sys.executable, "-m", "borea_ros.nodes.mavlink_bridge", "--domain-id", str(domain),
           "-p", f'mavlink_url:="{url}"', "-p", f'signing_key:="{key_file}"']
    return subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def stop(p: subprocess.Popen) -> str:
    p.terminate()
    try:
        _, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    return err.decode()


def collect(domain: int, names: list[str], seconds: float) -> dict[str, list]:
    from borea_msgs_schema.topics import topic
    from borea_ros.middleware.base import make_backend

    out: dict[str, list] = {n: [] for n in names}
    be = make_backend("test_bridge_probe", domain)
    try:
        for n in names:
            be.create_subscription(topic(n), lambda m, n=n: out[n].append(m))
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            be.spin_once(0.02)
    finally:
        be.shutdown()
    return out


@pytest.mark.slow
def test_bridge_publishes_sensor_topics_and_arms_over_udp():
    from borea_ros.hw_runner import send_arm

    domain, port = 141, 25141
    br = start_bridge(domain, f"udpin:127.0.0.1:{port}")
    veh = Vehicle(f"udpout:127.0.0.1:{port}")
    try:
        got = collect(domain, ["/borea/imu", "/borea/mag", "/borea/gps/fix", "/borea/range", "/borea/battery",
                               "/borea/esc", "/borea/sensors/sync", "/borea/status"], 5.0)
        imu = got["/borea/imu"]
        assert len(imu) > 300       # 200 Hz once the bridge is up and the vehicle heartbeat pinned it
        assert abs(np.mean([m.linear_acceleration.z for m in imu[-100:]]) - 9.8) < 0.3  # FLU: +g up at rest
        assert got["/borea/mag"] and got["/borea/gps/fix"] and got["/borea/range"] and got["/borea/esc"]
        assert abs(got["/borea/gps/fix"][-1].latitude - 45.0625) < 1e-5
        syncs = got["/borea/sensors/sync"]
        steps = [s.step for s in syncs]
        assert len(syncs) > 100 and steps == sorted(set(steps))       # one per control tick, in order
        st = [s for a in got["/borea/status"] for s in a.status if s.name == "mavlink_bridge"][-1]
        values = {kv.key: kv.value for kv in st.values}
        assert values["link_healthy"] == "true" and int(values["link.accepted"]) > 300
        assert veh.emu.counters["arms"] == 0
        code, msg = send_arm(True, domain)
        assert code == 0, msg
        assert veh.emu.counters["arms"] == 1
        code, msg = send_arm(False, domain)
        assert code == 0 and veh.emu.counters["disarms"] == 1, msg
    finally:
        veh.close()
        err = stop(br)
    assert "Traceback" not in err


@pytest.mark.slow
def test_wrong_signing_key_never_arms(tmp_path):
    from borea_ros.hw_runner import send_arm

    k1, k2 = tmp_path / "gnc.key", tmp_path / "vehicle.key"
    k1.write_bytes(bytes(range(32)))
    k2.write_bytes(bytes(range(1, 33)))
    domain, port = 142, 25142
    br = start_bridge(domain, f"udpin:127.0.0.1:{port}", str(k1))
    veh = Vehicle(f"udpout:127.0.0.1:{port}", key=k2.read_bytes())
    try:
        time.sleep(1.5)
        waited: list[str] = []
        code, msg = send_arm(True, domain, progress=waited.append)  # waits arm_link_wait_s for the link
        assert code == 1 and "refused" in msg, msg                      # the link never became healthy
        assert waited and "waiting for the vehicle link" in waited[0], waited
        assert veh.emu.counters["arms"] == 0 and veh.link.counters["bad_signature"] == 0
    finally:
        veh.close()
        stop(br)


@pytest.mark.slow
def test_serial_link_through_a_pty_pair():
    import tty

    from borea_ros.hw_runner import send_arm

    m1, s1 = os.openpty()
    m2, s2 = os.openpty()
    for fd in (m1, s1, m2, s2):
        tty.setraw(fd)
    stop_pump = threading.Event()

    def pump() -> None:  # null-modem: what one side writes on its pty reaches the other
        import select

        while not stop_pump.is_set():
            try:
                r, _, _ = select.select([m1, m2], [], [], 0.05)
            except (OSError, ValueError):  # the test closed the pty pair
                return
            for fd in r:
                try:
                    data = os.read(fd, 4096)
                    os.write(m2 if fd == m1 else m1, data)
                except OSError:  # the test closed the pty pair
                    return

    threading.Thread(target=pump, daemon=True).start()
    domain = 143
    br = start_bridge(domain, f"{os.ttyname(s1)},115200")
    veh = Vehicle(f"{os.ttyname(s2)},115200")
    try:
        got = collect(domain, ["/borea/imu", "/borea/status"], 5.0)
        assert len(got["/borea/imu"]) > 100
        code, msg = send_arm(True, domain)
        assert code == 0 and veh.emu.counters["arms"] == 1, msg
    finally:
        veh.close()
        err = stop(br)
        stop_pump.set()
        for fd in (m1, s1, m2, s2):
            os.close(fd)
    assert "Traceback" not in err
