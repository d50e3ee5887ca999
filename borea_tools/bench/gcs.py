"""``borea bench --only gcs``: the ground link measured — setpoint → guidance acknowledgement latency over
the link (median, p99), the telemetry set's bandwidth, and link loss → failsafe.

The vehicle runs ``borea run sim --realtime --gcs-link`` in a network namespace (192.0.2.1) and the
measuring ground station in another (192.0.2.2), joined by a veth pair (TEST-NET-1 addresses, as the
tests do); without root (no namespaces) both ends run on this host's loopback. The ground station:

- flies to (0, 0, 2), then sends ``n`` setpoints alternating by 1 cm, one every 0.1 s, and times each
  from its publication to the guidance node's acknowledgement in /borea/status arriving over the link;
- listens to every downlink route for ``window_s``: payload bytes and messages per second per topic, and
  (namespaces) the bytes that crossed the ground's interface, TLS/TCP/Zenoh framing included;
- supervises the link for 3 s and then stops its heartbeats: the time until the vehicle reports the hold,
  and then the configured action, acknowledged by guidance (its ``failsafe_delay_s``, counted from the
  configured timeout's expiry).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["bench_gcs", "measure"]

_REPO = Path(__file__).resolve().parent.parent.parent
_HOSTS = {"vehicle": "192.0.2.1", "ground": "192.0.2.2"}
_PORT = 7447


def measure(endpoint: str, certs: str, n: int = 200, window_s: float = 10.0, iface: str = "") -> dict:
    """The ground station's measurements (see the module docstring); run where the ground station is."""
    from borea_msgs_schema.gcs_link import DOWNLINK
    from borea_msgs_schema.topics import topic
    from borea_ros import convert
    from borea_ros.gcs.ground import open_ground_link
    from borea_ros.gcs.heartbeat import encode_heartbeat

    deadline = time.monotonic() + 240.0
    while True:  # the graph takes a while to start on a busy machine
        try:
            link = open_ground_link(endpoint, certs=certs, identity="ground")
            break
        except ValueError:
            if time.monotonic() > deadline:
                raise
            time.sleep(2.0)
    acks: dict[str, float] = {}
    bridge: dict[str, str] = {}

    def on_status(msg: Any) -> None:
        now = time.perf_counter()
        for st in msg.status:
            v = {kv.key: kv.value for kv in st.values}
            if st.name == "guidance" and "setpoint_stamp_ns" in v:
                acks.setdefault(v["setpoint_stamp_ns"], now)
            elif st.name == "gcs_bridge":
                bridge.clear()
                bridge.update(v)

    try:
        link.create_subscription(topic("/borea/status"), on_status)
        pub = link.create_publisher(topic("/borea/setpoint"))
        link.spin_until(lambda: pub.matched_count > 0 and bool(bridge), deadline)

        def send(target: tuple[float, float, float], wait_s: float) -> float | None:
            stamp = time.time_ns()
            t0 = time.perf_counter()
            pub.publish(convert.setpoint_msg(stamp, target))
            link.spin_until(lambda: str(stamp) in acks, time.monotonic() + wait_s)
            t = acks.get(str(stamp))
            return None if t is None else t - t0

        while send((0.0, 0.0, 2.0), 2.0) is None and time.monotonic() < deadline:
            pass
        link.spin_until(lambda: False, time.monotonic() + 8.0)  # climb
        lat, lost = [], 0
        for i in range(n):
            dt = send((0.0, 0.0, 2.0 + 0.01 * (i % 2)), 1.0)
            if dt is None:
                lost += 1
            else:
                lat.append(dt * 1e3)
            link.spin_until(lambda: False, time.monotonic() + 0.1)
        lat.sort()
        out: dict[str, Any] = {
            "setpoint_ack_ms": {"n": n, "answered": len(lat), "lost": lost,
                                "median": statistics.median(lat) if lat else None,
                                "p99": lat[min(len(lat) - 1, int(0.99 * len(lat)))] if lat else None,
                                "max": lat[-1] if lat else None}}
        for r in DOWNLINK:
            if r.topic != "/borea/status":
                link.create_raw_subscription(topic(r.topic), lambda d, t: None)
        rx0 = _rx_bytes(iface)
        b0, m0 = dict(link.bytes_received), dict(link.received)
        link.spin_until(lambda: False, time.monotonic() + window_s)
        rx1 = _rx_bytes(iface)
        per = {name: {"msgs_per_s": (link.received[name] - m0.get(name, 0)) / window_s,
                      "payload_kB_per_s": (link.bytes_received[name] - b0.get(name, 0)) / window_s / 1e3}
               for name in sorted(link.received)}
        out["telemetry"] = {"window_s": window_s, "per_topic": per,
                            "payload_kB_per_s": sum(v["payload_kB_per_s"] for v in per.values()),
                            "wire_kB_per_s": None if rx0 is None else (rx1 - rx0) / window_s / 1e3}
        hb = link.heartbeat_publisher()
        t_end = time.monotonic() + 3.0
        seq = 0
        while time.monotonic() < t_end:
            hb.put(encode_heartbeat(seq, time.time_ns()))
            seq += 1
            link.spin_until(lambda: False, time.monotonic() + link.cfg.link.heartbeat_period_s)
        last_beat = time.monotonic()
        link.spin_until(lambda: "failsafe_delay_s" in bridge, time.monotonic() + 30.0)
        seen = time.monotonic()
        hold = float(bridge["failsafe_delay_s"]) if "failsafe_delay_s" in bridge else None
        policy = link.cfg.vehicle.failsafe
        acted = lambda: bridge.get("failsafe") not in ("none", "hold") and "failsafe_delay_s" in bridge  # noqa: E731
        link.spin_until(acted, time.monotonic() + policy.hold_s + 30.0)
        action = float(bridge["failsafe_delay_s"]) if bridge.get("failsafe") not in ("none", "hold") else None
        out["link_loss"] = {"link_timeout_s": link.cfg.link.link_timeout_s, "hold_s": policy.hold_s,
                            "action": policy.action,
                            "timeout_to_hold_ack_s": hold,
                            "timeout_to_action_ack_s": action,
                            "action_late_after_hold_s": None if action is None else action - policy.hold_s,
                            "last_heartbeat_to_ground_sees_hold_s": seen - last_beat}
    finally:
        link.shutdown()
    return out


