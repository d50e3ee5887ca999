"""Ahead-of-time kernels (issue 9 section 8, start-up): when the extension is used, when it is not, and
that its kernels compute what numba's JIT computes, bit for bit."""

from __future__ import annotations

import copy
import json
import logging
import math
import os
import pickle
import shutil
import struct
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from borea_sim._compiled import jit as _jit
from borea_sim.config import config_dir

PAPER = str(config_dir() / "scenarios" / "paper.yaml")
PACKAGE = Path(_jit.__file__).resolve().parent.parent  # borea_sim


def _fake_extension(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, body: str) -> None:
    """A Python module standing in for the extension (``manifest()`` and the exported functions)."""
    name = f"fake_aot_{abs(hash(body))}"
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(body))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(_jit, "AOT_MODULE", name)


def test_a_fresh_extension_serves_its_exports(tmp_path, monkeypatch):
    table = {"m.f": [["k0", ["f8", "f8:1"]]]}
    _fake_extension(tmp_path, monkeypatch, f"""
        import json
        def manifest():
            return json.dumps({{"digest": {_jit.source_digest()!r}, "kernels": {table!r}}})
        def k0(a, x):
            return a + x.sum()
    """)
    table = _jit._load_aot()
    assert table is not None and list(table) == ["m.f"]
    (f, kinds), = table["m.f"]
    assert kinds == ("f8", "f8:1") and f(1.0, np.ones(3)) == 4.0


def test_a_stale_or_broken_extension_is_not_used_and_says_why(tmp_path, monkeypatch, caplog):
    caplog.set_level(logging.INFO, logger="borea_sim._compiled.jit")
    _fake_extension(tmp_path, monkeypatch, """
        import json
        def manifest():
            return json.dumps({"digest": "0" * 64, "kernels": {}})
    """)
    assert _jit._load_aot() is None and "stale" in caplog.text
    caplog.clear()
    _fake_extension(tmp_path, monkeypatch, "raise OSError('undefined symbol: NRT_foo')\n")
    assert _jit._load_aot() is None and "unusable" in caplog.text and "NRT_foo" in caplog.text
    caplog.clear()
    _fake_extension(tmp_path, monkeypatch, "def manifest():\n    return 'not json'\n")
    assert _jit._load_aot() is None and "unusable" in caplog.text
    monkeypatch.setattr(_jit, "AOT_MODULE", "borea_sim._no_such_extension")
    assert _jit._load_aot() is None


def test_the_real_extension_is_stale_when_the_digest_differs(monkeypatch, caplog):
    try:
        __import__(_jit.AOT_MODULE)
    except ImportError:
        pytest.skip("the AOT extension is not built (python -m borea_sim._compiled.aot)")
    caplog.set_level(logging.INFO, logger="borea_sim._compiled.jit")
    monkeypatch.setattr(_jit, "source_digest", lambda root=None: "f" * 64)
    assert _jit._load_aot() is None and "stale" in caplog.text


