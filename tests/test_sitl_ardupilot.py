"""The whole chain through stock ArduPilot firmware (issue 19 item 5; ``pytest -m sitl``):

Borea plant (``ArdupilotPhysics``, JSON backend) → ArduPilot SITL's own sensor simulation and EKF →
the Lua board (hardware/ardupilot/scripts/borea_board.lua) → MAVLink → `borea run hw` → the EMC.

The SITL binary is not part of the project (nothing fetched or built from fetched source is): the test
runs the stock ``arducopter`` named by the environment variable ``BOREA_ARDUCOPTER`` and skips with one
line without it. A ground-station link (pymavlink, SITL's SERIAL0 on TCP 5760) selects GUIDED, as an
operator would, and watches the vehicle's own reports (heartbeat mode, SERVO_OUTPUT_RAW).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from borea_tools.harness.hil_parity import arm_when_ready, setpoint_when_ready
from tests.test_bridge import ROOT, stop

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

HW = Path(ROOT) / "hardware" / "ardupilot"
MODE_GUIDED, MODE_LAND = 4, 9
SITL_GCS_PORT = 5760          # SITL's SERIAL0 (TCP server)


def start_hw(domain: int, port: int, out: Path, duration_s: float = 600.0) -> subprocess.Popen:
    """`borea run hw` on udpin (ArduPilot's SERIAL2 is the UDP client), long enough for SITL's start."""
    cmd = [sys.executable, "-m", "borea_ros.cli", "run", "hw", "--mavlink", f"udpin:127.0.0.1:{port}",
           "--domain-id", str(domain), "--out", str(out), "-q", "--duration", str(duration_s)]
    return subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def _binary() -> str:
    path = os.environ.get("BOREA_ARDUCOPTER", "")
    if not path:
        pytest.skip("BOREA_ARDUCOPTER not set: no stock ArduPilot Copter SITL binary to fly")
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        pytest.skip(f"BOREA_ARDUCOPTER={path} is not an executable file")
    return path


@pytest.fixture(scope="module")
def client():
    import multiprocessing

    _binary()
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        yield pool


def _boost_thread(pid: int, name: str, priority: int, wait_s: float = 30.0) -> str:
    """SCHED_RR ``priority`` for the thread ``name`` of process ``pid`` once it exists (what a board's
    scheduler gives its scripting thread): at SITL's own RT priority its main thread held the CPU for
    whole time slices and the Lua board's 5 ms loop ran at ~1 Hz (docs/mavlink.md section 14).
    Returns the policy set, or why not."""
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        for task in Path(f"/proc/{pid}/task").iterdir():
            try:
                if (task / "comm").read_text().strip() == name:
                    os.sched_setscheduler(int(task.name), os.SCHED_RR, os.sched_param(priority))
                    return f"SCHED_RR {priority}"
            except OSError as exc:
                return f"not set: {exc}"
        time.sleep(0.2)
    return "not found"


class Chain:
    """Physics thread + SITL process + a ground-station link; `borea run hw` is started by the test."""

    def __init__(self, tmp: Path, gnc_port: int, scenario) -> None:
        import math

        from borea_ros.mavlink.ardupilot_physics import ArdupilotPhysics
        from borea_ros.mavlink.config import load_mavlink_config
        from borea_ros.mavlink.emulator_cli import build_world
        from borea_sim.sensors.suite import load_site
        from borea_sim.sim_config import load_sim_config

        cfg = load_mavlink_config()
        self.plant, _, board, _ = build_world(cfg, scenario.seed, None)
        self.plant.reset(scenario.initial_position_m, math.radians(scenario.initial_yaw_deg))
        us = load_sim_config().sensors.ultrasound
        self.physics = ArdupilotPhysics(self.plant, cfg.servo_outputs, ("127.0.0.1", 9002), board.v_max_V,
                                        (us.min_range_m, us.max_range_m))
        self.truth: list[tuple[float, np.ndarray, np.ndarray]] = []
        step = self.plant.step

        def logged(v):
            step(v)
            t = self.plant.truth()
            self.truth.append((time.monotonic(), np.array(t.position_L), np.array(t.velocity_L)))

        self.plant.step = logged
        self.stop_evt = threading.Event()
        # SITL and its physics stand for the vehicle, which the GNC's load never delays: SITL and the
        # physics thread get the vehicle's scheduling (config/realtime.yaml vehicle_rt_priority, as the
        # emulator) and SITL's Lua scripting thread one above (_boost_thread). Measured 2026-12-25: at
        # normal scheduling and load 10 SITL's clock ran at 0.7x the wall clock; at nice -10 its IMU
        # had 126-252 ms gaps (the GNC graph's RR beats any nice level)
        from borea_ros.realtime import elevate, load_realtime

        vehicle = load_realtime().scheduling.for_vehicle()
        sys.setswitchinterval(0.0005)            # the physics thread waits < 0.5 ms for the GIL

        def serve() -> None:
            elevate(vehicle)                     # this thread only (Linux: per-thread scheduling)
            self.physics.serve(stop=self.stop_evt)

        self.thread = threading.Thread(target=serve, daemon=True)
        self.thread.start()
        self.dir = tmp
        (tmp / "scripts").mkdir(parents=True, exist_ok=True)
        shutil.copy(HW / "scripts" / "borea_board.lua", tmp / "scripts")
        site = load_site()
        home = f"{site.home_latitude_deg},{site.home_longitude_deg},{site.home_altitude_m},90"  # ENU yaw 0
        cmd = [_binary(), "--model", "JSON:127.0.0.1", "--speedup", "1", "-I0", "--home", home,
               "--defaults", f"{HW / 'borea.parm'},{HW / 'sitl.parm'}",
               "--serial2", f"udpclient:127.0.0.1:{gnc_port}"]
        self.sitl_log = open(tmp / "sitl.log", "w")  # noqa: SIM115 - lives as long as the process
        self.sitl = subprocess.Popen(cmd, cwd=tmp, stdin=subprocess.DEVNULL, stdout=self.sitl_log,
                                     stderr=subprocess.STDOUT,
                                     preexec_fn=lambda: elevate(vehicle))
        os.environ["MAVLINK20"] = "1"
        from pymavlink import mavutil

        deadline = time.monotonic() + 60
        while True:
            try:
                self.gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{SITL_GCS_PORT}", source_system=255)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(1.0)
        self.gcs.wait_heartbeat(timeout=60)
        self.script_thread = _boost_thread(self.sitl.pid, "Scripting", vehicle.rt_priority + 1)
        self.reports: list = []
        self._rx_stop = threading.Event()
        self._rx = threading.Thread(target=self._recv, daemon=True)
        self._rx.start()

    def _recv(self) -> None:
        # the physics thread's priority too: it shares this process' GIL, and a normal-priority thread
        # holding it on a busy machine stalled the physics (and with it SITL's lockstep) for 126 ms
        from borea_ros.realtime import elevate, load_realtime

        elevate(load_realtime().scheduling.for_vehicle())
        while not self._rx_stop.is_set():
            msg = self.gcs.recv_match(type=["HEARTBEAT", "SERVO_OUTPUT_RAW", "STATUSTEXT"], blocking=True,
                                      timeout=0.5)
            if msg is not None and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
                self.reports.append((time.monotonic(), msg))

    def set_mode(self, mode: int) -> None:
        self.gcs.mav.set_mode_send(1, 1, mode)   # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Copter mode number

    def close(self) -> None:
        self._rx_stop.set()
        self._rx.join(5)
        self.gcs.close()
        self.sitl.terminate()
        try:
            self.sitl.wait(10)
        except subprocess.TimeoutExpired:
            self.sitl.kill()
        self.sitl_log.close()
        self.stop_evt.set()
        self.thread.join(5)
        self.physics.close()
        if self.truth:                           # for the figures in docs/mavlink.md: wall s, ENU x y z, v
            np.savetxt(self.dir / "truth.csv", [(t, *p, *v) for t, p, v in self.truth], delimiter=",",
                       header="wall_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s", fmt="%.4f")


def board_figures(tlog: Path, pwm_min: int = 1000, pwm_max: int = 2000) -> dict:
    """The Lua board's figures from the GNC's tlog: SERVO_OUTPUT_RAW while armed and not in LAND that
    equal (exactly) the PWM of one of the last three #139 sent (the board's loop lags the link by up to
    a loop), and the time from the last #139 before each "commands lost" to that report."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    f = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    cmds: list[list[int]] = []
    last_cmd_s, mode, armed, out = None, 0, False, {"outputs": 0, "exact": 0, "loss_after_s": []}
    while (m := f.recv_match()) is not None:
        kind = m.get_type()
        if kind == "SET_ACTUATOR_CONTROL_TARGET":
            span = pwm_max - pwm_min
            cmds.append([round(pwm_min + span * min(1.0, max(0.0, u))) for u in m.controls[:4]])
            last_cmd_s = m._timestamp
        elif kind == "HEARTBEAT" and m.get_srcComponent() == 1:
            mode, armed = int(m.custom_mode), bool(m.base_mode & 128)
        elif kind == "STATUSTEXT" and "commands lost" in m.text and last_cmd_s is not None:
            out["loss_after_s"].append(round(m._timestamp - last_cmd_s, 3))
        elif kind == "SERVO_OUTPUT_RAW" and cmds and armed and mode != MODE_LAND:
            out["outputs"] += 1
            out["exact"] += [m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw] in cmds[-3:]
    return out


