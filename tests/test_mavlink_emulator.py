"""VehicleEmulator ↔ GncLink over real loopback UDP, with a tiny fake plant and sensor suite.

The GNC end's clocks are driven from the emulator's simulation time, so every timeout is exact and the
tests are deterministic; the bytes still cross real sockets. The ``slow`` tests put independent peers
on the link: MAVProxy as a router, MAVSDK (C++) as the ground/companion side.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest

from borea_ros.mavlink import commands, convert, emulator_cli
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.emulator import LinkFaults, VehicleEmulator
from borea_ros.mavlink.gnc_link import GncLink
from borea_ros.mavlink.link import MavLink
from borea_ros.mavlink.samples import BatteryStateSample, EscSample
from borea_sim.board import FlightBoard
from borea_sim.signals import GpsSample, ImuSample, MagSample, RangeSample, RotorCommand, Truth
from borea_sim.sim_config import load_sim_config
from borea_sim.stack import build_board

CFG = load_mavlink_config()
SIM = load_sim_config()
V_MAX = SIM.vehicle.rotor.v_max_V


def make_board() -> FlightBoard:
    return build_board(SIM)
DT_NS = 5_000_000
G = 9.80665
KEY = bytes(range(32))
U = np.array([0.1, 0.2, 0.3, 0.4])


class FakePlant:
    """Records the voltages it is given; rotor speed ∝ voltage; resting on the ground unless told."""

    def __init__(self) -> None:
        self.dt_ns = DT_NS
        self.stamp_ns = 0
        self.voltages: list[np.ndarray] = []
        self.on_ground = True

    def step(self, voltage_V: np.ndarray) -> None:
        self.voltages.append(np.array(voltage_V, dtype=float))
        self.stamp_ns += self.dt_ns

    def truth(self) -> Truth:
        z = np.zeros(3)
        speed = (self.voltages[-1] if self.voltages else np.zeros(4)) * 80.0
        return Truth(self.stamp_ns, z, z, np.array([1.0, 0.0, 0.0, 0.0]), z, speed, z,
                     np.array([0.0, 0.0, G]), z, self.on_ground)


class FakeSensors:
    """IMU every step, mag at 20 Hz, GPS and range at 10 Hz (GPS valid 50 ms before delivery)."""

    def sample(self, truth: Truth):
        t = truth.stamp_ns
        k = t // DT_NS
        out = [ImuSample(t, truth.specific_force_B.copy(), np.array([0.01, -0.02, 0.03]))]
        if k % 20 == 0:
            out.append(GpsSample(t - 50_000_000, 45.0625, 7.6623, 240.0, 2, 0.01, 0.02))
            out.append(RangeSample(t, float(np.float32(1.23)), 0.2, 7.65, 0.35, 1e-4))
        if k % 10 == 0:
            out.append(MagSample(t, np.array([2.1e-5, 0.0, -4.2e-5])))
        return out


class Clock:
    def __init__(self) -> None:
        self.t_ns = 0

    def __call__(self) -> int:
        return self.t_ns


@dataclasses.dataclass
class World:
    gnc: GncLink
    emu: VehicleEmulator
    plant: FakePlant
    clock: Clock
    samples: list
    outcomes: list

    def run(self, steps: int, command: RotorCommand | None = None) -> None:
        for _ in range(steps):
            self.emu.step()
            self.clock.t_ns = self.emu.t_ns
            r = self.gnc.poll(0.002)
            self.samples += r.samples
            self.outcomes += r.outcomes
            if command is not None:  # stamped now, as control stamps each tick (the board drops older ones)
                self.gnc.send_rotors(dataclasses.replace(command, stamp_ns=self.clock.t_ns))

    def drain(self) -> None:
        """Collect anything still in flight after the last step (bounded wait)."""
        r = self.gnc.poll(0.05)
        self.samples += r.samples
        self.outcomes += r.outcomes

    def close(self) -> None:
        self.gnc.link.close()
        self.emu.link.close()


def make_world(gnc_key=None, vehicle_key=None, faults=None, cfg=CFG, gnc_listens=True) -> World:
    if gnc_listens:
        gl = MavLink.for_gnc("udpin:127.0.0.1:0", cfg, gnc_key).open()
        vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{gl.local_address[1]}", cfg, vehicle_key).open()
    else:
        vl = MavLink.for_vehicle("udpin:127.0.0.1:0", cfg, vehicle_key).open()
        gl = MavLink.for_gnc(f"udpout:127.0.0.1:{vl.local_address[1]}", cfg, gnc_key).open()
    clock = Clock()
    plant = FakePlant()
    emu = VehicleEmulator(vl, plant, FakeSensors(), cfg, make_board(), faults, seed=3)
    return World(GncLink(gl, cfg, monotonic_ns=clock, stamp_clock_ns=clock), emu, plant, clock, [], [])


@pytest.fixture
def world():
    w = make_world()
    yield w
    w.close()


def rotor_cmd(u=U, armed=True):
    return RotorCommand(0, np.zeros(4), np.asarray(u, dtype=float), armed)


def of(samples, kind):
    return [s for s in samples if isinstance(s, kind)]


def arm(w: World, steps: int = 10) -> None:
    w.run(2)
    w.gnc.request_arm(True)
    w.run(steps)
    assert [o.outcome for o in w.outcomes] == ["acked"]


# -- streams and decoding ----------------------------------------------------------------------------
def test_streams_decode_to_the_sim_signals(world):
    world.run(200)                                              # 1 s of simulated time
    world.drain()
    s = world.samples
    imu, mag, gps, rng = of(s, ImuSample), of(s, MagSample), of(s, GpsSample), of(s, RangeSample)
    assert 195 <= len(imu) <= 200 and len(mag) == 20 and len(gps) == 10 and len(rng) == 10
    assert all(np.array_equal(i.accel_B, np.float32([0.0, 0.0, G]).astype(float)) for i in imu)  # +g up
    assert np.allclose(imu[0].gyro_B, [0.01, -0.02, 0.03], rtol=1e-6)
    # vehicle spacing kept; the 5 ms sample came before the vehicle's first heartbeat pinned its address
    assert [i.stamp_ns for i in imu[:3]] == [10_000_000, 15_000_000, 20_000_000]
    assert world.gnc.link.counters["unpinned"] == 1
    assert gps[0].stamp_ns == 50_000_000 and gps[0].status == 2 and gps[0].h_std_m == 0.01  # validity time
    assert rng[0].range_m == float(np.float32(1.23)) and rng[0].stamp_ns == 100_000_000
    assert np.allclose(mag[0].field_B, [2.1e-5, 0.0, -4.2e-5], rtol=1e-6)
    battery = of(s, BatteryStateSample)
    assert len(battery) == 1 and battery[0].voltage_V == pytest.approx(V_MAX)
    esc = of(s, EscSample)
    assert len(esc) == 10 and np.array_equal(esc[0].rpm, np.zeros(4))
    sup = world.gnc.supervisor
    assert world.gnc.output.link_healthy and sup.counts["stream_acks"] == 5
    assert world.emu.interval_ns["HIGHRES_IMU"] == 5_000_000
    assert world.emu.interval_ns["GPS_RAW_INT"] == 100_000_000
    assert world.gnc.status().level == 0 and world.gnc.link.counters["bad_data"] == 0


def test_set_message_interval_decimates_and_disables():
    # the supervisor re-requests a stream silent for stream_retry_s: keep it out of this test's 2 s
    world = make_world(cfg=dataclasses.replace(CFG, link=dataclasses.replace(CFG.link, stream_retry_s=10.0)))
    world.run(20)                                               # the supervisor's own requests are done
    link = world.gnc.link
    link.send(commands.message_interval_command(m.MAVLINK_MSG_ID_GPS_RAW_INT, 0.5, CFG.vehicle))
    link.send(commands.message_interval_command(m.MAVLINK_MSG_ID_DISTANCE_SENSOR, -1e-6, CFG.vehicle))
    link.send(commands.message_interval_command(12345, 1.0, CFG.vehicle))
    link.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0))
    world.samples.clear()
    world.run(400)
    assert len(of(world.samples, GpsSample)) == 4 and of(world.samples, RangeSample) == []
    assert world.emu.counters["unsupported_commands"] == 1
    world.close()


# -- arming and rotor commands ------------------------------------------------------------------------
def test_arm_with_ack_and_rotor_commands_in_borea_order(world):
    world.run(2)
    world.run(5, rotor_cmd())                                   # disarmed: not forwarded
    assert world.gnc.counters["rotor_commands_blocked"] == 5
    assert all(not v.any() for v in world.plant.voltages)
    world.gnc.request_arm(True)
    world.run(3)
    assert [(o.outcome, o.attempts) for o in world.outcomes] == [("acked", 1)]
    assert world.emu.armed and world.gnc.output.vehicle_armed
    world.run(10, rotor_cmd())
    expect = np.float32(U).astype(float) * V_MAX                # controls[k-1] drives rotor k
    assert np.allclose(world.plant.voltages[-1], expect, rtol=1e-12)
    assert world.emu.counters["commands_applied"] >= 9
    world.gnc.request_arm(False)
    world.run(3, rotor_cmd())
    assert not world.emu.armed and not world.plant.voltages[-1].any()
    assert [o.outcome for o in world.outcomes] == ["acked", "acked"]


def test_board_fallback_after_the_command_timeout_and_handback(world):
    arm(world)
    world.run(10, rotor_cmd())
    n0 = len(world.plant.voltages)
    world.run(60)                                              # commands stop
    v = world.plant.voltages[n0:]
    expect = np.float32(U).astype(float) * V_MAX
    neutral = np.full(4, expect.mean())                        # a late command: its mean on every rotor
    p = world.emu.board.params                                 # config/board.yaml, in 5 ms steps below
    sent = [bool(np.allclose(x, expect)) for x in v]
    j = sent.index(False)
    assert abs(j - round(p.neutral_hold_after_s / 0.005)) <= 1 and not any(sent[j:])
    held = [bool(np.allclose(x, neutral)) for x in v]
    k = held.index(False, j)
    assert all(held[j:k]) and abs(k - round(p.command_timeout_s / 0.005)) <= 1
    assert not any(held[k:])                                   # then the board's own law
    assert all(x.any() for x in v[k:])                         # the fallback flies: the motors are not cut
    assert world.emu.counters["command_losses"] == 1 and world.emu.armed and world.emu.board.in_fallback
    world.run(5, rotor_cmd())                                  # commands resume: control handed back
    assert np.allclose(world.plant.voltages[-1], expect) and world.emu.counters["handbacks"] == 1


def test_arm_denied_when_not_on_ground(world):
    world.plant.on_ground = False
    world.run(2)
    world.gnc.request_arm(True)
    world.run(3)
    assert world.outcomes[0].outcome == "denied" and world.outcomes[0].result == m.MAV_RESULT_DENIED
    assert not world.emu.armed and world.gnc.status().level == 1


def test_arm_denied_without_gnc_heartbeat():
    w = make_world()
    raw = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()     # a GNC that never sends a heartbeat
    try:
        w.gnc.link.close()
        w.emu.link.close()
        w.emu.link = MavLink.for_vehicle(f"udpout:127.0.0.1:{raw.local_address[1]}", CFG).open()
        w.emu.step()
        raw.recv(0.5)
        raw.send(commands.arm_disarm_command(True, CFG.vehicle, 0))
        acks = []
        for _ in range(5):
            w.emu.step()
            acks += [x for x in raw.recv(0.01) if x.get_type() == "COMMAND_ACK"]
        assert [(a.command, a.result) for a in acks] == [(400, m.MAV_RESULT_TEMPORARILY_REJECTED)]
        assert (acks[0].target_system, acks[0].target_component) == (1, 191) and not w.emu.armed
    finally:
        raw.close()
        w.emu.link.close()


def test_arm_timeout_and_retries_against_a_silent_vehicle():
    gl = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    silent = MavLink.for_vehicle(f"udpout:127.0.0.1:{gl.local_address[1]}", CFG).open()
    clock = Clock()
    gnc = GncLink(gl, CFG, monotonic_ns=clock, stamp_clock_ns=clock)
    confirmations, outcomes = [], []
    try:
        for k in range(1, 500):                                # 2.5 s; heartbeats + IMU, never an ACK
            clock.t_ns = k * DT_NS
            if k % 200 == 1:
                silent.send(commands.vehicle_heartbeat(False))
            imu = ImuSample(clock.t_ns, np.zeros(3), np.zeros(3))
            silent.send(convert.highres_imu_from_samples(imu, None))
            if k == 5:
                gnc.request_arm(True)
            outcomes += gnc.poll(0.002).outcomes
            confirmations += [x.confirmation for x in silent.recv(0.0)
                              if x.get_type() == "COMMAND_LONG" and x.command == 400]
        assert confirmations == [0, 1, 2, 3]                    # 1 try + ack_retries=3, confirmation +1 each
        assert [(o.outcome, o.attempts) for o in outcomes] == [("timeout", 4)]
        assert gnc.supervisor.counts["arm_commands_sent"] == 4
    finally:
        gl.close()
        silent.close()


# -- signing ---------------------------------------------------------------------------------------------
def test_signed_world_arms():
    w = make_world(KEY, KEY)
    try:
        arm(w)
        w.run(5, rotor_cmd())
        assert w.plant.voltages[-1].any() and w.gnc.link.counters["bad_signature"] == 0
        assert w.emu.link.counters["accepted"] > 0 and w.emu.link.counters["unsigned"] == 0
    finally:
        w.close()


@pytest.mark.parametrize("gnc_listens", [True, False])
def test_wrong_key_never_arms(gnc_listens):
    quick = dataclasses.replace(CFG, link=dataclasses.replace(CFG.link, arm_link_wait_s=0.02))
    w = make_world(KEY, bytes(range(1, 33)), gnc_listens=gnc_listens, cfg=quick)
    try:
        w.run(100)
        w.gnc.request_arm(True)
        w.run(8)                                                # the arm waits 20 ms for the link
        assert [o.outcome for o in w.outcomes] == ["refused"]   # the GNC never saw a valid vehicle
        for c in range(4):                                      # and forcing the command does nothing
            w.gnc.link.send(commands.arm_disarm_command(True, CFG.vehicle, c))
        w.run(200)
        assert not w.emu.armed and w.emu.counters["arms"] == 0
        assert w.gnc.link.counters["accepted"] == 0 and w.emu.link.counters["accepted"] == 0
        if gnc_listens:   # the vehicle's frames reach us and fail; we never reply to an unauthenticated peer
            assert w.gnc.link.counters["bad_signature"] >= 300 and w.emu.link.counters["rx_frames"] == 0
        else:             # our heartbeats and 4 forced ARM commands reach the vehicle and fail
            assert w.emu.link.counters["bad_signature"] >= 5 and w.gnc.link.counters["rx_frames"] == 0
    finally:
        w.close()


# -- link faults -------------------------------------------------------------------------------------------
def test_drop_garbage_and_delay_are_survived():
    w = make_world(faults=LinkFaults(drop_probability=0.1, delay_s=0.02, garbage_probability=0.2))
    try:
        w.run(400)
        imu = of(w.samples, ImuSample)
        assert 300 < len(imu) < 400                              # ~10 % dropped
        assert w.emu.counters["garbage_injected"] > 50 and w.emu.counters["frames_dropped"] > 20
        c = w.gnc.link.counters
        assert c["bad_data"] > 0 and c["truncated"] > 0
        assert w.gnc.timesync.offset_ns == 20_000_000            # the 20 ms delay seen by the time sync
        assert all(np.array_equal(i.accel_B, np.float32([0, 0, G]).astype(float)) for i in imu)
        assert w.gnc.supervisor.counts["heartbeats"] >= 1 and w.gnc.supervisor.counts["stream_acks"] >= 1
        with pytest.raises(ValueError, match="drop_probability"):
            LinkFaults(drop_probability=1.5)
    finally:
        w.close()


# -- the CLI -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("argv, match", [
    ([], "--mavlink"),
    (["--mavlink", "udpout:127.0.0.1:1", "--drop", "2"], "probability"),
    (["--mavlink", "udpout:127.0.0.1:1", "--delay-ms", "-3"], ">= 0"),
    (["--mavlink", "nonsense"], "unsupported MAVLink URL"),
    (["--mavlink", "udpout:127.0.0.1:1", "--signing-key", "/nonexistent/key"], "not found"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, match, capsys):
    assert emulator_cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


def test_cli_runs_the_emulator_paced_by_the_wall_clock(monkeypatch, tmp_path: Path):
    monkeypatch.setattr(emulator_cli, "build_world",
                        lambda cfg, seed, scenario: (FakePlant(), FakeSensors(), make_board(), 1))
    key = tmp_path / "key"
    key.write_bytes(KEY)
    # the emulator's pacing clock, virtual: it advances only when the emulator sleeps, so the test sees
    # the pacing the emulator asks for, not how fast this machine is (borea bench measures that)
    import borea_ros.mavlink.emulator as emulator_module

    clock = {"t": 0.0, "slept": 0.0}

    def fake_sleep(s: float) -> None:
        clock["t"] += s
        clock["slept"] += s

    monkeypatch.setattr(emulator_module, "time", types.SimpleNamespace(
        perf_counter=lambda: clock["t"], sleep=fake_sleep))
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", CFG, KEY).open()
    try:
        rc = emulator_cli.main(["--mavlink", f"udpout:127.0.0.1:{gnc.local_address[1]}", "--signing-key",
                                str(key), "--duration", "0.3", "--seed", "1"])
        got = gnc.recv(0.5)
        got += gnc.recv(0.05)
        assert rc == 0 and abs(clock["slept"] - 0.3) < 0.006   # paced: slept one step per 5 ms of sim time
        kinds = [x.get_type() for x in got]
        assert kinds.count("HIGHRES_IMU") >= 55 and "HEARTBEAT" in kinds
        assert gnc.counters["bad_signature"] == 0 and gnc.counters["accepted"] == len(got)
    finally:
        gnc.close()


# -- independent peers (slow) ------------------------------------------------------------------------
def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_realtime(emu: VehicleEmulator):
    stop = threading.Event()
    th = threading.Thread(target=emu.run, kwargs={"realtime": True, "stop": stop}, daemon=True)
    th.start()
    return stop, th


MAVPROXY = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent))


@pytest.mark.slow
@pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed (pip install mavproxy)")
def test_mavproxy_router_carries_heartbeat_arming_and_rotor_commands(tmp_path: Path):
    p1, p2 = free_udp_port(), free_udp_port()
    home = tmp_path / "home"
    home.mkdir()
    proc = subprocess.Popen(
        [MAVPROXY, f"--master=udpin:127.0.0.1:{p1}", f"--out=udpout:127.0.0.1:{p2}", "--no-state", "--mav20",
         "--daemon", "--non-interactive"],
        env={**os.environ, "HOME": str(home)}, cwd=home, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    gl = MavLink.for_gnc(f"udpin:127.0.0.1:{p2}", CFG).open()
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{p1}", CFG).open()
    plant = FakePlant()
    emu = VehicleEmulator(vl, plant, FakeSensors(), CFG, make_board())
    stop, th = run_realtime(emu)
    gnc = GncLink(gl, CFG)
    outcomes, requested = [], False
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and emu.counters["commands_applied"] < 20:
            outcomes += gnc.poll(0.02).outcomes
            if gnc.output.link_healthy and not requested:
                gnc.request_arm(True)
                requested = True
            if gnc.output.rotors_allowed:
                gnc.send_rotors(rotor_cmd())
        assert [o.outcome for o in outcomes] == ["acked"]
        assert emu.counters["commands_applied"] >= 20 and emu.armed
        assert np.allclose(plant.voltages[-1], np.float32(U).astype(float) * V_MAX)
        assert gnc.supervisor.counts["heartbeats"] >= 1 and gl.counters["bad_data"] == 0
    finally:
        stop.set()
        th.join(5)
        proc.terminate()
        log = proc.communicate(timeout=20)[0].decode(errors="replace")
        gl.close()
        vl.close()
    assert "Detected vehicle 1:1" in log and "COMPONENT_ARM_DISARM: ACCEPTED" in log


def _mavsdk_available() -> bool:
    try:
        import mavsdk  # noqa: F401
    except Exception:
        return False
    return True


@pytest.mark.slow
@pytest.mark.skipif(not _mavsdk_available(), reason="mavsdk not installed (pip install mavsdk)")
def test_mavsdk_discovers_arms_and_commands_the_emulator():
    from mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
    from mavsdk.plugins.telemetry import Telemetry

    port = free_udp_port()
    sdk = Mavsdk(Configuration.create_manual(CFG.gnc.system_id, CFG.gnc.component_id, True))
    assert int(sdk.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{port}", CFG).open()
    plant = FakePlant()
    emu = VehicleEmulator(vl, plant, FakeSensors(), CFG, make_board())
    stop, th = run_realtime(emu)
    try:
        system = sdk.first_autopilot(10.0)
        assert system is not None and system.get_system_id() == 1 and 1 in system.component_ids()
        direct = MavlinkDirect(system)
        imu_json: list[str] = []
        handle = direct.subscribe_message("HIGHRES_IMU", lambda msg, _: imu_json.append(msg.fields_json))
        deadline = time.monotonic() + 5.0                       # MAVSDK heartbeats at 1 Hz: wait for one
        while emu._last_gnc_hb_ns is None and time.monotonic() < deadline:
            time.sleep(0.05)
        Action(system).arm()                                    # raises unless COMMAND_ACK ACCEPTED
        deadline = time.monotonic() + 5.0
        telemetry = Telemetry(system)
        while not telemetry.armed() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert telemetry.armed() and emu.armed                  # MAVSDK read base_mode bit 128
        fields = {"time_usec": 0, "group_mlx": 0, "target_system": 1, "target_component": 1,
                  "controls": [*U.tolist(), 0.0, 0.0, 0.0, 0.0]}
        for _ in range(10):
            direct.send_message(MavlinkMessage("SET_ACTUATOR_CONTROL_TARGET", CFG.gnc.system_id,
                                               CFG.gnc.component_id, 1, 1, json.dumps(fields)))
            time.sleep(0.02)
        assert emu.counters["commands_applied"] >= 5
        assert np.allclose(plant.voltages[-1], np.float32(U).astype(float) * V_MAX)
        direct.unsubscribe_message(handle)
        imu = json.loads(imu_json[-1])                          # an independent decoder read our frames
        assert math.isclose(imu["zacc"], -G, rel_tol=1e-6) and imu["fields_updated"] & 63 == 63
        assert math.isclose(imu["ygyro"], 0.02, rel_tol=1e-6)   # FLU -0.02 → FRD +0.02
    finally:
        stop.set()
        th.join(5)
        vl.close()
        sdk.destroy()


def test_real_plant_and_sensor_suite_behind_the_link():
    from borea_sim.config import config_dir

    scenario = config_dir() / "scenarios" / "paper.yaml"
    plant, sensors, board, seed = emulator_cli.build_world(CFG, None, scenario)
    v_max = board.v_max_V
    assert seed == 1 and plant.dt_ns == DT_NS
    gl = MavLink.for_gnc("udpin:127.0.0.1:0", CFG).open()
    vl = MavLink.for_vehicle(f"udpout:127.0.0.1:{gl.local_address[1]}", CFG).open()
    clock = Clock()
    w = World(GncLink(gl, CFG, monotonic_ns=clock, stamp_clock_ns=clock),
              VehicleEmulator(vl, plant, sensors, CFG, board), plant, clock, [], [])
    try:
        w.run(200)
        imu = of(w.samples, ImuSample)
        accel = np.array([i.accel_B for i in imu])
        assert abs(accel[:, 2].mean() - G) < 0.3 and np.abs(accel[:, :2].mean(axis=0)).max() < 0.3  # at rest
        fix = of(w.samples, GpsSample)[-1]
        assert fix.status == 2 and abs(fix.latitude_deg) <= 90 and fix.h_std_m > 0
        w.gnc.request_arm(True)
        w.run(3)
        assert [o.outcome for o in w.outcomes] == ["acked"]
        w.run(100, rotor_cmd(np.full(4, 0.5)))
        assert np.allclose(w.emu.voltage_V, 0.5 * v_max)
        rpm = of(w.samples, EscSample)[-1].rpm
        assert np.all(rpm > 1000) and np.ptp(rpm) < 0.05 * rpm.mean()   # the four rotors spun up alike
    finally:
        w.close()
