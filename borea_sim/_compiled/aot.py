"""Build the ahead-of-time kernel extension: ``python -m borea_sim._compiled.aot`` (``make aot``).

Generic, no kernel list: with numba JIT on (``BOREA_NO_AOT=1``), fly a short set of simulations that
runs every kernel (each control law on each sensor grade, ideal sensors, every scenario of
``config/scenarios``, the per-sample sensor path of the node graph), then export every kernel (each
``@njit`` of :mod:`borea_sim._compiled.jit`, registered in its ``KERNELS``) with each signature numba
compiled for it (arrays as ``'A'``: any layout) through ``numba.pycc.CC`` (deprecated in numba but
present, and the one AOT compiler of numba 0.68; its modules need neither numba nor LLVM at run time).
The extension stores :func:`borea_sim._compiled.digest.source_digest` of the sources it was built from
and the export table; :mod:`borea_sim._compiled.jit` uses it only while that digest matches.

Failure (no C compiler, no ``numba.pycc``, a kernel pycc cannot export) prints one line and exits 1; the
kernels then run on numba's JIT as before.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["build", "exercise", "fresh", "main"]


def exercise() -> None:
    """Fly what makes numba compile every kernel a simulation uses (a few simulated seconds each)."""
    import numpy as np

    from borea_sim.config import config_dir
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.plant.dynamics import Plant
    from borea_sim.sensors.suite import SensorSuite
    from borea_sim.signals import ImuSample
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch
    from borea_sim.stack import build_board

    scenarios = config_dir() / "scenarios"
    paper = load_scenario(scenarios / "paper.yaml")
    for grade in ("rtk", "gnss", "paper"):
        cfg = load_sim_config(sensor_grade=grade)
        for law in ("emc", "pid"):
            run_batch(cfg, paper, seed=1, duration_s=12.0, controller=law)
    cfg = load_sim_config(sensor_grade="rtk")
    run_batch(cfg, paper, seed=1, duration_s=12.0, ideal_sensors=True)
    for path in sorted(scenarios.glob("*.yaml")):
        scenario = load_scenario(path)
        run_batch(cfg, scenario, seed=1, duration_s=min(scenario.duration_s, 40.0))
    # the node graph's path: one Truth at a time through SensorSuite.sample; the flight board's (HIL,
    # plant_sim) estimators on those samples, and its fallback pilot once the commands stop
    plant = Plant(cfg.vehicle, cfg.environment, 0.005, seed=1)
    suite = SensorSuite(cfg.sensors, cfg.site, plant.dt_ns, seed=1)
    board = build_board(cfg, armed=True)
    board.command(np.full(4, 0.6), 0)
    for _ in range(400):
        plant.step(board.voltages(plant.stamp_ns, plant.dt_ns))
        truth = plant.truth()
        for s in suite.sample(truth):
            if isinstance(s, ImuSample):
                board.imu(s.accel_B, s.gyro_B, s.stamp_ns, truth.on_ground)
        board.altitude(float(truth.position_L[2]), truth.stamp_ns)


@contextlib.contextmanager
def _quiet(log: Path) -> Iterator[None]:
    """File descriptors 1 and 2 (the C compiler's output too) into ``log``; on an error, its last line
    ends the exception's message."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log, "wb") as f:
        os.dup2(f.fileno(), 1)
        os.dup2(f.fileno(), 2)
        try:
            yield
        except Exception as exc:
            sys.stdout.flush()
            sys.stderr.flush()
            lines = log.read_text(errors="replace").strip().splitlines()
            raise RuntimeError(f"{exc} ({lines[-1]})" if lines else str(exc)) from exc
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _export_type(t: Any) -> Any:
    """The numba type an export takes for argument type ``t``: arrays in any layout (``'A'``, writable),
    literals as their type (a callee typed for a constant argument must not keep the constant)."""
    from numba import types

    t = types.unliteral(t)
    if isinstance(t, types.Array):
        return types.Array(t.dtype, t.ndim, "A")
    if not isinstance(t, types.Number | types.Boolean | types.BaseTuple):
        raise TypeError(f"no export for an argument of type {t}")
    return t


def _kind(t: Any) -> str:
    """:func:`borea_sim._compiled.jit.arg_kind` of a value of numba type ``t``."""
    from numba import types
    from numba.np.numpy_support import as_dtype

    if isinstance(t, types.Array):
        d = as_dtype(t.dtype)
        return f"{d.kind}{d.itemsize}:{t.ndim}"
    if isinstance(t, types.BaseTuple):
        return f"tuple{len(t)}"
    d = as_dtype(t)
    return f"{d.kind}{d.itemsize}"


def build(out_dir: Path | None = None, verbose: bool = False) -> Path:
    """Exercise, then compile every kernel numba compiled into ``borea_sim/_compiled/_kernels_aot*.so``;
    its path.

    Run it in a process of its own (as ``python -m borea_sim._compiled.aot`` does): it switches numba's
    cache to a temporary directory and must be the first to import :mod:`borea_sim._compiled.jit`."""
    if "borea_sim._compiled.jit" in sys.modules or "numba" in sys.modules:  # too late for the settings below
        raise RuntimeError("the build needs a process of its own (python -m borea_sim._compiled.aot): "
                           "numba or borea_sim._compiled.jit was imported already")
    os.environ["BOREA_NO_AOT"] = "1"
    os.environ.pop("BOREA_NO_JIT", None)
    with tempfile.TemporaryDirectory(prefix="borea-aot-") as tmp:
        # an empty numba cache: every kernel compiles here, callees included (from the cache, a callee
        # comes linked into its caller and has no signatures of its own)
        os.environ["NUMBA_CACHE_DIR"] = tmp
        return _build(out_dir, verbose)


def _build(out_dir: Path | None, verbose: bool) -> Path:
    from borea_sim._compiled import jit as _jit

    if _jit.MODE != "jit":
        raise RuntimeError("the build needs numba's JIT (numba is not installed)")
    from numba import types
    from numba.pycc import CC

    cc = CC(_jit.AOT_MODULE.rpartition(".")[2])  # first: it checks for a C compiler
    digest = _jit.source_digest()  # of the sources the exercise compiles
    exercise()
    cc.verbose = verbose
    table: dict[str, list[tuple[str, tuple[str, ...]]]] = {}
    unused: list[str] = []
    skipped: list[str] = []
    for n, (key, disp) in enumerate(sorted(_jit.KERNELS.items())):
        if not key.startswith("borea_sim."):  # outside the sources source_digest covers
            unused.append(key)
            continue
        entries: dict[tuple[str, ...], str] = {}
        for sig in disp.nopython_signatures:
            try:
                args = [_export_type(t) for t in sig.args]
                kinds = tuple(_kind(t) for t in args)
            except Exception:  # e.g. an omitted optional argument (a callee's signature): not exported
                skipped.append(f"{key}{tuple(map(str, sig.args))}")
                continue
            if kinds in entries:
                continue  # e.g. the same dtypes in another layout: one 'A' export serves both
            name = f"k{n}_{len(entries)}"
            cc.export(name, types.unliteral(sig.return_type)(*args))(disp.py_func)
            entries[kinds] = name
        if entries:
            table[key] = [(name, kinds) for kinds, name in entries.items()]
        else:
            unused.append(key)
    manifest = json.dumps({"digest": digest, "kernels": table}, sort_keys=True)

    def manifest_fn() -> str:
        return manifest

    cc.export("manifest", types.unicode_type())(manifest_fn)
    target = Path(_jit.__file__).parent if out_dir is None else out_dir
    with tempfile.TemporaryDirectory(prefix="borea-aot-") as tmp:
        cc.output_dir = tmp
        with _quiet(Path(tmp) / "compiler.log"):
            cc.compile()
        built = Path(tmp) / cc.output_file
        final = target / built.name
        shutil.copy2(built, target / (built.name + ".part"))
        os.replace(target / (built.name + ".part"), final)  # a running process keeps the old file
    if skipped:
        print("borea aot: signatures not exported (callers compile their own): " + ", ".join(skipped))
    if unused:
        print("borea aot: not exported (outside borea_sim, or never run by the build's simulations; "
              "plain Python): " + ", ".join(unused))
    return final


def fresh() -> bool:
    """Whether the built extension matches the sources (checked in a fresh interpreter: this one may
    have imported :mod:`borea_sim._compiled.jit` already)."""
    import subprocess

    code = "import borea_sim._compiled.jit as j; print(j.MODE)"
    env = {k: v for k, v in os.environ.items() if k not in ("BOREA_NO_AOT", "BOREA_NO_JIT")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    return r.stdout.strip() == "aot"


def main(argv: list[str] | None = None) -> int:
    """``python -m borea_sim._compiled.aot [--if-stale] [-v]``: build (``--if-stale``: unless the extension is
    fresh); one line on success or failure (exit 0 / 1)."""
    argv = sys.argv[1:] if argv is None else argv
    if any(a not in ("-v", "--verbose", "--if-stale") for a in argv):
        print("usage: python -m borea_sim._compiled.aot [--if-stale] [-v]", file=sys.stderr)
        return 2
    if "--if-stale" in argv and fresh():
        print("borea aot: up to date")
        return 0
    try:
        path = build(verbose=bool(argv))
    except Exception as exc:  # no compiler, no pycc, an unexportable kernel: the JIT stays
        msg = str(exc).strip().splitlines()
        print(f"borea aot: build failed, kernels stay on numba JIT ({type(exc).__name__}: "
              f"{msg[0] if msg else ''})", file=sys.stderr)
        return 1
    print(f"borea aot: {path.name} built ({path.stat().st_size // 1024} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