def _sent_while_armed(tlog: Path):
    """The #139 the GNC sent while the vehicle's heartbeat said armed (to compare with the script's
    "applied" count at disarm: one per script loop that had a fresh command)."""
    from pymavlink import mavutil

    f, armed = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega"), False
    while (m := f.recv_match()) is not None:
        if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
            armed = bool(m.base_mode & 128)
        elif m.get_type() == "SET_ACTUATOR_CONTROL_TARGET" and armed:
            yield m


def _arm_and_fly(chain: Chain, client, domain: int, sc) -> list[float]:
    """GUIDED, arm (retried while ArduPilot's pre-arm checks refuse), fly ``sc``'s setpoints at their
    times; the error to each target at the end of its leg (the checkpoints)."""
    deadline = time.monotonic() + 180.0                     # ArduPilot's EKF and GNSS fix take a while:
    while True:                                             # its pre-arm checks refuse until then
        chain.set_mode(MODE_GUIDED)                         # refused, too, until it has a position
        code, msg = client.apply(arm_when_ready, (True, domain))
        if code == 0 or time.monotonic() > deadline:
            break
        time.sleep(2.0)
    assert code == 0, msg
    start = np.asarray(sc.initial_position_m)
    errors, t0 = [], None
    for k, sp in enumerate(sc.setpoints):
        if t0 is not None:
            time.sleep(max(0.0, t0 + sp.t_s - time.monotonic()))
            here = chain.plant.truth().position_L - start
            errors.append(float(np.linalg.norm(here - sc.setpoints[k - 1].position_m)))
        code, msg = client.apply(setpoint_when_ready, (sp.position_m, domain))
        assert code == 0, msg
        t0 = time.monotonic() - sp.t_s if t0 is None else t0
    time.sleep(max(0.0, t0 + sc.duration_s - time.monotonic()))
    errors.append(float(np.linalg.norm(chain.plant.truth().position_L - start - sc.setpoints[-1].position_m)))
    return errors