def test_source_digest_follows_every_source_file(tmp_path):
    root = tmp_path / "borea_sim"
    shutil.copytree(PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    d0 = _jit.source_digest(root)
    assert d0 == _jit.source_digest()  # paths relative to the package: the copy digests the same
    (root / "notes.txt").write_text("not a source file\n")
    assert _jit.source_digest(root) == d0
    imu = root / "sensors" / "imu.py"
    imu.write_text(imu.read_text().replace("c = code_lo[i]", "c = code_lo[i] + 0.0"))
    d1 = _jit.source_digest(root)
    assert d1 != d0
    # a module without kernels: its constants and functions may be compiled into kernels elsewhere
    signals = root / "signals.py"
    signals.write_text(signals.read_text() + "\nX = 1\n")
    d2 = _jit.source_digest(root)
    assert d2 not in (d0, d1)
    (root / "navigation" / "new_kernels.py").write_text("from borea_sim._compiled.jit import njit\n")
    assert _jit.source_digest(root) not in (d0, d1, d2)


def test_selector_calls_the_matching_export_else_python(monkeypatch, caplog):
    caplog.set_level(logging.INFO, logger="borea_sim._compiled.jit")

    def py(a, x):
        return ("python", a, x)

    entries = [(lambda a, x: ("f8,f8:1", a, x), ("f8", "f8:1")),
               (lambda a, x: ("i8,f8:2", a, x), ("i8", "f8:2"))]
    sel = _jit._selector("m.f", py, entries)
    assert sel(1.0, np.zeros(2))[0] == "f8,f8:1"
    assert sel(np.int64(3), np.zeros((2, 2)))[0] == "i8,f8:2"
    assert sel(1, np.zeros(2))[0] == "python"   # an int is not a float64 (numba would compile anew)
    assert sel(1.0, np.zeros(2, dtype=np.int64))[0] == "python"   # same item size, other dtype
    assert caplog.text.count("no export") == 1  # said once
    monkeypatch.setattr(_jit, "_CHECK", True)
    with pytest.raises(TypeError, match="no export"):
        sel(1.0, np.zeros(3, dtype=np.float32))
    assert sel.__wrapped__ is py and sel.__name__ == "py"


def test_arg_kind():
    values = (1.0, 2, True, np.float64(1), np.zeros((2, 3)), np.zeros(2, bool), (1.0, 2.0, 3.0))
    assert [_jit.arg_kind(v) for v in values] == ["f8", "i8", "b1", "f8", "f8:2", "b1:1", "tuple3"]


def test_exports_drop_literal_types_and_take_any_layout():
    """A callee typed for a constant argument (``Literal[int](3)``) is exported for every int, an array
    for any layout; an omitted optional argument has no export."""
    types = pytest.importorskip("numba").types
    from borea_sim._compiled.aot import _export_type, _kind

    assert _export_type(types.IntegerLiteral(3)) == types.int64
    assert _export_type(types.BooleanLiteral(True)) == types.boolean
    a = _export_type(types.Array(types.float64, 2, "C", readonly=True))
    assert (a.layout, a.mutable, _kind(a)) == ("A", True, "f8:2")
    assert _kind(_export_type(types.UniTuple(types.float64, 3))) == "tuple3" == _jit.arg_kind((1.0, 2.0, 3.0))
    with pytest.raises(TypeError):
        _export_type(types.Omitted(None))


def _kernel_modules() -> list[str]:
    """Every borea_sim module whose source mentions ``njit``."""
    mods = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if b"njit" in path.read_bytes() and path.name != "__init__.py":
            mods.append(".".join(("borea_sim", *path.relative_to(PACKAGE).with_suffix("").parts)))
    return mods


def test_the_extension_exports_every_kernel():
    """The build's simulations ran every kernel (a new kernel they miss would run as plain Python)."""
    if not _jit.AOT_ENABLED:
        pytest.skip(f"kernels run as {_jit.MODE} (AOT extension not built or stale: "
                    "python -m borea_sim._compiled.aot)")
    import importlib

    for name in _kernel_modules():
        importlib.import_module(name)
    assert _jit._aot is not None
    missing = sorted(set(_jit.KERNELS) - set(_jit._aot))
    assert not missing, missing
    assert len(_jit.KERNELS) >= 18


# ---------------------------------------------------------------------------------------------------------
# AOT == JIT on the calls a simulation makes (a process in JIT mode replays them)

def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == b.tobytes())
    if isinstance(a, tuple | list):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | np.floating):
        return struct.pack("d", a) == struct.pack("d", b)  # nan, -0.0: bit for bit
    return bool(a == b)


def _record(calls_per_kernel: int = 4) -> dict[str, list[tuple]]:
    """The arguments of the first kernel calls a short simulation of each law makes from Python."""
    from borea_sim.mission.scenario import load_scenario
    from borea_sim.sim_config import load_sim_config
    from borea_sim.simulation import run_batch

    calls: dict[str, list[tuple]] = {}
    patched = []

    def recorder(key: str, f: Any) -> Any:
        def call(*args: Any) -> Any:
            seen = calls.setdefault(key, [])
            if len(seen) < calls_per_kernel:
                seen.append(copy.deepcopy(args))
            return f(*args)
        return call

    by_id = {id(f): (key, f) for key, f in _jit.KERNELS.items()}
    for mod in [m for n, m in list(sys.modules.items()) if n.startswith("borea_sim") and m is not None]:
        for name, value in list(vars(mod).items()):
            if id(value) in by_id:
                patched.append((mod, name, value))
                setattr(mod, name, recorder(*by_id[id(value)]))
    try:
        paper = load_scenario(PAPER)
        for grade, law in (("rtk", "emc"), ("paper", "pid")):
            run_batch(load_sim_config(sensor_grade=grade), paper, seed=2, duration_s=2.0, controller=law)
    finally:
        for mod, name, value in patched:
            setattr(mod, name, value)
    return calls


