"""`borea run hw` against a board whose MAVLink stack is MAVSDK's (issue 19 item 4; registry-only, CI).

MAVSDK (PyPI ``mavsdk``, C++ core) plays the autopilot: its heartbeat, its ActionServer's arming
handshake, its encoder for every frame the GNC receives and its decoder for every frame the GNC sends
(:mod:`borea_ros.mavlink.mavsdk_board`); the project's plant, sensors and board rules stand behind it.
Two boards: one that answers SET_MESSAGE_INTERVAL (511), and MAVSDK's default that never does.
Skipped with one line if MAVSDK cannot start here. No wall-clock assertion: the flight is judged by the
plant's truth, the link by counts.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
import pytest

from borea_tools.harness.hil_parity import arm_when_ready, setpoint_when_ready
from tests.test_bridge import collect, stop
from tests.test_hw_e2e import start_hw

pytestmark = pytest.mark.slow


def _mavsdk_or_skip() -> None:
    from borea_ros.mavlink.config import load_mavlink_config
    from borea_ros.mavlink.mavsdk_board import MavsdkLink, MavsdkUnavailable

    try:
        MavsdkLink("udpout:127.0.0.1:9", load_mavlink_config()).close()
    except MavsdkUnavailable as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def client():
    """DDS client calls in a separate process (as tests/test_hw_e2e.py: the board thread must not be
    paused by a participant's set-up in this process)."""
    import multiprocessing

    _mavsdk_or_skip()
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        yield pool


def _probe(domain: int, seconds: float) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """mavlink_bridge's (level, message) on /borea/status and (level, msg) of its /rosout records."""
    got = collect(domain, ["/borea/status", "/rosout"], seconds)
    status = [(int(s.level), s.message) for a in got["/borea/status"] for s in a.status
              if s.name == "mavlink_bridge"]
    logs = [(int(r.level), r.msg) for r in got["/rosout"] if r.name.endswith("mavlink_bridge")]
    return status, logs


def fly_against_mavsdk(domain: int, tmp_path, client, ack_message_interval: bool) -> dict:
    """Arm and fly config/scenarios/hil_short.yaml through `borea run hw` + the MAVSDK board."""
    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario
    from borea_tools.harness.hil_parity import MISSION, EmulatorThread

    sc = replace(load_scenario(config_dir() / MISSION), initial_position_m=(0.0, 0.0, 0.0))
    port = 25000 + domain
    hw = start_hw(domain, port, tmp_path / "hw")
    veh = EmulatorThread(f"udpout:127.0.0.1:{port}", sc, stack="mavsdk",
                         ack_message_interval=ack_message_interval)
    out: dict = {}
    try:
        probe = client.apply_async(_probe, (domain, 40.0))
        time.sleep(3.0)
        code, msg = client.apply(arm_when_ready, (True, domain))
        assert code == 0, msg                                     # arm acked by MAVSDK's ActionServer
        t0 = None
        for k, sp in enumerate(sc.setpoints):
            if t0 is not None:
                time.sleep(max(0.0, t0 + sp.t_s - time.monotonic()))
                here = veh.plant.truth().position_L
                assert np.linalg.norm(here - sc.setpoints[k - 1].position_m) < 0.5, here
            code, msg = client.apply(setpoint_when_ready, (sp.position_m, domain))
            assert code == 0, msg
            t0 = time.monotonic() - sp.t_s if t0 is None else t0
        time.sleep(max(0.0, t0 + sc.duration_s - time.monotonic()))
        out["end"] = veh.plant.truth().position_L - np.asarray(sc.setpoints[-1].position_m)
    finally:
        err = stop(hw)                                            # the graph first (see test_hw_e2e)
        if "end" in out:                                          # every #139 the GNC sent is in now
            c = veh.emu.counters
            out["applied"] = sum(c[k] for k in ("commands_applied", "commands_stale",   # decoded by MAVSDK
                                                "commands_ignored_disarmed", "commands_ignored_latched"))
            out["link"] = dict(veh.link.counters)
        veh.close()
        print(err[-3000:])
    out["status"], out["logs"] = probe.get(timeout=120)
    assert "Traceback" not in err
    out["summary"] = json.loads((tmp_path / "hw" / "summary.json").read_text())
    out["sent_139"], out["rate_hz"] = _sent_139(tmp_path / "hw" / "mavlink.tlog")
    return out


def _sent_139(tlog) -> tuple[int, float]:
    """#139 frames the GNC sent (its tlog) and their mean rate (reported, not judged: machine timing)."""
    import os

    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    stamps = []
    while (msg := log.recv_match(type="SET_ACTUATOR_CONTROL_TARGET")) is not None:
        if msg.get_srcComponent() == 191:
            stamps.append(msg._timestamp)
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else 0.0
    return len(stamps), rate


def _common_checks(r: dict) -> dict:
    bridge = r["summary"]["status"]["mavlink_bridge"]["values"]
    err = float(np.linalg.norm(r["end"]))
    print(f"end error {err:.3f} m, #139 decoded by MAVSDK {r['applied']} of {r['sent_139']} sent "
          f"({r['rate_hz']:.1f} Hz mean)")
    assert err < 0.1, r["end"]                                    # the short mission to < 0.1 m
    assert r["sent_139"] > 500 and r["applied"] >= 0.99 * r["sent_139"]   # decoded by MAVSDK's parser
    assert bridge["failsafes"] == "0" and bridge["bridge.timesync_resyncs"] == "0"
    assert r["link"]["rx_undecodable"] == 0 and r["link"]["tx_failed"] == 0
    return bridge


def test_short_mission_through_a_mavsdk_board_that_answers_511(tmp_path, client):
    r = fly_against_mavsdk(171, tmp_path, client, ack_message_interval=True)
    bridge = _common_checks(r)
    streams = {k: v for k, v in bridge.items() if k.startswith("stream.")}
    assert streams and all(v == "ok" for v in streams.values()), streams      # all five acked and seen
    assert int(bridge["stream_acks"]) == len(streams)


def test_short_mission_through_mavsdk_that_never_acknowledges_511(tmp_path, client):
    """MAVSDK's default: no COMMAND_ACK for SET_MESSAGE_INTERVAL at all. The data flows, so the bridge
    stays OK (never an ERROR "stream missing") and says once per stream that it was not acknowledged."""
    r = fly_against_mavsdk(172, tmp_path, client, ack_message_interval=False)
    bridge = _common_checks(r)
    assert bridge["stream_acks"] == "0" and r["link"]["intervals_ignored"] > 0
    stream_errors = [msg for lv, msg in r["status"] if lv == 2 and "stream" in msg]
    assert r["status"] and not stream_errors, stream_errors[:3]  # (a starved deadline is the machine's)
    unacked = [k for k, v in bridge.items() if k.startswith("stream.") and v == "unacked"]
    assert "stream.HIGHRES_IMU" in unacked
    notes = [m for _, m in r["logs"] if "never acknowledged" in m]
    assert notes and len(notes) == len(set(notes))               # on /rosout, once per stream


@pytest.mark.parametrize("ack", [True, False], ids=["answers-511", "never-acks-511"])
def test_gnc_link_against_the_mavsdk_board_in_process(ack):
    """Our GncLink against the MAVSDK board, no graph: what MAVSDK's stack does with the contract."""
    import dataclasses

    from borea_ros.mavlink.config import load_mavlink_config
    from borea_ros.mavlink.gnc_link import GncLink
    from borea_ros.mavlink.link import MavLink
    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.signals import RotorCommand
    from borea_tools.harness.hil_parity import MISSION, EmulatorThread

    _mavsdk_or_skip()
    cfg = load_mavlink_config()
    cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, stream_retries=1))   # settle sooner
    gl = MavLink.for_gnc("udpin:127.0.0.1:0", cfg).open()
    gnc = GncLink(gl, cfg)
    veh = EmulatorThread(f"udpout:127.0.0.1:{gl.local_address[1]}", load_scenario(config_dir() / MISSION),
                         stack="mavsdk", ack_message_interval=ack)
    outcomes, sent, levels = [], 0, []
    try:
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            res = gnc.poll(0.005)
            outcomes += res.outcomes
            if gnc.output.link_healthy and not outcomes and not gnc.supervisor.arm_pending:
                gnc.request_arm(True)
            if gnc.output.vehicle_armed and gnc.send_rotors(
                    RotorCommand(time.time_ns(), np.zeros(4), np.full(4, 0.1), True)):
                sent += 1
                time.sleep(0.015)                               # ~50 Hz
            levels.append(gnc.status().level)
            states = {k: v for k, v in gnc.status().values if k.startswith("stream.")}
            if sent > 300 and states and all(v in ("ok", "unacked") for v in states.values()):
                break
        st = gnc.status()
        applied = veh.emu.counters["commands_applied"]
    finally:
        veh.close()
        gl.close()
    assert [o.outcome for o in outcomes] == ["acked"]            # MAVSDK's ActionServer answered
    assert sent > 300 and applied >= 0.99 * sent - 2, (applied, sent)   # decoded by MAVSDK's parser
    values = dict(st.values)
    streams = {k: v for k, v in values.items() if k.startswith("stream.")}
    assert set(streams.values()) == ({"ok"} if ack else {"unacked"}), streams
    assert values["stream_acks"] == (str(len(streams)) if ack else "0")
    assert st.level == 0 and values["bridge.timesync_resyncs"] == "0"
    assert max(levels) < 2 and max(levels[-100:]) == 0            # never an ERROR "stream missing"


def test_vehicle_emulator_stack_mavsdk_refuses_what_mavsdk_cannot_do_in_one_line(tmp_path):
    from borea_ros.mavlink import emulator_cli

    key = tmp_path / "k.key"
    key.write_bytes(bytes(32))
    for extra in (["--signing-key", str(key)], ["--garbage", "0.1"], ["--drop", "0.1"]):
        assert emulator_cli.main(["--mavlink", "udpout:127.0.0.1:9", "--stack", "mavsdk", "--scenario-free",
                                  *extra]) == 2
