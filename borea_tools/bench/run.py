"""``borea bench``: speed and accuracy figures as a printed table and as JSON.

Groups: ``batch`` (the 100 s paper mission in the batch simulator, ideal and datasheet sensors, plus
the plant step cost), ``graph`` (the lockstep node graph real-time factor), ``realtime`` (IMU-to-rotor
latency and CPU per node in a wall-clock graph), ``bridge`` (MAVLink bridge latencies and CPU),
``campaign`` (Monte Carlo throughput on Dask, 1 -> 2 workers, as a multiple of a bare Python RK4 loop),
``wind`` (the paper mission over mean wind 0-15 m/s x 8 headings x 3 seeds, rtk and gnss: completion, RMS,
true tilt, tilt-estimate error, touchdown speeds per wind; ``borea campaign --preset wind``),
``gcs`` (the authenticated ground link: setpoint acknowledgement latency, telemetry bandwidth, link loss).
Groups whose code is not available print why instead of a figure. With any of batch/graph/ros/campaign the
machine reference (a bare scalar-Python RK4 loop of the plant, issue 9 section 8) is measured first and
every real-time factor is also given as a multiple of it (``*_x_rk4``): machine speed varies by day.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

__all__ = ["bench_batch", "run_bench"]

#: Every group but ``batch``: the function that measures it (imported only when asked for) and its arguments.
OPTIONAL: dict[str, tuple[str, dict[str, Any]]] = {
    "graph": ("borea_tools.bench.graph.bench_graph", {"duration_s": 100.0, "realtime": False}),
    "realtime": ("borea_tools.bench.graph.bench_graph", {"duration_s": 20.0, "realtime": True}),
    "bridge": ("borea_tools.bench.mavlink.bench_bridge", {}),
    "campaign": ("borea_tools.bench.campaign.bench_campaign", {}),
    # a whole `borea sim` process (100 s paper mission, rtk, figures in the background) vs its simulation
    "startup": ("borea_tools.bench.run.bench_startup", {}),
    # 20 flights at 15 m with a random uplink outage, 20 with both directions (closed_loop.bench_outage)
    "outage": ("borea_ros.mavlink.closed_loop.bench_outage", {}),
    # climb_move through `run sim --realtime` beside 3 busy loops, with and without real-time priority
    "load": ("borea_tools.bench.load.bench_load", {}),
    # lockstep RTF on the embedded, rclpy and mixed graphs; realtime IMU -> rotor latency on rclpy
    "ros": ("borea_tools.bench.run.bench_ros", {}),
    # the wind grid of `borea campaign --preset wind` (issue 17 item 8), EMC, rtk and gnss, 2 workers
    "wind": ("borea_tools.bench.campaign.bench_wind", {"workers": 2}),
    # the ground link: setpoint -> guidance acknowledgement over Zenoh/TLS, telemetry bandwidth, link loss
    "gcs": ("borea_tools.bench.gcs.bench_gcs", {}),
}
GROUPS = ("batch", *OPTIONAL)


def bench_batch() -> dict[str, Any]:
    """Paper mission, batch simulator: wall time, real-time factor and accuracy, both sensor sets."""
    from borea_sim.config import config_dir
    from borea_sim.mission.flight_log import COLUMNS
    from borea_sim.mission.metrics import mission_metrics
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.plant.dynamics import benchmark_step
    from borea_sim.sensors.suite import benchmark_sample
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    cfg = load_sim_config()
    sc = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    run_batch(cfg, sc, duration_s=1.0)  # warm-up: numba compilation / cache load
    out: dict[str, Any] = {"plant_step_us": benchmark_step(cfg.vehicle, cfg.environment),
                           "sensor_sample_us": benchmark_sample(cfg.sensors, cfg.site)}
    for label, ideal in (("ideal", True), ("datasheet", False)):
        walls = []
        for _ in range(3):
            r = run_batch(cfg, sc, ideal_sensors=ideal)
            walls.append(r.wall_s)
        m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, sc)
        wall = min(walls)
        out[label] = {
            "wall_s": wall, "real_time_factor": sc.duration_s / wall,
            "tracking_rms_m": m["tracking_error_m"]["rms"], "tracking_max_m": m["tracking_error_m"]["max"],
            "navigation_rms_m": m["navigation_error_m"]["rms"],
            "model_error_rms_m": m["model_error_m"]["rms"],
            "tracking_to_model_ratio_h": m["tracking_to_model_error_ratio"]["horizontal"],
            "target_errors_m": [t["error_m"] for t in m["targets"]],
            "max_tilt_deg": m["max_tilt_deg"],
        }
    return out


#: Groups whose real-time factors are also given as multiples of the machine reference.
_RTF_GROUPS = ("batch", "graph", "ros", "campaign")


def machine_reference() -> float | None:
    """The machine-speed yardstick of issue 9 section 8: simulated s per CPU s of a bare scalar-Python RK4
    loop of the 17-state plant at 5 ms on one core (``borea_tools.bench.campaign.bare_rk4_rtf``: the plant
    kernel with numba off), measured in the same ``borea bench`` run. None if it cannot run."""
    try:
        from borea_tools.bench.campaign import bare_rk4_rtf

        return bare_rk4_rtf()
    except Exception as exc:  # a yardstick, never a reason to lose the other figures
        print(f"borea bench: machine reference unavailable ({exc})", file=sys.stderr)
        return None


def add_rk4_multiples(results: dict[str, Any], rk4: float) -> None:
    """Beside every real-time factor, ``*_x_rk4``: the factor divided by the machine reference (and, for
    the graph, simulated s per CPU s of all its processes against the reference's, a CPU-time ratio)."""
    b = results.get("batch")
    if b and "unavailable" not in b:
        for label in ("ideal", "datasheet"):
            b[label]["real_time_factor_x_rk4"] = b[label]["real_time_factor"] / rk4
    g = results.get("graph")
    if g and "unavailable" not in g and g.get("real_time_factor"):
        g["real_time_factor_x_rk4"] = g["real_time_factor"] / rk4
        if g.get("cpu_s_per_sim_s_total"):
            g["sim_s_per_cpu_s_x_rk4"] = 1.0 / g["cpu_s_per_sim_s_total"] / rk4
    r = results.get("ros")
    if r and "unavailable" not in r:
        for label, _ in ROS_GRAPHS:
            v = r.get(f"lockstep_rtf_{label}")
            if v:
                r[f"lockstep_rtf_{label}_x_rk4"] = v / rk4


def _optional(name: str, fn_path: str, **kwargs: Any) -> dict[str, Any]:
    module, _, attr = fn_path.rpartition(".")
    try:
        mod = __import__(module, fromlist=[attr])
        fn = getattr(mod, attr)
    except (ImportError, AttributeError) as exc:
        return {"unavailable": f"{name}: {exc}"}
    return fn(**kwargs)


def _table(results: dict[str, Any]) -> str:
    lines = []
    rk4 = results.get("machine", {}).get("bare_rk4_rtf")
    if rk4:
        lines.append(f"machine reference: bare Python RK4   {rk4:8.2f} sim s per CPU s (17 states, 5 ms)")
    b = results.get("batch")
    if b:
        lines.append(f"plant RK4 step                      {b['plant_step_us']:8.2f} us")
        lines.append(f"sensor suite sample (CPU time)      {b['sensor_sample_us']:8.2f} us")
        for label in ("ideal", "datasheet"):
            r = b[label]
            fmt = " ".join(f"{v:.3f}" for v in r["tracking_rms_m"])
            fmx = " ".join(f"{v:.3f}" for v in r["tracking_max_m"])
            xr = r.get("real_time_factor_x_rk4")
            lines.append(f"batch 100 s mission, {label:9s}     {r['real_time_factor']:8.0f} x real time "
                         f"({r['wall_s']:.2f} s{f', {xr:.2f} x RK4 reference' if xr else ''})  "
                         f"tracking rms [{fmt}] max [{fmx}] m")
    for group in OPTIONAL:
        g = results.get(group)
        if g is None:
            continue
        if "unavailable" in g:
            lines.append(f"{group:36s}unavailable ({g['unavailable']})")
            continue
        for k, v in g.items():
            if isinstance(v, list | dict):  # per-cell figures (the wind group): in the JSON only
                continue
            val = f"{v:10.3f}" if isinstance(v, float) else str(v)
            lines.append(f"{group + ' ' + k:36s}{val}")
    return "\n".join(lines)


def bench_startup(runs: int = 3, duration_s: float = 100.0) -> dict[str, Any]:
    """Issue 9 section 8: the wall time of a whole ``borea sim`` process (paper mission, rtk sensors,
    figures in the background as by default) against the simulation's own ``wall_s`` (summary.json).

    One unmeasured run first (numba's and the design caches warm, as after any first use); between the
    measured runs the background figure process is waited for, so it does not slow the next one down.
    Target: ``process_over_simulation`` <= 2. ``process_cpu_s`` is the process's own CPU time (wall time
    on a busy machine includes waiting for a core).
    """
    import resource
    import subprocess
    import tempfile
    from pathlib import Path

    from borea_sim.config import config_dir
    from borea_sim.mission.figures import FIGURES

    paper = str(config_dir() / "scenarios" / "paper.yaml")
    procs, sims, cpus = [], [], []
    with tempfile.TemporaryDirectory(prefix="borea-bench-startup-") as tmp:
        for k in range(runs + 1):
            out = Path(tmp) / f"run{k}"
            cmd = [sys.executable, "-m", "borea_ros.cli", "sim", "--scenario", paper, "--out", str(out),
                   "--duration", str(duration_s), "-q"]
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, timeout=600)
            wall = time.perf_counter() - t0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the figures' process is not our child
            cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            sim = json.loads((out / "summary.json").read_text())["wall_s"]
            deadline = time.monotonic() + 300
            while time.monotonic() < deadline and not (all((out / n).exists() for n in FIGURES)
                                                        and not (out / "figures.log").exists()):
                time.sleep(0.2)
            if k:
                procs.append(wall)
                sims.append(sim)
                cpus.append(cpu)
    ratios = sorted(p / s for p, s in zip(procs, sims, strict=True))
    return {"runs": runs, "duration_s": duration_s, "process_wall_s": min(procs),
            "simulation_wall_s": min(sims), "process_over_simulation": ratios[len(ratios) // 2],
            "process_over_simulation_best": ratios[0],
            # CPU time of the whole process (user + system): steadier than wall time on a shared machine
            "process_cpu_s": min(cpus), "process_cpu_minus_simulation_wall_s": min(cpus) - min(sims)}


#: The graphs of the ``ros`` group, flown one after the other in one ``borea bench`` run.
ROS_GRAPHS = (("embedded", "dds"), ("rclpy", "rclpy"), ("mixed", "navigation=rclpy,control=rclpy,dds"))


def bench_ros(duration_s: float = 100.0, realtime_s: float = 20.0) -> dict[str, Any]:
    """Lockstep real-time factor of the paper mission on the embedded, the all-rclpy and the mixed graph,
    and the realtime IMU-sample → rotor-command latency on rclpy (targets: rclpy >= 10x, embedded >= 27x,
    p99 < 5 ms; issue 8). Unavailable without a usable rclpy backend (``make ros``)."""
    from borea_ros.middleware.base import rclpy_status
    from borea_tools.bench.graph import bench_graph

    ok, why = rclpy_status()
    if not ok:
        return {"unavailable": why}
    out: dict[str, Any] = {}
    for label, middleware in ROS_GRAPHS:
        r = bench_graph(duration_s, realtime=False, middleware=middleware)
        out[f"lockstep_rtf_{label}"] = r["real_time_factor"]
        out[f"lockstep_lost_{label}"] = r["messages_lost"]
        out[f"lockstep_exit_{label}"] = r["exit_code"]
    r = bench_graph(realtime_s, realtime=True, middleware="rclpy")
    # at the probe (the recorder's receive times): the rclpy backend has no source timestamps (the
    # EventsExecutor takes no message-info callbacks), so the recorder's own delay is included
    lat = r["imu_to_rotor_latency_at_probe_ms"]
    out.update(rclpy_realtime_latency_median_ms=lat["median"], rclpy_realtime_latency_p99_ms=lat["p99"],
               rclpy_realtime_latency_n=lat["n"], rclpy_realtime_lost=r["messages_lost"])
    return out


def run_bench(args: argparse.Namespace) -> int:
    groups = args.only or list(GROUPS)
    unknown = [g for g in groups if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown benchmark group '{unknown[0]}' (choose from {', '.join(GROUPS)})")
    results: dict[str, Any] = {"machine": {"python": sys.version.split()[0], "time": time.strftime("%F %T")}}
    rk4 = None
    if set(groups) & set(_RTF_GROUPS):
        rk4 = machine_reference()
        results["machine"]["bare_rk4_rtf"] = rk4
    if "batch" in groups:
        results["batch"] = bench_batch()
    for group, (fn_path, kwargs) in OPTIONAL.items():
        if group in groups:
            results[group] = _optional(group, fn_path, **kwargs)
    if rk4:
        add_rk4_multiples(results, rk4)
    text = json.dumps(results, indent=2)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(text if args.json else _table(results))
    return 0