def _replay(calls: dict[str, list[tuple]]) -> dict[str, list[tuple]]:
    """Each call again on copies: (return value, the arguments afterwards: kernels write into them)."""
    out = {}
    for key, arglists in calls.items():
        out[key] = []
        for args in arglists:
            a = copy.deepcopy(args)
            ret = _jit.KERNELS[key](*a)
            out[key].append((ret, a))
    return out


_JIT_REPLAY = """
import importlib, pickle, sys
from borea_sim._compiled import jit as _jit
assert _jit.MODE == "jit", _jit.MODE
calls = pickle.load(open(sys.argv[1], "rb"))
for key in calls:
    importlib.import_module(key.rpartition(".")[0])
sys.path.insert(0, sys.argv[3])
from test_aot import _replay
pickle.dump(_replay(calls), open(sys.argv[2], "wb"))
"""


@pytest.mark.slow
def test_aot_and_jit_kernels_agree_bit_for_bit(tmp_path):
    if not _jit.AOT_ENABLED:
        pytest.skip(f"kernels run as {_jit.MODE} (AOT extension not built or stale: "
                    "python -m borea_sim._compiled.aot)")
    calls = _record()
    assert {"borea_sim.plant.dynamics._advance", "borea_sim.sensors.imu._imu_measure_rows"} <= set(calls)
    aot = _replay(calls)
    (tmp_path / "calls.pkl").write_bytes(pickle.dumps(calls))
    env = {k: v for k, v in os.environ.items() if k != "BOREA_NO_JIT"} | {"BOREA_NO_AOT": "1"}
    cmd = [sys.executable, "-c", _JIT_REPLAY, str(tmp_path / "calls.pkl"), str(tmp_path / "jit.pkl"),
           str(Path(__file__).parent)]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    jit = pickle.loads((tmp_path / "jit.pkl").read_bytes())
    assert set(jit) == set(aot)
    for key in aot:
        for (ra, aa), (rj, aj) in zip(aot[key], jit[key], strict=True):
            assert _same(ra, rj) and _same(aa, aj), key
    # the calls did something: the plant's RK4 steps wrote finite, non-zero truth rows
    (_, args), = aot["borea_sim.plant.dynamics._advance"][:1]
    assert np.any(args[-1] != 0.0) and all(math.isfinite(v) for v in np.ravel(args[-1]))


@pytest.mark.slow
def test_a_borea_sim_process_with_a_fresh_extension_never_imports_numba(tmp_path):
    from borea_sim._compiled.aot import fresh

    if not fresh():
        pytest.skip("the AOT extension is not built or stale (python -m borea_sim._compiled.aot)")
    code = ("import sys, json; from borea_ros.cli import main; "
            f"rc = main(['sim', '--scenario', {PAPER!r}, '--out', {str(tmp_path / 'o')!r}, "
            "'--duration', '2', '-q', '--figures', 'none']); "
            "import borea_sim._compiled.jit as j; "
            "print(json.dumps([rc, j.MODE, sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numba', 'llvmlite', 'scipy'))]))")
    env = {k: v for k, v in os.environ.items() if k not in ("BOREA_NO_AOT", "BOREA_NO_JIT")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    rc, mode, heavy = json.loads(r.stdout.strip().splitlines()[-1])
    assert (rc, mode, heavy) == (0, "aot", [])
    log = np.genfromtxt(tmp_path / "o" / "log.csv", delimiter=",", names=True)
    assert len(log) > 100 and np.nanmax(log[log.dtype.names[0]]) > 1.5  # it flew the 2 s


@pytest.mark.slow
def test_every_call_of_the_build_simulations_matches_an_export():
    """``BOREA_AOT_CHECK=1``: a call whose argument dtypes or dimensions no export has raises (an AOT
    function itself would take the bytes as they come)."""
    from borea_sim._compiled.aot import fresh

    if not fresh():
        pytest.skip("the AOT extension is not built or stale (python -m borea_sim._compiled.aot)")
    code = ("import borea_sim._compiled.jit as j; assert j.MODE == 'aot' and j._CHECK; "
            "from borea_sim._compiled.aot import exercise; exercise(); print('ok')")
    env = {k: v for k, v in os.environ.items() if k not in ("BOREA_NO_AOT", "BOREA_NO_JIT")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                       env=env | {"BOREA_AOT_CHECK": "1"})
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-2000:]
