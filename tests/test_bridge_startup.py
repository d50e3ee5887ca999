"""Bridge set-up (issue 10): the bridge node starts before the vehicle, which appears 0–3 s later, 50
times; every start arms (the arm request is issued *before* the vehicle exists and waits for the link)
and streams. Then a vehicle that disappears and reappears is picked up again. The node runs in-process
on a fake middleware (no DDS) so that 50 starts take seconds, not minutes; the vehicles are the real
emulator (with a trivial plant) on real loopback UDP, both udpin and udpout on the bridge side.
"""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import FakeBackend

from borea_msgs_schema.idl.borea_msgs import ArmCommand
from borea_ros.mavlink.config import load_mavlink_config
from borea_ros.mavlink.emulator import VehicleEmulator
from borea_ros.mavlink.link import MavLink
from borea_ros.nodes.mavlink_bridge import MavlinkBridgeNode
from borea_ros.params import load_node_params
from tests.test_mavlink_emulator import FakePlant, FakeSensors, make_board

N_STARTS = 50
PARALLEL = 5
DELAY_MAX_S = 3.0
DONE_TIMEOUT_S = 14.0    # vehicle at <= 3 s, link healthy, arm (waits <= 10 s for the link), stream


class LiveBackend(FakeBackend):
    """The shared fake with a running backend and wall-clock time: the bridge's own thread loops."""

    is_shutdown = False

    def now_ns(self) -> int:
        return time.time_ns()


def bridge(url: str) -> tuple[MavlinkBridgeNode, LiveBackend]:
    params = replace(load_node_params("mavlink_bridge", params_type=MavlinkBridgeNode.params_type),
                     mavlink_url=url)
    be = LiveBackend()
    return MavlinkBridgeNode("mavlink_bridge", be, params), be


class Board:
    """The emulator around a trivial plant, in a thread, on ``url``."""

    def __init__(self, url: str) -> None:
        cfg = load_mavlink_config()
        self.link = MavLink.for_vehicle(url, cfg).open()
        self.emu = VehicleEmulator(self.link, FakePlant(), FakeSensors(), cfg, make_board())
        self.stop = threading.Event()
        self.thread = threading.Thread(target=lambda: self.emu.run(realtime=True, stop=self.stop),
                                       daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=5)
        self.link.close()


def _arm(node: MavlinkBridgeNode, rid: int) -> None:
    node.on_arm(ArmCommand(arm=True, request_id=rid))


def _armed_and_streaming(node: MavlinkBridgeNode, be: LiveBackend, rid: int) -> bool:
    v = node.status_values()
    return (v.get("arm_request_id") == str(rid) and v.get("arm_result") == "acked"
            and len(be.out.get("/borea/imu", [])) >= 50)


def _one_round(k0: int, rng: np.random.Generator) -> list[str]:
    """PARALLEL starts: bridge first (arm requested at once), its board 0–3 s later."""
    nodes, boards, failures = [], [], []
    delays = rng.uniform(0.0, DELAY_MAX_S, PARALLEL)
    try:
        for i in range(PARALLEL):
            port = 26100 + k0 + i
            bridge_listens = (k0 + i) % 2 == 0          # both forms: the crash was on udpout
            url = f"udpin:127.0.0.1:{port}" if bridge_listens else f"udpout:127.0.0.1:{port}"
            node, be = bridge(url)
            nodes.append((node, be, port, bridge_listens))
            _arm(node, k0 + i + 1)                     # before the vehicle exists: waits for the link
        t0 = time.monotonic()
        order = np.argsort(delays)
        for i in order:
            while time.monotonic() - t0 < delays[i]:
                time.sleep(0.01)
            _, _, port, bridge_listens = nodes[i]
            boards.append(Board(f"udpout:127.0.0.1:{port}" if bridge_listens else f"udpin:127.0.0.1:{port}"))
        deadline = time.monotonic() + DONE_TIMEOUT_S
        pending = set(range(PARALLEL))
        while pending and time.monotonic() < deadline:
            pending = {i for i in pending if not _armed_and_streaming(nodes[i][0], nodes[i][1], k0 + i + 1)}
            time.sleep(0.05)
        for i in pending:
            node, be, port, _ = nodes[i]
            failures.append(f"start {k0 + i} (port {port}, board after {delays[i]:.2f} s): "
                            f"{node.message} {node.status_values().get('arm_result')}")
        for node, _, _, _ in nodes:
            assert node.thread.is_alive(), "the mavlink thread died"
    finally:
        for b in boards:
            b.close()
        for node, be, _, _ in nodes:
            be.is_shutdown = True
            node.close()
    return failures


@pytest.mark.slow
def test_bridge_first_vehicle_0_to_3_s_later_50_times_every_start_arms_and_streams():
    rng = np.random.default_rng(50)
    failures: list[str] = []
    for k0 in range(0, N_STARTS, PARALLEL):
        failures += _one_round(k0, rng)
    assert not failures, "\n".join(failures)


@pytest.mark.slow
def test_vehicle_disappears_and_reappears():
    node, be = bridge("udpin:127.0.0.1:26190")
    try:
        for round_ in range(3):
            board = Board("udpout:127.0.0.1:26190")
            deadline = time.monotonic() + 5.0
            n0 = len(be.out.get("/borea/imu", []))
            while time.monotonic() < deadline and not (
                    node.status_values().get("link_healthy") == "true"
                    and len(be.out.get("/borea/imu", [])) > n0 + 50):
                time.sleep(0.05)
            assert node.status_values().get("link_healthy") == "true", (round_, node.message)
            board.close()                                # the vehicle goes away (its address changes too)
            deadline = time.monotonic() + node.cfg.link.heartbeat_timeout_s + 2.0
            while time.monotonic() < deadline and node.status_values().get("link_healthy") != "false":
                time.sleep(0.05)
            assert node.status_values().get("link_healthy") == "false"
            time.sleep(node.cfg.link.heartbeat_timeout_s)  # the old address silent: a new one may pin
        assert node.thread.is_alive()
        assert int(node.status_values()["link.repinned"]) >= 2     # each new board came from a new port
    finally:
        be.is_shutdown = True
        node.close()