def _rx_bytes(iface: str) -> int | None:
    if not iface:
        return None
    try:
        return int(Path(f"/sys/class/net/{iface}/statistics/rx_bytes").read_text())
    except OSError:
        return None


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (/proc)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def _child(ppid: int, needle: str) -> int | None:
    """The child process of ``ppid`` whose command line contains ``needle``."""
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == ppid and needle in (
                    d / "cmdline").read_bytes().decode(errors="replace"):
                return int(d.name)
        except (OSError, IndexError, ValueError):
            continue
    return None


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], capture_output=True, check=True, timeout=30)


def bench_gcs(n: int = 200, window_s: float = 10.0) -> dict:
    """The ``gcs`` group (module docstring)."""
    from borea_ros.gcs import certs as link_certs

    netns = os.geteuid() == 0 and shutil.which("ip") is not None
    tmp = Path(tempfile.mkdtemp(prefix="borea-gcs-bench-"))
    ns = {h: f"bgb{os.getpid() % 10000}{h[0]}" for h in _HOSTS}
    veth = {h: f"bgb{os.getpid() % 10000}{h[0]}x" for h in _HOSTS}
    made: list[str] = []
    proc = None
    out: dict[str, Any] = {}
    try:
        addr = _HOSTS["vehicle"] if netns else "127.0.0.1"
        link_certs.ensure_ca(tmp / "certs", 2)
        link_certs.issue(tmp / "certs", "vehicle", [addr], 1)
        link_certs.issue(tmp / "certs", "ground", [], 1)
        if netns:
            for h in _HOSTS:
                _ip("netns", "add", ns[h])
                made.append(ns[h])
            _ip("link", "add", veth["vehicle"], "type", "veth", "peer", "name", veth["ground"])
            for h in _HOSTS:
                _ip("link", "set", veth[h], "netns", ns[h])
                _ip("-n", ns[h], "addr", "add", f"{_HOSTS[h]}/24", "dev", veth[h])
                _ip("-n", ns[h], "link", "set", veth[h], "up")
                _ip("-n", ns[h], "link", "set", "lo", "up")
        endpoint = f"tls/{addr}:{_PORT}"
        prefix = (lambda h: ["ip", "netns", "exec", ns[h]]) if netns else (lambda h: [])
        env = {**os.environ, "PYTHONPATH": str(_REPO)}
        proc = subprocess.Popen([*prefix("vehicle"), sys.executable, "-m", "borea_ros.cli", "run", "sim",
                                 "--realtime", "--quiet", "--out", str(tmp / "run"), "--gcs-link", endpoint,
                                 "--gcs-certs", str(tmp / "certs")], env=env, stdout=subprocess.DEVNULL,
                                stderr=open(tmp / "vehicle.log", "w"), start_new_session=True)  # noqa: SIM115
        iface = veth["ground"] if netns else ""
        code = (f"import json; from borea_tools.bench.gcs import measure; print(json.dumps(measure("
                f"{endpoint!r}, {str(tmp / 'certs')!r}, {n}, {window_s}, {iface!r})))")
        meas = subprocess.Popen([*prefix("ground"), sys.executable, "-c", code], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        bridge_pid, cpu0 = None, (0.0, 0.0)
        while meas.poll() is None and bridge_pid is None:  # the bridge's CPU over the measurement
            bridge_pid = _child(proc.pid, "borea_ros.nodes.gcs_bridge")
            if bridge_pid is not None:
                cpu0 = (_cpu_s(bridge_pid), time.monotonic())
            time.sleep(0.5)
        stdout, stderr = meas.communicate(timeout=900)
        if bridge_pid is not None:
            used = _cpu_s(bridge_pid) - cpu0[0]
            out["gcs_bridge_cpu_pct"] = 100.0 * used / max(1e-9, time.monotonic() - cpu0[1])
        r = subprocess.CompletedProcess(meas.args, meas.returncode, stdout, stderr)
        if r.returncode != 0:
            return {"error": (r.stderr.strip().splitlines() or ["measurement failed"])[-1]}
        out.update(json.loads(r.stdout.strip().splitlines()[-1]))
        out["where"] = "two network namespaces, veth (192.0.2.1 <-> .2)" if netns else "loopback (127.0.0.1)"
    finally:
        if proc is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(30)
        for name in made:
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=30)
        shutil.rmtree(tmp, ignore_errors=True)
    return out
