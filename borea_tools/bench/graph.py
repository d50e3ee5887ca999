"""Node-graph benchmarks for ``borea bench``: lockstep real-time factor, realtime latency, loss, CPU per node.

Latency (IMU → rotor command): for each control tick ``i``, the DDS *source timestamp* of the
``/borea/cmd/rotors`` stamped ``t_i`` (the wall time control wrote it) minus the source timestamp of the
``/borea/imu`` sample stamped ``t_i`` (the wall time sensors wrote the last sample navigation needs for
that tick): sensors → navigation (→ guidance in realtime) → control, both stamps from the same host clock,
so the recorder's own scheduling does not enter. The probe-arrival difference is reported too.

Messages lost: for every stamped topic, the samples the recorder should have (fixed-rate topics:
``last stamp / period + 1``, in a completed lockstep run up to the final tick; sensor topics: the
cumulative counts of the last ``/borea/sensors/sync``) minus the samples it received.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from borea_ros.convert import stamp_from_cdr
from borea_ros.runner import GraphRun, RunOptions

__all__ = ["bench_graph", "lost_messages"]

_CONTROL_RATE = ("/clock", "/borea/nav/state", "/borea/guidance/state", "/borea/cmd/rotors",
                 "/borea/control/emc_command", "/borea/truth/state")
#: Viewer-only topics: one sample every ``viewer_every`` control ticks (NodeParams.viewer_rate_hz, lockstep).
_VIEWER_RATE = ("/borea/truth/odometry", "/borea/nav/odometry", "/borea/nav/model_error",
                "/borea/guidance/reference")
_SENSOR_TOPICS = ("/borea/imu", "/borea/gps/fix", "/borea/range", "/borea/mag")


def lost_messages(received: dict[str, int], last_stamp: dict[str, int], sync_counts: tuple[int, ...] | None,
                  control_dt_ns: int, plant_dt_ns: int, realtime: bool = False,
                  final_stamp_ns: int | None = None, viewer_every: int = 1) -> dict[str, int]:
    """Samples missing per topic (only topics with a loss are listed); see the module docstring.

    ``final_stamp_ns`` (a completed lockstep run: the last tick's stamp) makes the fixed-rate topics
    expected up to that tick, so that a loss at the end of the run counts too. ``viewer_every``: the
    control ticks between two samples of the viewer-only topics (``SimNode.viewer_every``).
    """
    lost: dict[str, int] = {}
    period = {n: control_dt_ns for n in _CONTROL_RATE}
    period.update((n, control_dt_ns * viewer_every) for n in _VIEWER_RATE)
    expected = {n: last_stamp[n] // p + 1 for n, p in period.items() if n in last_stamp}
    if final_stamp_ns is not None:
        expected = {n: final_stamp_ns // p + 1 for n, p in period.items()}
    if "/borea/truth/batch" in last_stamp:  # lockstep: one per control tick; realtime: one per plant step
        expected["/borea/truth/batch"] = last_stamp["/borea/truth/batch"] // (
            plant_dt_ns if realtime else control_dt_ns) + 1
    if sync_counts is not None:
        expected.update(zip(_SENSOR_TOPICS, sync_counts, strict=True))
    for name, n in expected.items():
        missing = n - received.get(name, 0)
        if missing > 0:
            lost[name] = missing
    return lost


def bench_graph(duration_s: float, realtime: bool, middleware: str | None = None) -> dict:
    """Fly the paper scenario for ``duration_s`` in the graph; return RTF / latency / loss / CPU figures.

    ``middleware``: ``RunOptions.middleware`` (``"rclpy"``, ``"navigation=rclpy,control=rclpy,dds"``, ...);
    None = ``$BOREA_MIDDLEWARE``, else the embedded Cyclone DDS.
    """
    from borea_sim.config import config_dir

    domain = 100 + os.getpid() % 100
    with tempfile.TemporaryDirectory() as tmp:
        run = GraphRun(RunOptions(tmp, scenario=str(config_dir() / "scenarios" / "paper.yaml"),
                                  duration_s=duration_s, realtime=realtime, domain_id=domain, show=False,
                                  figures=False, middleware=middleware))
        imu_src: dict[int, tuple[int, int]] = {}
        lat_src: list[float] = []
        lat_rx: list[float] = []
        received: dict[str, int] = {}
        last_stamp: dict[str, int] = {}
        cpu0: dict[str, float] = {}
        t0: list[float] = []
        orig = run._on_raw

        def probe(spec, data, recv_ns):
            name = spec.name
            if name != "/borea/status":
                stamp = stamp_from_cdr(data)
                received[name] = received.get(name, 0) + 1
                if stamp > last_stamp.get(name, -1):
                    last_stamp[name] = stamp
                src = getattr(run.backend, "current_source_ns", 0)
                if name == "/borea/imu":
                    imu_src[stamp] = (src, recv_ns)
                    if not t0:  # CPU from here on: start-up (imports, numba, discovery) excluded
                        t0.append(time.perf_counter())
                        cpu0.update(run.cpu_seconds())
                elif name == "/borea/cmd/rotors":
                    got = imu_src.pop(stamp, None)
                    if got is not None:
                        lat_src.append((src - got[0]) * 1e-6)
                        lat_rx.append((recv_ns - got[1]) * 1e-6)
            orig(spec, data, recv_ns)

        run._on_raw = probe
        code = run.run()
    timing = run.cfg.gnc.timing
    final = run.n_steps * timing.control_dt_ns if (code == 0 and not realtime and run.n_steps) else None
    every = 1
    if not realtime:
        from borea_ros.params import load_node_params

        rate = load_node_params("navigation").viewer_rate_hz
        every = max(1, round(1.0 / (rate * timing.control_dt_s))) if rate > 0 else 1
    lost = lost_messages(received, last_stamp, run.last_sync[1] if run.last_sync else None,
                         timing.control_dt_ns, timing.plant_dt_ns, realtime, final, every)
    run_s = (run.t_end - t0[0]) if t0 and run.t_end else 0.0
    cpu_run = {k: v - cpu0.get(k, 0.0) for k, v in run.cpu_s.items()}

    def stats(values: list[float]) -> dict:
        a = np.asarray(values)
        return {"median": float(np.median(a)) if a.size else None,
                "p99": float(np.percentile(a, 99)) if a.size else None,
                "max": float(a.max()) if a.size else None, "n": int(a.size)}

    return {"mode": "realtime" if realtime else "lockstep", "middleware": run.middleware, "exit_code": code,
            "duration_s": duration_s,
            "wall_s": run.wall_s, "real_time_factor": duration_s / run.wall_s if run.wall_s else None,
            "log_rows": run.log.n,
            "imu_to_rotor_latency_ms": stats(lat_src),
            "imu_to_rotor_latency_at_probe_ms": stats(lat_rx),
            "messages_received": sum(received.values()), "messages_lost": sum(lost.values()),
            "lost_by_topic": lost,
            "cpu_s": run.cpu_s,
            "cpu_fraction": {k: v / run_s for k, v in cpu_run.items()} if run_s > 0 else {},
            # CPU (user + system) per simulated second, from the first IMU sample on (start-up excluded):
            # the figure that holds on a shared machine (the wall-clock RTF follows the load)
            "cpu_s_per_sim_s": {k: v / duration_s for k, v in cpu_run.items()} if run_s > 0 else {},
            "cpu_s_per_sim_s_total": sum(cpu_run.values()) / duration_s if run_s > 0 else None}
