"""`borea sim` start-up (issue 9 section 8): what a process imports, compiled kernels from numba's cache
(the JIT fallback of the AOT kernels: tests/test_aot.py), figures that do not hold up the command.
Behaviour only (no timing assertion)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from borea_sim.config import config_dir
from borea_sim.mission.figures import FIGURES

pytestmark = pytest.mark.slow  # fresh interpreters: sys.modules and numba's cache are per process

PAPER = str(config_dir() / "scenarios" / "paper.yaml")


def _python(code: str, **env: str) -> str:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, **env))
    assert r.returncode == 0, r.stderr
    return r.stdout.strip().splitlines()[-1]


def test_simulator_and_cli_parser_import_no_plotting_and_no_middleware():
    mods = json.loads(_python(
        "import sys, json; import borea_sim.simulation; a = set(sys.modules); "
        "from borea_ros import cli; cli.build_parser(); b = set(sys.modules); "
        "heavy = ('matplotlib', 'cyclonedds', 'rclpy', 'pymavlink', 'distributed', 'rosbags'); "
        "print(json.dumps({'sim': sorted(m for m in heavy if m in a), "
        "'cli': sorted(m for m in heavy if m in b)}))"))
    assert mods == {"sim": [], "cli": []}


def test_plant_and_sensor_kernels_load_from_numba_cache():
    code = ("import json, gc; from numba.core.registry import CPUDispatcher; "
            "from borea_sim.sim_config import load_sim_config; from borea_sim.simulation import run_batch; "
            "from borea_sim.mission.scenario import load_scenario; "
            f"run_batch(load_sim_config(), load_scenario({PAPER!r}), duration_s=0.2); "
            "ds = [d for d in gc.get_objects() if isinstance(d, CPUDispatcher) "
            "and d.py_func.__module__.startswith('borea_sim')]; "
            "print(json.dumps({f'{d.py_func.__module__}.{d.py_func.__name__}': "
            "[sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()), d.stats.cache_path] "
            "for d in ds}))")
    # the JIT path (the AOT kernels, when built and fresh, need no cache: tests/test_aot.py)
    _python(code, BOREA_NO_AOT="1")  # the first process may compile (a fresh checkout) and writes the cache
    stats = json.loads(_python(code, BOREA_NO_AOT="1"))
    if not stats:
        pytest.skip("numba JIT is off (BOREA_NO_JIT or numba missing)")
    assert all(miss == 0 for _, miss, _ in stats.values()), stats  # nothing compiled again
    # the RK4 steps of a control step (Plant.advance) came from the cache
    hits, _, cache = stats["borea_sim.plant.dynamics._advance"]
    assert hits >= 1 and list(Path(cache).glob("dynamics._advance-*.nbi"))


def test_sim_returns_before_its_figures_and_they_follow(tmp_path: Path):
    out = tmp_path / "o"
    r = subprocess.run([sys.executable, "-m", "borea_ros.cli", "sim", "--scenario", PAPER, "--out", str(out),
                        "--duration", "2", "-q"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (out / "log.csv").exists() and (out / "summary.json").exists()  # the result is complete
    assert "figures: drawn in the background" in r.stdout
    deadline = time.monotonic() + 240  # a bound for a stuck drawing process, not a speed figure
    while time.monotonic() < deadline and not all((out / n).exists() for n in FIGURES):
        time.sleep(0.2)
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000
    while time.monotonic() < deadline and (out / "figures.log").exists():
        time.sleep(0.2)
    assert not (out / "figures.log").exists()  # no error was logged
    assert not list(out.glob("*.part"))


def test_figures_tool_rejects_a_missing_log_in_one_line(tmp_path: Path):
    r = subprocess.run([sys.executable, "-m", "borea_sim.mission.figures", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "log.csv" in r.stderr
