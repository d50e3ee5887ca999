"""The node graph on real ROS 2 Jazzy rclpy (Fast DDS, from PyPI), all-rclpy and mixed with Cyclone DDS.

Every process here is a real rclpy node (``borea_msgs`` built by rosidl, ``make ros``): no fakes. The
lockstep logs must equal ``borea sim``'s bit for bit, the same bar as the embedded graph. A mixed graph
(navigation and control on rclpy/Fast DDS, the rest and the recorder on the embedded Cyclone DDS) is the
cross-vendor proof. The CLI tools (topics, echo, setpoint, arm) run against a live rclpy graph.

Skipped where rclpy and borea_msgs are not importable, except in CI (``CI`` set), where `make test`
built them: there a missing ROS build fails instead of hiding behind a skip.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from borea_ros.middleware.base import rclpy_status
from borea_sim.design.odometry import predictor_covariance
from borea_sim.mission.flight_log import read_log
from borea_sim.sim_config import load_sim_config

REPO = Path(__file__).resolve().parent.parent
PAPER = REPO / "config" / "scenarios" / "paper.yaml"
_OK, _WHY = rclpy_status()
if not _OK and os.environ.get("CI"):
    raise RuntimeError(f"CI without a usable rclpy backend: {_WHY} (make test runs `make ros`)")
pytestmark = [pytest.mark.slow, pytest.mark.timeout(900),
              pytest.mark.skipif(not _OK, reason=f"rclpy backend unavailable: {_WHY}")]


def _domain(k: int) -> int:
    return 20 + (os.getpid() * 13 + 37 * k) % 200


@pytest.fixture(scope="module")
def batch_log(tmp_path_factory):
    from borea_sim.mission.report import write_outputs
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    cfg, sc = load_sim_config(), load_scenario(PAPER)
    res = run_batch(cfg, sc, seed=sc.seed, duration_s=sc.duration_s)
    out = tmp_path_factory.mktemp("batch")
    write_outputs(out, res.log, sc, seed=sc.seed, duration_s=sc.duration_s, timing=cfg.gnc.timing,
                  wall_s=res.wall_s, figures=False)
    return read_log(out / "log.csv")


def _assert_equal_logs(path: Path, batch: dict) -> None:
    g = read_log(path)
    assert list(g) == list(batch) and len(g["t"]) == len(batch["t"]) == 5001  # 100 s at 50 Hz, + t = 0
    diff = max(float(np.max(np.abs(np.nan_to_num(g[k]) - np.nan_to_num(batch[k])))) for k in batch)
    assert diff == 0.0  # bit for bit: the same GNC code on the same float64 values, whatever the wire
    # the mission was flown: climb to 30 m, 45 m east, end at 15 m
    assert g["z"].max() > 29.0 and g["x"][-1] > 44.0 and abs(g["z"][-1] - 15.0) < 0.5


def test_paper_mission_on_rclpy_equals_batch(tmp_path, batch_log):
    """`BOREA_MIDDLEWARE=rclpy borea run sim --scenario config/scenarios/paper.yaml`: every node and the
    recorder are rclpy nodes; the lockstep mission completes and its log equals `borea sim`'s."""
    out = tmp_path / "rclpy"
    env = {**os.environ, "BOREA_MIDDLEWARE": "rclpy"}
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--scenario", str(PAPER),
                        "--out", str(out), "--domain-id", str(_domain(0)), "-q"],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Traceback" not in r.stderr
    _assert_equal_logs(out / "log.csv", batch_log)
    # the bag was recorded through rclpy raw subscriptions and reads back with rosbags' Jazzy types
    from rosbags.highlevel import AnyReader

    from borea_msgs_schema.typestore import jazzy_typestore

    with AnyReader([out / "bag"], default_typestore=jazzy_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/borea/cmd/rotors"] == 5001 and counts["/borea/imu"] >= 20000


def test_mixed_graph_cyclone_and_fastdds_equals_batch(tmp_path, batch_log):
    """Cross-vendor: navigation and control on rclpy/Fast DDS, plant_sim, sensors, guidance and the
    recorder on the embedded Cyclone DDS: the same log as `borea sim`."""
    from borea_ros.runner import RunOptions, run_graph

    out = tmp_path / "mixed"
    code, run = run_graph(RunOptions(out, scenario=str(PAPER), domain_id=_domain(1), show=False,
                                     figures=False, record_bag=False,
                                     middleware="navigation=rclpy,control=rclpy,dds"))
    assert run.middleware == {"sensors": "dds", "navigation": "rclpy", "guidance": "dds", "control": "rclpy",
                              "plant_sim": "dds", "recorder": "dds"}
    assert code == 0 and run.failed is None
    _assert_equal_logs(out / "log.csv", batch_log)


def test_bad_middleware_spec_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--middleware",
                        "navgation=rclpy", "--out", str(tmp_path / "x"), "--duration", "1"],
                       cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "unknown node 'navgation'" in r.stderr


