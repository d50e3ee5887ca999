"""The on-disk memo of the design computations (borea_sim/_compiled/disk_cache.py): exact values, and a
missing, corrupt, tampered or unwritable cache only means the value is computed again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from borea_sim._compiled import disk_cache
from borea_sim._compiled.disk_cache import cache_dir, memo
from borea_sim.maths.pole_placement import _lifted_gains, lifted_predictor_gains

EIGS = (0.9, 0.91, 0.92, 0.93)


@pytest.fixture(autouse=True)
def _fresh_process_memory():
    disk_cache._MEMORY.clear()   # as in a new process: values come from the disk or are computed
    yield
    disk_cache._MEMORY.clear()


def _counting(value):
    calls = []

    def compute():
        calls.append(1)
        return value
    return compute, calls


def test_memo_stores_then_reads_without_computing(tmp_path, monkeypatch):
    monkeypatch.setenv("BOREA_CACHE_DIR", str(tmp_path))
    compute, calls = _counting([0.1, 1 / 3, 2.0 ** -1074])
    assert memo("t", (1, 0.5), compute, sources=(__file__,)) == [0.1, 1 / 3, 2.0 ** -1074]
    assert memo("t", (1, 0.5), compute, sources=(__file__,)) == [0.1, 1 / 3, 2.0 ** -1074]   # memory
    disk_cache._MEMORY.clear()
    assert memo("t", (1, 0.5), compute, sources=(__file__,)) == [0.1, 1 / 3, 2.0 ** -1074]   # disk
    assert len(calls) == 1 and len(list(tmp_path.glob("t-*.json"))) == 1
    memo("t", (1, 0.25), compute, sources=(__file__,))   # other arguments: another entry
    assert len(calls) == 2


def test_corrupt_or_rejected_entries_are_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("BOREA_CACHE_DIR", str(tmp_path))
    compute, calls = _counting([1.5])
    memo("t", (), compute)
    (entry,) = tmp_path.glob("t-*.json")
    entry.write_text("{not json")
    disk_cache._MEMORY.clear()
    assert memo("t", (), compute) == [1.5] and len(calls) == 2
    disk_cache._MEMORY.clear()
    assert memo("t", (), compute, check=lambda v: False) == [1.5] and len(calls) == 3


def test_unwritable_or_disabled_cache_still_computes(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("BOREA_CACHE_DIR", str(blocker / "sub"))   # a path below a file: mkdir fails
    compute, calls = _counting([2.5])
    assert memo("t", (), compute) == [2.5] and len(calls) == 1
    disk_cache._MEMORY.clear()
    assert memo("t", (), compute) == [2.5] and len(calls) == 2   # nothing was stored
    monkeypatch.setenv("BOREA_CACHE_DIR", "off")
    assert cache_dir() is None
    assert memo("t", (), compute) == [2.5] and len(calls) == 3


def test_lifted_gains_from_the_cache_are_the_computed_ones_and_tampering_is_caught(tmp_path, monkeypatch):
    monkeypatch.setenv("BOREA_CACHE_DIR", "off")
    _lifted_gains.cache_clear()
    fresh = lifted_predictor_gains(EIGS, 5)
    monkeypatch.setenv("BOREA_CACHE_DIR", str(tmp_path))
    for _ in range(2):   # computed and stored, then read from disk (in-memory caches cleared)
        _lifted_gains.cache_clear()
        disk_cache._MEMORY.clear()
        assert lifted_predictor_gains(EIGS, 5) == fresh
    (entry,) = Path(tmp_path).glob("lifted_gains-*.json")
    data = json.loads(entry.read_text())
    data["value"] = [v * 1.01 for v in data["value"]]   # gains that miss the eigenvalues
    entry.write_text(json.dumps(data))
    _lifted_gains.cache_clear()
    disk_cache._MEMORY.clear()
    assert lifted_predictor_gains(EIGS, 5) == fresh
    _lifted_gains.cache_clear()


def test_pid_gains_are_the_same_from_the_cache(tmp_path, monkeypatch, cfg):
    from borea_sim.control.base import build_controller
    from borea_sim.design import pid_design

    def gains():
        disk_cache._MEMORY.clear()
        pid_design._place_horizontal.cache_clear()
        pid_design._place_two_level_memo.cache_clear()
        c = build_controller("pid", cfg)
        return c.h, c.v, c.yaw

    monkeypatch.setenv("BOREA_CACHE_DIR", "off")
    fresh = gains()
    monkeypatch.setenv("BOREA_CACHE_DIR", str(tmp_path))
    assert gains() == fresh and len(list(tmp_path.glob("pid_*.json"))) == 3
    assert gains() == fresh   # read from disk
    gains()
