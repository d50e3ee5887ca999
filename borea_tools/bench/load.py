"""``borea run sim --realtime`` beside busy loops: does the graph hold its deadlines? (issue 10 item 8)

:func:`run_under_load` starts ``busy`` CPU-bound processes (each bounded by ``timeout``), flies
``config/scenarios/climb_move.yaml`` through ``borea run sim --realtime`` as a subprocess, stops the
loops and returns what the run's ``summary.json`` and ``log.csv`` say: tracking RMS, the lowest altitude
after the climb, each node's scheduling and control-deadline misses. ``elevated=False`` runs the graph
with a config directory whose ``realtime.yaml`` disables the elevation (the baseline). Used by
tests/test_realtime_load.py and ``borea bench --only load``.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

from borea_sim.config import config_dir

__all__ = ["MISSION", "bench_load", "run_under_load"]

MISSION = "scenarios/climb_move.yaml"
_BUSY = "import time\nt = time.monotonic() + {limit}\nwhile time.monotonic() < t:\n    pass\n"


def _config_without_elevation(tmp: Path) -> Path:
    d = tmp / "config"
    shutil.copytree(config_dir(), d)
    text = (d / "realtime.yaml").read_text()
    text = text.replace("rt_policy: rr", "rt_policy: none").replace("nice: -10", "nice: 0")
    (d / "realtime.yaml").write_text(text)
    return d


def run_under_load(out: Path, *, busy: int = 3, elevated: bool = True, domain_id: int = 171,
                   duration_s: float | None = None) -> dict:
    """Fly the mission beside ``busy`` busy loops; a dict of figures (see the module docstring)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mission = config_dir() / MISSION
    cmd = [sys.executable, "-m", "borea_ros.cli", "run", "sim", "--realtime", "--scenario", str(mission),
           "--out", str(out / "run"), "-q", "--domain-id", str(domain_id)]
    if duration_s is not None:
        cmd += ["--duration", str(duration_s)]
    if not elevated:
        cmd += ["--config", str(_config_without_elevation(out))]
    limit = (duration_s or 40.0) + 120.0  # the loops end by themselves even if this process is killed
    loops = [subprocess.Popen([sys.executable, "-c", _BUSY.format(limit=limit)]) for _ in range(busy)]
    try:
        # start-up (imports, JIT) takes 20-30 s on this loaded 2-core machine: generous bound
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=limit + 240)
    finally:
        for p in loops:
            p.kill()
            p.wait()
    summary_path = out / "run" / "summary.json"
    if not summary_path.exists():
        return {"exit_code": run.returncode, "stderr": run.stderr[-2000:]}
    summary = json.loads(summary_path.read_text())
    t, z, err2 = [], [], []
    with (out / "run" / "log.csv").open() as f:
        for row in csv.DictReader(f):
            t.append(float(row["t"]))
            z.append(float(row["z"]))
            err2.append(sum((float(row[k]) - float(row[f"{k}_ref"])) ** 2 for k in ("x", "y", "z")))
    after_climb = [zz for tt, zz in zip(t, z, strict=True) if tt >= 10.0]
    return {"exit_code": run.returncode, "busy": busy, "elevated": elevated,
            "tracking_rms_m": math.sqrt(sum(err2) / len(err2)) if err2 else math.nan,
            "min_altitude_after_climb_m": min(after_climb) if after_climb else math.nan,
            "scheduling": summary.get("scheduling", {}), "deadline": summary.get("deadline", {}),
            "stderr": run.stderr[-2000:]}


def bench_load(busy: int = 3) -> dict:
    """``borea bench --only load``: the mission beside ``busy`` busy loops, elevated and not."""
    import tempfile

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for elevated in (True, False):
            r = run_under_load(Path(tmp) / str(elevated), busy=busy, elevated=elevated,
                               domain_id=175 + int(elevated))
            tag = "elevated" if elevated else "normal"
            out[f"{tag}_tracking_rms_m"] = r.get("tracking_rms_m", math.nan)
            out[f"{tag}_min_altitude_after_climb_m"] = r.get("min_altitude_after_climb_m", math.nan)
            misses = {n: int(v.get("deadline_misses", 0)) for n, v in r.get("deadline", {}).items()}
            out[f"{tag}_deadline_misses"] = ", ".join(f"{n} {m}" for n, m in misses.items())
    return out
