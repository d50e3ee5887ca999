"""Two hosts: the lockstep graph split over two network namespaces joined by a veth pair.

Host "vehicle" (192.0.2.1) runs plant_sim, sensors and the runner's recorder; host "ground" (192.0.2.2)
runs navigation, guidance and control. Each host has only its own address (and its own loopback): every
sample between the two halves crosses the veth link, with the multi-host DDS configuration of
``borea_ros.middleware.hosts`` (unicast discovery to both addresses, as documented in docs/middleware.md).
The lockstep log must still equal ``borea sim``'s. Embedded Cyclone DDS always; Fast DDS (rclpy) too
where the rclpy backend is available.

Needs root and ``ip netns`` (iproute2): skipped with the reason where namespaces cannot be created. The
namespaces are unique per test process and deleted in a ``finally`` (their veth ends go with them).
TEST-NET-1 addresses (RFC 5737): never routed, they exist only inside these namespaces.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from borea_ros.middleware.base import rclpy_status
from borea_ros.middleware.hosts import cyclonedds_hosts_xml, fastdds_hosts_xml
from borea_sim.mission.flight_log import read_log

REPO = Path(__file__).resolve().parent.parent
PAPER = REPO / "config" / "scenarios" / "paper.yaml"
HOSTS = {"vehicle": "192.0.2.1", "ground": "192.0.2.2"}
ON_GROUND = ("navigation", "guidance", "control")
DURATION_S = 10.0
pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


@pytest.fixture
def two_hosts():
    """{host: netns name} of two namespaces joined by a veth pair, each with its own address."""
    if shutil.which("ip") is None:
        pytest.skip("two-host test: iproute2 `ip` not installed")
    if os.geteuid() != 0:
        pytest.skip("two-host test: network namespaces need root")
    tag = f"{os.getpid() % 100000}"
    ns = {h: f"borea{tag}{h[0]}" for h in HOSTS}
    made = []
    try:
        for name in ns.values():
            r = _ip("netns", "add", name)
            if r.returncode != 0:
                pytest.skip(f"two-host test: cannot create a network namespace: {r.stderr.strip()}")
            made.append(name)
        veth = {h: f"bv{tag}{h[0]}" for h in HOSTS}
        steps = [("link", "add", veth["vehicle"], "type", "veth", "peer", "name", veth["ground"])]
        for h in HOSTS:
            steps += [("link", "set", veth[h], "netns", ns[h]),
                      ("-n", ns[h], "addr", "add", f"{HOSTS[h]}/24", "dev", veth[h]),
                      ("-n", ns[h], "link", "set", veth[h], "up"),
                      ("-n", ns[h], "link", "set", "lo", "up")]
        for step in steps:
            r = _ip(*step)
            assert r.returncode == 0, f"ip {' '.join(step)}: {r.stderr}"
        yield ns
    finally:
        for name in made:
            _ip("netns", "del", name)


def _batch_log(tmp: Path) -> dict:
    from borea_sim.mission.report import write_outputs
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    cfg, sc = load_sim_config(), load_scenario(PAPER)
    res = run_batch(cfg, sc, seed=sc.seed, duration_s=DURATION_S)
    write_outputs(tmp, res.log, sc, seed=sc.seed, duration_s=DURATION_S, timing=cfg.gnc.timing,
                  wall_s=res.wall_s, figures=False)
    return read_log(tmp / "log.csv")


_RUNNER = """
import json, sys
from borea_ros.runner import RunOptions, run_graph
a = json.loads(sys.argv[1])
code, run = run_graph(RunOptions(a["out"], scenario=a["scenario"], duration_s=a["duration"],
                                 domain_id=a["domain"], show=False, figures=False, record_bag=False,
                                 middleware=a["middleware"], launch_prefix=a["prefix"]))
sys.exit(code)
"""


@pytest.mark.parametrize("middleware", ["dds", "rclpy"])
def test_lockstep_graph_across_two_hosts_equals_batch(two_hosts, middleware, tmp_path):
    if middleware == "rclpy" and not rclpy_status()[0]:
        if os.environ.get("CI"):
            pytest.fail(f"CI without a usable rclpy backend: {rclpy_status()[1]}")
        pytest.skip(f"rclpy backend unavailable: {rclpy_status()[1]}")
    env_of = {}
    for host, addr in HOSTS.items():
        peers = list(HOSTS.values())
        cyc, fast = tmp_path / f"cyclonedds-{host}.xml", tmp_path / f"fastdds-{host}.xml"
        cyc.write_text(cyclonedds_hosts_xml(addr, peers))
        fast.write_text(fastdds_hosts_xml(addr, peers))
        env_of[host] = {"CYCLONEDDS_URI": cyc.as_uri(), "FASTRTPS_DEFAULT_PROFILES_FILE": str(fast)}
    ground = ["ip", "netns", "exec", two_hosts["ground"], "env",
              *(f"{k}={v}" for k, v in env_of["ground"].items())]
    args = {"out": str(tmp_path / "graph"), "scenario": str(PAPER), "duration": DURATION_S,
            "domain": 20 + os.getpid() % 200, "middleware": middleware,
            "prefix": dict.fromkeys(ON_GROUND, ground)}
    env = {**os.environ, **env_of["vehicle"]}
    env.pop("FASTDDS_DEFAULT_PROFILES_FILE", None)
    r = subprocess.run(["ip", "netns", "exec", two_hosts["vehicle"], sys.executable, "-c", _RUNNER,
                        json.dumps(args)], cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    g, b = read_log(tmp_path / "graph" / "log.csv"), _batch_log(tmp_path)
    assert list(g) == list(b) and len(g["t"]) == len(b["t"]) == int(DURATION_S * 50) + 1
    diff = max(float(np.max(np.abs(np.nan_to_num(g[k]) - np.nan_to_num(b[k])))) for k in b)
    assert diff == 0.0
    assert b["z"][-1] > 5.0  # it flew
