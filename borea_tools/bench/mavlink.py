"""Benchmarks of the MAVLink layer and of the ``mavlink_bridge`` node (``borea bench``, docs/mavlink.md).

:func:`run_bench` — micro-benchmarks on loopback UDP, in one process:

* ``recv_decode_us``: ``MavLink.recv`` + :func:`convert.imu_mag_from_highres` per HIGHRES_IMU frame
  (frames already queued in the socket, so this is our CPU cost, not waiting);
* ``encode_send_us``: :func:`convert.actuator_target_from_rotor` + ``MavLink.send`` per #139 frame;
* ``latency_median_us`` / ``latency_p99_us``: one-way latency estimated as half the round trip of a
  HEARTBEAT ping-pong between two links in one process (both ends' send + recv + parse included).

:func:`bench_bridge` — the live node (``borea bench --only bridge``): the bridge runs as its own
process; a scripted board (:mod:`.fakeboard`, its own process) streams HIGHRES_IMU at the configured IMU
rate (200 Hz, ``streams.imu_s``) with an armed heartbeat — without, then with a 1.2 MB/s junk
flood on the same socket — and a DDS probe in this process publishes /borea/cmd/rotors at the control
rate (50 Hz, ``link.control_rate_hz``); ``cmd_rate_hz`` is the #139 rate seen by the board. Each IMU
frame carries its sequence number in ``xacc`` and each rotor command in ``normalized[0]``, so every
sample is matched to its send time
(one host clock): ``imu_latency_*`` = HIGHRES_IMU sent → /borea/imu received, ``cmd_latency_*`` =
/borea/cmd/rotors published → #139 received. ``bridge_cpu_pct`` is the bridge process' user + system
time over the window, in % of one core. Then :func:`borea_tools.harness.hil_parity.hil_parity` flies
the short mission on both graphs.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from borea_ros.mavlink import commands, convert
from borea_ros.mavlink.config import MavlinkConfig, load_mavlink_config
from borea_ros.mavlink.link import MavLink
from borea_ros.procs import stop_processes
from borea_sim.signals import ImuSample, RotorCommand
from borea_tools.harness.fakeboard import CMD_SEQ_SCALE, IMU_SEQ_SCALE

__all__ = ["bench_bridge", "bridge_latency", "run_bench"]

US_PER_S = 1e6
MS_PER_NS = 1e-6
_BURST = 200       # frames queued per burst (well below the default socket buffer)
_TIMEOUT_S = 1.0   # bound on any single wait
_WARMUP_S = 3.0    # bridge start-up + DDS discovery + link healthy (the e2e tests wait as long)
_WINDOW_S = 10.0   # measurement window: 2000 IMU frames, 500 rotor commands
_BENCH_DOMAIN = 187     # DDS domain of the benchmark graph (away from the tests' 141..177)
_BENCH_PORT = 25187     # its loopback MAVLink port
#: nice level of the bridge, the board and the probe while measuring, where permitted (root): on a
#: shared machine the figures should describe the bridge, not the other processes' load. The hardware
#: graph itself gets its priorities from the runner.
_BENCH_NICE = -10


def _pair(cfg: MavlinkConfig, key: bytes | None) -> tuple[MavLink, MavLink]:
    gnc = MavLink.for_gnc("udpin:127.0.0.1:0", cfg, key).open()
    port = gnc.local_address[1]  # type: ignore[index]
    vehicle = MavLink.for_vehicle(f"udpout:127.0.0.1:{port}", cfg, key).open()
    vehicle.send(commands.vehicle_heartbeat(False))
    gnc.recv(_TIMEOUT_S)  # the GNC end learns the vehicle's address
    return gnc, vehicle


def run_bench(n_frames: int = 2000, n_pings: int = 500, signed: bool = False,
              cfg: MavlinkConfig | None = None) -> dict[str, float]:
    """Run the three measurements; returns ``{name: value}`` (µs)."""
    cfg = cfg or load_mavlink_config()
    key = os.urandom(32) if signed else None
    gnc, vehicle = _pair(cfg, key)
    try:
        imu = ImuSample(0, np.array([0.1, -0.2, 9.81]), np.array([0.01, 0.02, 0.03]))
        packed = [vehicle.pack(convert.highres_imu_from_samples(imu, None)) for _ in range(n_frames)]
        spent = 0.0
        got = 0
        for i in range(0, n_frames, _BURST):
            for data in packed[i:i + _BURST]:
                vehicle.send_raw(data)
            want = min(_BURST, n_frames - i)
            n = 0
            deadline = time.monotonic() + _TIMEOUT_S
            while n < want and time.monotonic() < deadline:
                t0 = time.perf_counter()
                msgs = gnc.recv(0.0)
                for msg in msgs:
                    convert.imu_mag_from_highres(msg, 0)
                spent += time.perf_counter() - t0
                n += len(msgs)
                if not msgs:
                    time.sleep(0.0005)
            got += n
        recv_decode_us = spent / max(got, 1) * US_PER_S

        cmd = RotorCommand(0, np.zeros(4), np.array([0.5, 0.5, 0.5, 0.5]), True)
        t0 = time.perf_counter()
        for i in range(n_frames):
            gnc.send(convert.actuator_target_from_rotor(cmd, cfg.vehicle))
            if i % _BURST == _BURST - 1:
                spent = time.perf_counter() - t0
                vehicle.recv(0.0)  # drain untimed
                t0 = time.perf_counter() - spent
        encode_send_us = (time.perf_counter() - t0) / n_frames * US_PER_S
        vehicle.recv(0.05)

        hb_v, hb_g = commands.vehicle_heartbeat(False), commands.gnc_heartbeat()
        rtts = []
        for _ in range(n_pings):
            t0 = time.perf_counter()
            vehicle.send(hb_v)
            if not gnc.recv(_TIMEOUT_S):
                continue
            gnc.send(hb_g)
            if vehicle.recv(_TIMEOUT_S):
                rtts.append(time.perf_counter() - t0)
        half = np.array(rtts) / 2.0 * US_PER_S
        return {
            "recv_decode_us": recv_decode_us,
            "encode_send_us": encode_send_us,
            "latency_median_us": float(np.median(half)) if len(half) else float("nan"),
            "latency_p99_us": float(np.percentile(half, 99)) if len(half) else float("nan"),
            "frames_received": float(got),
        }
    finally:
        gnc.close()
        vehicle.close()


def _percentiles(ms: list[float]) -> tuple[float, float]:
    if not ms:
        return float("nan"), float("nan")
    return float(np.median(ms)), float(np.percentile(ms, 99))


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _udp_rcvbuf_errors() -> int:
    """Datagrams the kernel dropped for a full socket buffer (this network namespace, /proc/net/snmp)."""
    try:
        text = Path("/proc/net/snmp").read_text()
        lines = [ln.split() for ln in text.splitlines() if ln.startswith("Udp:")]
        return int(lines[1][lines[0].index("RcvbufErrors")])
    except (OSError, ValueError, IndexError):
        return -1


def _boost(pid: int) -> bool:
    """Give a measured process a better nice level (``_BENCH_NICE``) where permitted (root)."""
    try:
        os.setpriority(os.PRIO_PROCESS, pid, _BENCH_NICE)
        return True
    except (OSError, PermissionError):
        return False


def bridge_latency(domain_id: int = _BENCH_DOMAIN, port: int = _BENCH_PORT, window_s: float = _WINDOW_S,
                   cfg: MavlinkConfig | None = None, flood_bps: float = 0.0, spoof_from: str | None = None,
                   signing_key_file: str | None = None, boost: bool = True) -> dict[str, Any]:
    """Latency of the live bridge both ways, its CPU, the #139 rate and its counters (module docstring).

    The board is :mod:`.fakeboard` in its own process, optionally flooding the link with ``flood_bps``
    bytes/s of junk and absurd frames and spoofing from ``spoof_from``. Values in ms, %, Hz; the
    bridge's last /borea/status values are returned under ``status``.
    """
    import json
    import tempfile

    from borea_msgs_schema.topics import topic
    from borea_ros import convert as ros_convert
    from borea_ros.middleware.base import make_backend

    cfg = cfg or load_mavlink_config()
    url = f"udpin:127.0.0.1:{port}"
    cmd = [sys.executable, "-m", "borea_ros.nodes.mavlink_bridge", "--domain-id", str(domain_id),
           "-p", f'mavlink_url:="{url}"']
    if signing_key_file:
        cmd += ["-p", f'signing_key:="{signing_key_file}"']
    bridge = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE)
    out_json = Path(tempfile.mkstemp(suffix=".json", prefix="borea_fakeboard_")[1])
    board_cmd = [sys.executable, "-m", "borea_tools.harness.fakeboard", "--url", f"udpout:127.0.0.1:{port}",
                 "--seconds", str(_WARMUP_S + window_s + 0.5), "--out", str(out_json),
                 "--flood-bps", str(flood_bps)]
    if spoof_from:
        board_cmd += ["--spoof-from", spoof_from]
    if signing_key_file:
        board_cmd += ["--signing-key", signing_key_file]
    board = subprocess.Popen(board_cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
    boosted = boost and all([_boost(bridge.pid), _boost(board.pid), _boost(os.getpid())])
    imu_rx: dict[int, int] = {}
    status: dict[str, str] = {}
    level = [-1]
    drops0 = _udp_rcvbuf_errors()

    status_seen: list[int] = []

    def on_status(msg: Any) -> None:
        for st in msg.status:
            if st.name == "mavlink_bridge":
                status_seen.append(1)
                status.clear()
                status.update({kv.key: kv.value for kv in st.values})
                level[0] = int(st.level)

    be = make_backend("bench_bridge_probe", domain_id)
    try:
        be.create_raw_subscription(topic("/borea/imu"), lambda data, _t: imu_rx.setdefault(
            round(float(ros_convert.imu_from_cdr(data).accel_B[0]) / IMU_SEQ_SCALE), time.time_ns()))
        be.create_subscription(topic("/borea/status"), on_status)
        pub = be.create_publisher(topic("/borea/cmd/rotors"))
        cmd_sent: dict[int, int] = {}
        period_s = 1.0 / cfg.link.control_rate_hz
        t_start = time.perf_counter()
        t_window, t_end = t_start + _WARMUP_S, t_start + _WARMUP_S + window_s
        cpu0 = wall0 = None
        first_cmd = 0
        n = 0
        while (now := time.perf_counter()) < t_end:
            if now >= t_start + n * period_s:
                u = np.array([n * CMD_SEQ_SCALE, 0.5, 0.5, 0.5])
                cmd_sent[n] = time.time_ns()
                pub.publish(ros_convert.rotor_to_msg(RotorCommand(cmd_sent[n], np.zeros(4), u, True)))
                n += 1
            if cpu0 is None and now >= t_window:
                cpu0, wall0, first_cmd, t_window_ns = _cpu_s(bridge.pid), now, n, time.time_ns()
            be.spin_once(0.001)
        cpu_pct = (_cpu_s(bridge.pid) - cpu0) / (time.perf_counter() - wall0) * 100.0
        t_end_ns = time.time_ns()
        status_window, level_window = dict(status), level[0]   # while the board was still there
        deadline = time.monotonic() + _WARMUP_S + window_s + 30
        while board.poll() is None and time.monotonic() < deadline:
            be.spin_once(0.05)
        status_before = len(status_seen)
        # two fresh statuses after the board stopped: its counters include everything it sent
        be.spin_until(lambda: len(status_seen) >= status_before + 2, time.monotonic() + 3.0)
    finally:
        be.shutdown()
        _, err = stop_processes((board, bridge), 10.0)
    bridge_err = err.decode(errors="replace") if err else ""
    rec = json.loads(out_json.read_text())
    out_json.unlink()
    imu_sent = {int(k): v for k, v in rec["imu_sent"].items()}
    cmd_rx = {int(k): v for k, v in rec["cmd_rx"].items()}
    sent = [(k, t) for k, t in imu_sent.items() if t_window_ns <= t <= t_end_ns - 50_000_000]
    imu_ms = [(imu_rx[k] - t) * MS_PER_NS for k, t in sent if k in imu_rx]
    win_cmds = [k for k in cmd_sent if first_cmd <= k < n - 2]
    cmd_ms = [(cmd_rx[k] - cmd_sent[k]) * MS_PER_NS for k in win_cmds if k in cmd_rx]
    rx_times = sorted(cmd_rx[k] for k in win_cmds if k in cmd_rx)
    gaps = np.diff(rx_times) * MS_PER_NS if len(rx_times) > 1 else np.array([math.inf])
    imu_med, imu_p99 = _percentiles(imu_ms)
    cmd_med, cmd_p99 = _percentiles(cmd_ms)
    window = (t_end_ns - t_window_ns) / 1e9
    return {"imu_latency_median_ms": imu_med, "imu_latency_p99_ms": imu_p99,
            "imu_delivered_pct": 100.0 * len(imu_ms) / max(len(sent), 1),
            "cmd_latency_median_ms": cmd_med, "cmd_latency_p99_ms": cmd_p99,
            "cmd_delivered_pct": 100.0 * len(cmd_ms) / max(len(win_cmds), 1),
            "cmd_rate_hz": sum(t_window_ns <= t <= t_end_ns for t in cmd_rx.values()) / window,
            "cmd_max_gap_ms": float(np.max(gaps)), "bridge_cpu_pct": cpu_pct,
            "flood_MB_s": rec["flood_bytes"] / max(rec["flood_s"], 1e-9) / 1e6,
            "absurd_sent": rec["absurd_sent"], "junk_sent": rec["junk_sent"],
            "spoof_frames": rec["spoof_frames"], "kernel_drops": _udp_rcvbuf_errors() - drops0,
            "status_level": level_window, "status_window": status_window, "status": dict(status),
            "bridge_stderr": bridge_err[-2000:],
            "boosted": boosted, "board_link": rec["link"], "imu_sent_n": len(imu_sent)}


_SUMMARY = ("imu_latency_median_ms", "imu_latency_p99_ms", "imu_delivered_pct", "cmd_latency_median_ms",
            "cmd_latency_p99_ms", "cmd_delivered_pct", "cmd_rate_hz", "cmd_max_gap_ms", "bridge_cpu_pct",
            "flood_MB_s", "kernel_drops", "boosted")
FLOOD_BPS = 1.2e6   # issue 10: >= 1 MB/s of random bytes, 0xFE/0xFD runs and valid-CRC absurd frames


def bench_bridge(hil: bool = True) -> dict[str, Any]:
    """``borea bench --only bridge``: :func:`bridge_latency` without and with the junk flood (both
    directions' latency, #139 rate, the bridge's rejection counters), then the HIL parity flights."""
    out: dict[str, Any] = {}
    for name, flood in (("", 0.0), ("flood_", FLOOD_BPS)):
        r = bridge_latency(flood_bps=flood)
        out.update({f"{name}{k}": r[k] for k in _SUMMARY})
        st = r["status"]
        out[f"{name}rejected_total"] = int(st.get("rejected_total", -1))
        out[f"{name}stale_input"] = int(st.get("link.stale_input", -1))
        out[f"{name}poll_cpu_max_ms"] = float(st.get("poll_cpu_max_ms", "nan"))
        out[f"{name}link_healthy_in_window"] = r["status_window"].get("link_healthy") == "true"
    if hil:
        from borea_tools.harness.hil_parity import hil_parity

        out.update(hil_parity())
    return out


if __name__ == "__main__":  # pragma: no cover
    import json
    import logging

    logging.basicConfig(level=logging.INFO)
    logging.getLogger(__name__).info("unsigned %s", json.dumps(run_bench()))
    logging.getLogger(__name__).info("signed %s", json.dumps(run_bench(signed=True)))
