"""``borea bench --only campaign``: campaign throughput, 1 → 2 worker scaling, and the RK4 yardstick.

Figures (issue 9 §8):

* ``per_run_rtf`` — simulated seconds per wall second of one campaign run (median over the runs);
* ``throughput_sim_s_per_wall_s`` — the whole campaign's simulated seconds per wall second, with 1 and
  with 2 worker processes of a local Dask cluster (started and warmed up before the clock starts),
  and their ratio (``scaling_1_to_2``);
* ``bare_rk4_rtf`` — the yardstick: a bare scalar-Python RK4 loop of the 17-state plant at 5 ms on one
  core (the plant kernel itself with numba off, ``BOREA_NO_JIT=1``), simulated s per *CPU* s, measured
  in the same run;
* ``sim_s_per_cpu_s`` — simulated s per CPU s of a campaign run (each row's ``cpu_s``), and
  ``multiple_of_bare_rk4_cpu`` its ratio to the yardstick: CPU time against CPU time, so the multiple
  holds on a machine shared with other jobs (target >= 1.5). ``multiple_of_bare_rk4_per_worker``
  uses the 1-worker wall-clock throughput instead (equal to it on an idle machine).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import statistics
import subprocess
import sys
import time
from typing import Any

__all__ = ["bare_rk4_rtf", "bench_campaign", "bench_wind"]

_RK4_CODE = """
import json, time, numpy as np
from borea_sim.sim_config import load_sim_config
from borea_sim.plant.dynamics import Plant
from borea_sim._compiled.jit import JIT_ENABLED
assert not JIT_ENABLED
cfg = load_sim_config()
plant = Plant(cfg.vehicle, cfg.environment, 0.005, seed=0)
volts = np.full(4, cfg.vehicle.hover_voltage_V * 1.02)
n = {n}
best = float("inf")
for _ in range(3):
    plant.reset()
    t0 = time.process_time()
    for _ in range(n):
        plant.step(volts)
    best = min(best, time.process_time() - t0)
print(json.dumps({{"steps": n, "cpu_s": best}}))
"""


def bare_rk4_rtf(n_steps: int = 2000) -> float:
    """Simulated s per CPU s of the plant's RK4 loop in plain Python (5 ms steps, one core)."""
    env = dict(os.environ, BOREA_NO_JIT="1")
    out = subprocess.run([sys.executable, "-c", _RK4_CODE.format(n=n_steps)], capture_output=True, text=True,
                         env=env, timeout=600, check=True)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    return r["steps"] * 0.005 / r["cpu_s"]


def _throughput(specs: list[Any], workers: int) -> tuple[float, list[float]]:
    from distributed import Client, LocalCluster

    from borea_sim.campaign.run import run_row

    logging.getLogger("distributed").setLevel(logging.ERROR)
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        warm = dataclasses.replace(specs[0], duration_s=1.0, run_id="warm")
        client.gather([client.submit(run_row, dataclasses.asdict(warm), key=f"warm-{k}", pure=False,
                                     workers=[w]) for k, w in enumerate(client.scheduler_info()["workers"])])
        t0 = time.perf_counter()
        rows = client.gather(client.map(run_row, [dataclasses.asdict(s) for s in specs], pure=False))
        wall = time.perf_counter() - t0
    sim = sum(s.duration_s for s in specs)
    cpu = sum(r["cpu_s"] for r in rows)
    return sim / wall, [r["real_time_factor"] for r in rows], sim / cpu


def bench_campaign(runs: int = 8, duration_s: float = 100.0) -> dict[str, Any]:
    """The campaign group of ``borea bench`` (``runs`` paper missions of ``duration_s`` per setting)."""
    from borea_sim.campaign.engine import plan_campaign
    from borea_sim.config import config_dir

    plan = plan_campaign(scenario=config_dir() / "scenarios" / "paper.yaml",
                         dispersions=config_dir() / "dispersions" / "default.yaml", runs=runs,
                         out_dir="/nonexistent", controllers=["emc"], grades=["rtk"], seed=0,
                         duration_s=duration_s)
    specs = list(plan.specs)
    rk4 = bare_rk4_rtf()
    one, rtf1, cpu_rate = _throughput(specs, 1)
    two, _, _ = _throughput(specs, 2)
    return {
        "runs": runs, "duration_s": duration_s,
        "per_run_rtf": statistics.median(rtf1),
        "throughput_1_worker_sim_s_per_wall_s": one,
        "throughput_2_workers_sim_s_per_wall_s": two,
        "scaling_1_to_2": two / one,
        "bare_rk4_rtf": rk4,
        "multiple_of_bare_rk4_per_worker": one / rk4,
        "sim_s_per_cpu_s": cpu_rate,
        "multiple_of_bare_rk4_cpu": cpu_rate / rk4,
        "projected_1000_missions_2_workers_min": 1000 * 100.0 / two / 60.0,
        "cpu_count": os.cpu_count(),
    }



def bench_wind(workers: int = 2, controllers: tuple[str, ...] = ("emc",)) -> dict[str, Any]:
    """``borea bench --only wind``: the ``borea campaign --preset wind`` grid (paper mission, mean wind
    0-15 m/s x 8 headings x 3 seeds, rtk and gnss: ``config/dispersions/wind_grid.yaml``) on a local
    cluster of ``workers``: the figures per controller x grade x wind
    (:func:`borea_sim.campaign.report.wind_cells`) and their table."""
    import tempfile
    from pathlib import Path

    from borea_sim.campaign.engine import PRESETS, plan_campaign, run_campaign
    from borea_sim.campaign.report import wind_cells, wind_table
    from borea_sim.campaign.table import read_table
    from borea_sim.config import config_dir

    scen, disp, grades = PRESETS["wind"]
    with tempfile.TemporaryDirectory(prefix="borea-bench-wind-") as tmp:
        plan = plan_campaign(scenario=config_dir() / scen, dispersions=config_dir() / disp, runs=None,
                             out_dir=Path(tmp) / "wind", controllers=list(controllers), grades=list(grades),
                             seed=0)
        t0 = time.perf_counter()
        run_campaign(plan, workers=workers, progress=False)
        wall = time.perf_counter() - t0
        rows = read_table(Path(tmp) / "wind" / "results.csv")[1]
    return {"runs": len(rows), "workers": workers, "wall_s": wall,
            "table": "\n" + "\n".join(wind_table(rows, controllers, grades)),
            "cells": wind_cells(rows, controllers, grades)}
