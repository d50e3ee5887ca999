"""Transport (issue 10 item 5): a serial device unplugged and plugged back during a run (pty), the
921600 baud default, the 14540 default port, and the raw link recorded as a .tlog that pymavlink's
own log reader reads back — accepted and rejected frames alike."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from borea_ros.mavlink import commands, convert
from borea_ros.mavlink.config import NodeId, load_mavlink_config
from borea_ros.mavlink.dialect import mavlink2 as m
from borea_ros.mavlink.link import MavLink
from borea_ros.mavlink.tlog import TlogWriter
from borea_ros.mavlink.url import parse_url
from borea_sim.signals import ImuSample

CFG = load_mavlink_config()


def test_serial_default_is_921600_and_udp_default_port_is_14540():
    assert CFG.link.serial_default_baud == 921600
    assert parse_url("/dev/ttyACM0", CFG.link.serial_default_baud).baud == 921600
    from borea_ros.mavlink.bridge_params import BridgeParams
    from borea_ros.params import load_node_params

    bridge = load_node_params("mavlink_bridge", params_type=BridgeParams)
    assert bridge.mavlink_url.endswith(":14540")
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    assert "14550" not in readme.replace("QGroundControl's 14550", "") and ":14540" in readme


def _pty(link_path: Path) -> tuple[int, int]:
    master, slave = os.openpty()
    tty.setraw(master)
    if link_path.is_symlink():
        link_path.unlink()
    link_path.symlink_to(os.ttyname(slave))
    return master, slave


def test_serial_device_unplugged_and_replugged_during_a_run(tmp_path):
    cfg = dataclasses.replace(CFG, link=dataclasses.replace(CFG.link, reconnect_period_s=0.05))
    dev = tmp_path / "ttyBOREA"                     # a stable name, as udev gives a USB adapter
    master, slave = _pty(dev)
    link = MavLink.for_gnc(f"{dev},921600", cfg).open()
    peer = m.MAVLink(None, 1, 1)
    try:
        def exchange(fd: int, n: int = 20) -> list:
            got: list = []
            for _ in range(n):
                os.write(fd, commands.vehicle_heartbeat(True).pack(peer))
                got += link.recv(0.02)
                link.send(commands.gnc_heartbeat())       # writes must never raise either
                if got:
                    break
            return got

        assert [x.get_type() for x in exchange(master)][:1] == ["HEARTBEAT"]
        os.close(master)                                 # unplug: the device goes away ...
        os.close(slave)
        dev.unlink()
        deadline = time.monotonic() + 2.0
        while link._transport.disconnects == 0 and time.monotonic() < deadline:
            link.recv(0.02)
            link.send(commands.gnc_heartbeat())
        assert link._transport.disconnects == 1 and link.is_open
        for _ in range(5):                               # ... and stays away for a while: no error, no spin
            assert link.recv(0.02) == []
        master, slave = _pty(dev)                        # plugged back (a new pty under the same name)
        got = []
        deadline = time.monotonic() + 2.0
        while not got and time.monotonic() < deadline:
            got = exchange(master, 5)
        assert [x.get_type() for x in got][:1] == ["HEARTBEAT"]
    finally:
        link.close()
        for fd in (master, slave):
            with contextlib.suppress(OSError):
                os.close(fd)


def test_tlog_records_accepted_and_rejected_frames_and_pymavlink_reads_it(tmp_path):
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    path = tmp_path / "mavlink.tlog"
    tlog = TlogWriter(path)
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", CFG, tlog=tlog).open()
    port = gnc.local_address[1]
    vehicle = MavLink.for_vehicle(f"udpout:127.0.0.1:{port}", CFG).open()
    stranger = MavLink(f"udpout:127.0.0.1:{port}", own=NodeId(7, 1), peer=CFG.gnc, params=CFG.link,
                       signing=CFG.signing, link_id=0).open()
    try:
        vehicle.send(commands.vehicle_heartbeat(False))
        stranger.send(commands.vehicle_heartbeat(True))                  # rejected: foreign source
        vehicle.send_raw(b"\xfe" * 300)                                  # junk: counted, not a frame
        imu = ImuSample(5_000_000, np.array([0.0, 0.0, 9.81]), np.zeros(3))
        vehicle.send(convert.highres_imu_from_samples(imu, None))
        time.sleep(0.05)
        got = gnc.recv(0.2)
        gnc.send(commands.gnc_heartbeat())                               # our own frames are recorded too
    finally:
        gnc.close()
        vehicle.close()
        stranger.close()
        tlog.close()
    assert [x.get_type() for x in got] == ["HEARTBEAT", "HIGHRES_IMU"] and gnc.counters["foreign_source"] == 1
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    seen = []
    while (msg := log.recv_match()) is not None:
        seen.append((msg.get_type(), msg.get_srcSystem(), msg.get_srcComponent(), msg._timestamp))
    assert [s[:3] for s in seen] == [("HEARTBEAT", 1, 1), ("HEARTBEAT", 7, 1), ("HIGHRES_IMU", 1, 1),
                                     ("HEARTBEAT", 1, 191)]
    assert all(abs(s[3] - time.time()) < 60 for s in seen)               # receive/send times, Unix s


@pytest.mark.slow
def test_unsigned_non_loopback_link_needs_insecure(tmp_path):
    import subprocess
    import sys

    from borea_ros.nodes.mavlink_bridge import check_link_security

    baud = CFG.link.serial_default_baud
    assert check_link_security("udpin:127.0.0.1:14540", False, False, baud) is None
    assert check_link_security("/dev/ttyACM0", False, False, baud) is None       # point to point
    assert check_link_security("udpin:0.0.0.0:14540", True, False, baud) is None  # signed
    assert check_link_security("udpin:0.0.0.0:14540", False, True, baud) is None  # --insecure
    assert "--insecure" in check_link_security("udpout:192.168.1.20:14540", False, False, baud)
    cmd = [sys.executable, "-m", "borea_ros.cli", "run", "hw", "--mavlink", "udpin:0.0.0.0:14540",
           "--out", str(tmp_path / "hw")]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=Path(__file__).parents[1])
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "--insecure" in p.stderr
