"""The node graph (one process per node) reproduces the batch simulator; bag; failure handling."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from borea_sim.mission.flight_log import read_log

REPO = Path(__file__).resolve().parent.parent
PAPER = REPO / "config" / "scenarios" / "paper.yaml"
pytestmark = pytest.mark.slow


def _domain(k: int) -> int:
    return 20 + (os.getpid() * 7 + k) % 200


@pytest.fixture(scope="module")
def graph_and_batch(tmp_path_factory):
    from borea_ros.runner import RunOptions, run_graph
    from borea_sim.mission.report import write_outputs
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    out = tmp_path_factory.mktemp("graph")
    code, run = run_graph(RunOptions(out, scenario=str(PAPER), duration_s=10.0, seed=1, domain_id=_domain(0),
                                     show=False, figures=False))
    cfg = load_sim_config()
    sc = load_scenario(PAPER)
    res = run_batch(cfg, sc, seed=1, duration_s=10.0)
    bdir = tmp_path_factory.mktemp("batch")
    write_outputs(bdir, res.log, sc, seed=1, duration_s=10.0, timing=cfg.gnc.timing, wall_s=res.wall_s,
                  figures=False)
    return code, run, out, bdir


def test_graph_log_equals_batch_log(graph_and_batch):
    code, run, out, bdir = graph_and_batch
    assert code == 0 and run.failed is None
    g, b = read_log(out / "log.csv"), read_log(bdir / "log.csv")
    assert list(g) == list(b) and len(g["t"]) == len(b["t"]) == 501
    diff = max(float(np.max(np.abs(np.nan_to_num(g[k]) - np.nan_to_num(b[k])))) for k in b)
    assert diff == 0.0  # bit for bit: the graph runs the same code on the same float64 values
    assert b["z"][-1] > 5.0  # the vehicle actually climbed (the comparison is not between two idle logs)
    assert (out / "summary.json").exists()


def test_bag_reads_back_with_jazzy_typestore(graph_and_batch):
    from rosbags.highlevel import AnyReader

    from borea_msgs_schema.typestore import jazzy_typestore

    _, _run, out, _ = graph_and_batch
    g = read_log(out / "log.csv")
    with AnyReader([out / "bag"], default_typestore=jazzy_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts["/borea/imu"] == 2001 and counts["/borea/cmd/rotors"] == 501
        assert counts["/borea/truth/state"] == 501 and counts["/clock"] == 501  # control ticks
        assert counts["/borea/truth/batch"] == 501  # one per control tick: 1 truth after reset, then 4 each
        # viewer-only topics at viewer_rate_hz (config/ros/common.yaml, 10 Hz): every 5th control tick (the
        # first may precede the recorder's match: these writers are not part of the start barrier)
        for t in ("/borea/truth/odometry", "/borea/nav/odometry", "/borea/guidance/reference"):
            msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(
                [c for c in reader.connections if c.topic == t])]
            ticks = [(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // 20_000_000 for m in msgs]
            assert ticks[-1] == 500 and ticks == list(range(500 - 5 * (len(ticks) - 1), 501, 5)), t
            assert len(ticks) >= 100, t
        assert 200 <= counts["/tf"] <= 202  # map -> base_link (navigation), map -> base_link_truth (plant)
        batches = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == "/borea/truth/batch"])]
    assert [len(m.truths) for m in batches] == [1] + [4] * 500
    every = [t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for m in batches for t in m.truths]
    assert every == [k * 5_000_000 for k in range(2001)]  # every plant step exactly once, in order
    with AnyReader([out / "bag"], default_typestore=jazzy_typestore()) as reader:
        cmds = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(
            [c for c in reader.connections if c.topic == "/borea/cmd/rotors"])]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in cmds]
    assert stamps == sorted(stamps) and stamps[-1] == 10 * 10**9
    assert np.array_equal(np.array([m.normalized for m in cmds])[:, 0], g["cmd1"])


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == pid:
                out.append(int(d.name))
    return out


def _cmdline(pid: int) -> str:
    try:
        return (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def test_killed_node_is_reported_and_no_orphans(tmp_path):
    runner = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--scenario", str(PAPER),
                               "--duration", "60", "--out", str(tmp_path / "o"),
                               "--domain-id", str(_domain(1)),
                               "-q"], stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        deadline = time.monotonic() + 30
        names = {"sensors", "navigation", "guidance", "control", "plant_sim"}
        started: set[str] = set()
        while time.monotonic() < deadline and started != names:  # the runner starts them one by one
            time.sleep(0.5)
            kids = _children(runner.pid)
            started = {n for n in names if any(f"--node-name {n}" in _cmdline(k) for k in kids)}
        assert started == names
        nav = next(k for k in kids if "--node-name navigation" in _cmdline(k))
        time.sleep(2.0)
        os.kill(nav, signal.SIGKILL)
        _, err = runner.communicate(timeout=30)
    finally:
        if runner.poll() is None:
            runner.kill()
    assert runner.returncode == 1
    assert "navigation" in err and "died" in err and "Traceback" not in err
    time.sleep(0.5)
    assert all(not Path(f"/proc/{k}").exists() or "borea_ros.nodes" not in _cmdline(k) for k in kids)


def _graph_equals_batch(tmp_path, common: list[str], domain: int, rows: int) -> tuple[dict, dict]:
    """`borea run sim` and `borea sim` with the same options: both logs, checked equal bit for bit."""
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    for args in (["run", "sim", *common, "--out", str(tmp_path / "g")],
                 ["sim", *common, "--out", str(tmp_path / "b")]):
        r = subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], cwd=REPO, env=env,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
    g, b = read_log(tmp_path / "g" / "log.csv"), read_log(tmp_path / "b" / "log.csv")
    assert len(g["t"]) == len(b["t"]) == rows
    assert max(float(np.max(np.abs(np.nan_to_num(g[k]) - np.nan_to_num(b[k])))) for k in b) == 0.0
    return g, b


def test_graph_with_pid_and_gnss_sensors_equals_batch(tmp_path):
    """`borea run sim --controller pid --sensors gnss` hands the law and the grade to the nodes through
    their parameters and flies bit for bit what `borea sim --controller pid --sensors gnss` flies."""
    common = ["--scenario", str(PAPER), "--duration", "10", "--seed", "2", "--controller", "pid",
              "--sensors", "gnss", "-q"]
    g, b = _graph_equals_batch(tmp_path, common, _domain(3), 501)
    assert b["z"][-1] > 0.2  # off the ground (pid on gnss climbs gently in 10 s)
    import json

    summary = json.loads((tmp_path / "g" / "summary.json").read_text())
    assert (summary["controller"], summary["sensor_grade"]) == ("pid", "gnss")
    # and the flight differs from the default (emc, rtk) one: the options really reached the nodes
    default = ["sim", "--scenario", str(PAPER), "--duration", "10", "--seed", "2", "-q", "--out",
               str(tmp_path / "d")]
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", *default], cwd=REPO, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0
    assert np.max(np.abs(read_log(tmp_path / "d" / "log.csv")["x_est"] - g["x_est"])) > 0


def test_graph_landing_equals_batch_and_touchdown_is_detected(tmp_path):
    """A hop (take-off to 2 m, landing): the supervisor's landing descent and land detector read the
    previous tick's thrust and the ultrasound up to the tick; the guidance node waits for both in
    lockstep, so the graph flies bit for bit what `borea sim` flies, touchdown and motor cut included."""
    import json

    hop = REPO / "config" / "scenarios" / "hop.yaml"
    common = ["--scenario", str(hop), "--duration", "15", "-q"]
    _, b = _graph_equals_batch(tmp_path, common, _domain(4), 751)
    assert b["phase_v"][-1] == 2 and b["z"][-1] < 0.01 and b["cmd1"][-1] == 0.0   # landed, motors idle
    events = json.loads((tmp_path / "b" / "summary.json").read_text())["supervisor_events"]
    assert any("touchdown detected" in e["text"] for e in events)


@pytest.mark.parametrize("flag", [["--controller", "lqr"], ["--sensors", "lidar"]])
def test_bad_controller_or_sensor_grade_is_one_line(tmp_path, flag):
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", "run", "sim", *flag, "--duration", "1",
                        "--out", str(tmp_path / "x")], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