def _borea(*args, env, timeout=120):  # generous: a python start with rclpy takes seconds on a busy CPU
    return subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_cli_tools_against_a_realtime_rclpy_graph(tmp_path):
    """`borea topics`, `borea echo`, `borea setpoint`, `borea arm`/`disarm` (themselves on rclpy) against a
    realtime graph of rclpy nodes, and a plain rclpy node that lists the graph's ROS nodes."""
    dom = _domain(2)
    env = {**os.environ, "BOREA_MIDDLEWARE": "rclpy", "ROS_DOMAIN_ID": str(dom)}
    out = tmp_path / "rt"
    runner = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--realtime",
                               "--duration", "600", "--out", str(out), "-q"], cwd=REPO, env=env,
                              stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
    try:
        r = None
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:  # the graph is up once navigation publishes its estimate
            r = _borea("echo", "/borea/nav/odometry", "--count", "1", "--timeout", "5", env=env)
            if r.returncode == 0:
                break
        assert r is not None and r.returncode == 0, r.stderr
        assert "frame_id: map" in r.stdout and "child_frame_id: base_link" in r.stdout
        odom = [d for d in yaml.safe_load_all(r.stdout) if d][-1]  # covariances from the predictors
        want = predictor_covariance(load_sim_config())
        assert np.allclose(np.reshape(odom["pose"]["covariance"], (6, 6)), want.pose)
        # the twist's linear block is published in base_link (R_LBᵀ C R_LB, at whatever attitude the estimate
        # has): its eigenvalues are the predictors' (rotation-invariant; the velocity-aided horizontal and the
        # position-only vertical variance differ, so the diagonal alone moves with a fraction of a degree)
        got = np.reshape(odom["twist"]["covariance"], (6, 6))
        assert np.allclose(np.linalg.eigvalsh(got[:3, :3]), np.linalg.eigvalsh(want.twist_L[:3, :3]))
        assert np.allclose(np.diag(got)[3:], np.diag(want.twist_L)[3:])

        r = _borea("topics", env=env)
        assert r.returncode == 0
        listed = dict(line.split(" ", 1) for line in r.stdout.splitlines())
        assert listed["/borea/imu"] == "[sensor_msgs/msg/Imu]"
        assert listed["/borea/cmd/rotors"] == "[borea_msgs/msg/RotorCommand]"
        assert "/rosout" in listed  # an rclpy-only topic: the listing sees the rclpy nodes themselves

        r = _borea("disarm", env=env)  # on the ground at O: disarm and re-arm are both acknowledged
        assert r.returncode == 0 and "plant_sim" in r.stdout, r.stderr
        r = _borea("arm", env=env)
        assert r.returncode == 0 and "plant_sim" in r.stdout, r.stderr
        r = _borea("setpoint", "0", "0", "3", env=env)
        assert r.returncode == 0 and "accepted by guidance" in r.stdout, r.stderr
        # the setpoint reaches the plant: guidance plans towards it and control commands the rotors
        deadline, climbing = time.monotonic() + 120, False
        while not climbing and time.monotonic() < deadline:
            r = _borea("echo", "/borea/guidance/state", "--count", "1", "--timeout", "5", env=env)
            docs = [d for d in yaml.safe_load_all(r.stdout) if d]
            climbing = bool(docs) and docs[-1]["position_m"][2] > 0.05
        assert climbing
        want = {"plant_sim", "sensors", "navigation", "guidance", "control", "borea_runner"}
        assert want <= _ros_node_names(dom, want)
    finally:
        if runner.poll() is None:
            runner.terminate()
        _, err = runner.communicate(timeout=120)
    assert runner.returncode == 0, err[-2000:]
    assert "Traceback" not in err
    log = read_log(out / "log.csv")
    assert float(np.nanmax(log["z_ref"])) <= 3.0 + 1e-9  # guidance planned to the target of `borea setpoint`
    after = log["z_ref"] > 0.05
    assert after.any() and float(np.nanmax(log["cmd1"][after])) > 0.0  # the re-armed rotors were driven


def _ros_node_names(domain: int, want: set[str]) -> set[str]:
    """The node names a plain rclpy node sees (``ros2 node list``), in a child process of its own."""
    code = ("import rclpy, time\n"
            "from borea_ros.middleware.rclpy_backend import ensure_fastdds_profile\n"
            "ensure_fastdds_profile()\n"
            f"rclpy.init(args=[], domain_id={domain})\n"
            "n = rclpy.create_node('probe')\n"
            "seen = set()\n"
            "t = time.monotonic() + 30\n"
            f"while time.monotonic() < t and not {want!r} <= seen:\n"
            "    rclpy.spin_once(n, timeout_sec=0.2)\n"
            "    seen = {name for name, ns in n.get_node_names_and_namespaces()}\n"
            "print(' '.join(sorted(seen)))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return set(r.stdout.split())
