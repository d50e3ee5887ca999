"""`borea setpoint` against a live realtime graph: accepted targets move the vehicle, bad ones don't."""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from borea_sim.mission.flight_log import read_log

REPO = Path(__file__).resolve().parent.parent


def _borea(*args, timeout=20):
    return subprocess.run([sys.executable, "-m", "borea_ros.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


@pytest.mark.slow
def test_bad_setpoint_is_rejected_by_the_cli_without_a_graph():
    r = _borea("setpoint", "0", "0", "nan", "--domain-id", "231")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not finite" in r.stderr
    r = _borea("setpoint", "500", "0", "10", "--domain-id", "231")
    assert r.returncode == 2 and "geofence" in r.stderr


@pytest.mark.slow
def test_no_guidance_is_exit_1():
    r = _borea("setpoint", "1", "0", "5", "--domain-id", str(30 + os.getpid() % 150))
    assert r.returncode == 1 and "no guidance node" in r.stderr


def _status(backend, name, timeout):
    from borea_msgs_schema.topics import topic

    seen = {}
    sub = backend.create_subscription(topic("/borea/status"), lambda m: seen.update(
        {s.name: s for s in m.status}))
    deadline = time.monotonic() + timeout
    while name not in seen and time.monotonic() < deadline:
        backend.spin_once(0.1)
    sub.close()
    return seen.get(name)


@pytest.mark.slow
def test_setpoints_on_a_realtime_graph(tmp_path):
    from borea_msgs_schema.topics import topic
    from borea_ros import convert
    from borea_ros.middleware.base import make_backend

    dom = 20 + (os.getpid() * 11) % 200
    out = tmp_path / "rt"
    runner = subprocess.Popen([sys.executable, "-m", "borea_ros.cli", "run", "sim", "--realtime",
                               "--duration",
                               "14", "--out", str(out), "--domain-id", str(dom), "-q"], cwd=REPO,
                              stderr=subprocess.PIPE, text=True)
    backend = make_backend("test_probe", dom)
    try:
        got = []
        backend.create_subscription(topic("/borea/setpoint"), got.append)
        st = _status(backend, "guidance", 20)
        assert st is not None
        # bad setpoint from the CLI: exit 2, nothing on the wire
        r = _borea("setpoint", "0", "0", "80", "--domain-id", str(dom))
        assert r.returncode == 2 and "altitude" in r.stderr
        r = _borea("setpoint", "0", "0", "2", "--domain-id", str(dom))
        assert r.returncode == 0, r.stderr
        assert "accepted" in r.stdout
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            backend.spin_once(0.05)
        assert len(got) == 1 and got[0].point.z == 2.0
        # raw bad setpoints from "any ROS tool": guidance warns and keeps the target
        pub = backend.create_publisher(topic("/borea/setpoint"))
        while pub.matched_count < 2:
            backend.spin_once(0.05)
        for bad in ((math.nan, 0.0, 2.0), (0.0, 300.0, 2.0)):
            pub.publish(convert.setpoint_msg(time.time_ns(), bad))
            deadline = time.monotonic() + 5
            st = None
            while time.monotonic() < deadline:
                st = _status(backend, "guidance", 1)
                if st is not None and int(st.level) == 1:
                    break
            assert st is not None and int(st.level) == 1 and "rejected" in st.message
            values = {kv.key: kv.value for kv in st.values}
            assert values["target_m"] == "0,0,2"
        _, err = runner.communicate(timeout=40)
    finally:
        backend.shutdown()
        if runner.poll() is None:
            runner.kill()
    assert runner.returncode == 0, err
    log = read_log(out / "log.csv")
    assert np.nanmax(log["z"]) > 1.0        # the accepted target moved the vehicle
    assert np.nanmax(log["z"]) < 3.0        # and the rejected ones did not
    assert np.nanmax(np.abs(log["y"])) < 1.0