def _mission(name: str):
    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario

    sc = load_scenario(config_dir() / "scenarios" / f"{name}.yaml")
    return replace(sc, initial_position_m=(0.0, 0.0, 0.0))


def test_short_mission_through_ardupilot_sitl_then_uplink_loss_lands(tmp_path, client):
    sc = _mission("hil_short")
    domain, port = 176, 25176
    hw = start_hw(domain, port, tmp_path / "hw")
    chain = Chain(tmp_path / "sitl", port, sc)
    err = ""
    try:
        errors = _arm_and_fly(chain, client, domain, sc)
        t_cut = time.monotonic()
        err = stop(hw)                                          # the GNC goes away: #139 stops
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:                      # LAND, then disarm at touchdown
            hbs = [m for t, m in chain.reports if t > t_cut and m.get_type() == "HEARTBEAT"]
            if hbs and not hbs[-1].base_mode & 128:
                break
            time.sleep(0.5)
    finally:
        if hw.poll() is None:
            err = stop(hw)
        chain.close()
    texts = [m.text for _, m in chain.reports if m.get_type() == "STATUSTEXT" and m.text.startswith("Borea")]
    figures = {"errors_m": errors, **board_figures(tmp_path / "hw" / "mavlink.tlog"), "board_texts": texts,
               "script_thread": chain.script_thread,
               "sent_armed": sum(1 for _ in _sent_while_armed(tmp_path / "hw" / "mavlink.tlog"))}
    (tmp_path / "figures.json").write_text(json.dumps(figures))
    print(f"ArduPilot SITL chain: {figures}")
    assert "Traceback" not in err
    assert errors[-1] < 0.1, figures                            # the short mission through firmware
    assert figures["exact"] == figures["outputs"] > 0, figures  # #139 -> outputs exact in every frame
    hb = [m for t, m in chain.reports if t > t_cut and m.get_type() == "HEARTBEAT"]
    assert MODE_LAND in [m.custom_mode for m in hb]             # ArduPilot's own LAND after the loss
    assert hb and not hb[-1].base_mode & 128                    # disarmed at touchdown
    touchdown = [float(np.linalg.norm(v)) for t, p, v in chain.truth if t > t_cut and p[2] < 0.05]
    assert touchdown and touchdown[0] < 1.0, touchdown[:5]      # touchdown speed
    outs = [m for t, m in chain.reports if t < t_cut and m.get_type() == "SERVO_OUTPUT_RAW"]
    assert outs and all(1000 <= m.servo1_raw <= 2000 for m in outs)
    summary = json.loads((tmp_path / "hw" / "summary.json").read_text())
    bridge = summary["status"]["mavlink_bridge"]["values"]
    assert bridge["bridge.timesync_resyncs"] == "0"             # across ArduPilot's GNSS fix
    assert bridge["failsafes"] == "0"


def test_paper_mission_checkpoints_through_ardupilot_sitl(tmp_path, client):
    sc = _mission("paper")
    domain, port = 177, 25177
    hw = start_hw(domain, port, tmp_path / "hw")
    chain = Chain(tmp_path / "sitl", port, sc)
    try:
        errors = _arm_and_fly(chain, client, domain, sc)
    finally:
        err = stop(hw)
        chain.close()
    assert "Traceback" not in err
    assert max(errors) < 0.2, errors                            # every checkpoint within 0.2 m
