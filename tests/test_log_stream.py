"""log.csv streamed by a writer process during the flight (borea_sim/mission/log_stream.py, issue 9 §8):
the bytes of FlightLog.write_csv on every path — the writer doing it all, the writer killed or stopped
mid-way (this process finishes), no writer at all (one core, no fork, fork failing) — and no process or
part file left behind."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import borea_sim.mission.log_stream as ls
from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS, FlightLog
from borea_sim.mission.scenario import load_scenario
from borea_sim.sim_config import load_sim_config
from borea_sim.simulation import run_batch

pytestmark = pytest.mark.slow  # the writer is a forked process

N_ROWS = 1203  # not a multiple of the slice sizes


def _rows(n: int = N_ROWS) -> np.ndarray:
    """Rows that exercise %.17g: signs, zeros, tiny and huge magnitudes, NaN, ±inf, integers."""
    rng = np.random.default_rng(9)
    rows = rng.standard_normal((n, len(COLUMNS))) * 10.0 ** rng.integers(-300, 300, (n, len(COLUMNS)))
    rows[::7, 3] = np.nan
    rows[::11, 5] = np.inf
    rows[::13, 6] = -np.inf
    rows[::5, 0] = -0.0
    rows[:, -1] = np.arange(n) % 2
    rows[:, 1] = np.arange(n) * 0.02
    return rows


def _expected(tmp_path: Path, rows: np.ndarray) -> bytes:
    log = FlightLog(len(rows))
    log.data[:] = rows
    log.n = len(rows)
    log.write_csv(tmp_path / "expected.csv")
    return (tmp_path / "expected.csv").read_bytes()


def _fly(stream: ls.LogStream, rows: np.ndarray, *, every: int = 50, at: int | None = None,
         then=None) -> None:
    """Record ``rows`` as a flight does (a row at a time, advance every ``every``); ``then()`` at row
    ``at``."""
    for i, row in enumerate(rows):
        stream.log.data[i] = row
        stream.log.n = i + 1
        if i % every == 0:
            stream.advance()
        if at is not None and i == at:
            then()


def _children() -> set[int]:
    """Living (not zombie) child processes of this process."""
    me, kids = os.getpid(), set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat.rsplit(")", 1)[1].split()
            if int(fields[1]) == me and fields[0] != "Z":
                kids.add(int(d.name))
    return kids


def _assert_clean(out: Path, pid: int | None) -> None:
    assert not list(out.parent.glob(".log.csv.*.part"))
    if pid is not None:
        with pytest.raises(ChildProcessError):  # reaped: no zombie, no orphan
            os.waitpid(pid, os.WNOHANG)


def test_streamed_log_is_write_csv_bytes(tmp_path: Path):
    rows, out = _rows(), tmp_path / "run" / "log.csv"
    with ls.open_log_stream(out, N_ROWS) as stream:
        pid = stream.writer_pid
        assert pid is not None and pid in _children()
        _fly(stream, rows)
        stream.finish()
        assert out.read_bytes() == _expected(tmp_path, rows)  # complete when finish returns
    _assert_clean(out, pid)


def test_streamed_flight_log_equals_write_csv_of_the_same_flight(tmp_path: Path):
    cfg, paper = load_sim_config(), load_scenario(config_dir() / "scenarios" / "paper.yaml")
    out = tmp_path / "log.csv"
    with ls.open_log_stream(out, 501) as stream:
        assert stream.writer_pid is not None
        r = run_batch(cfg, paper, seed=2, duration_s=10.0, progress=stream.advance, log=stream.log)
        stream.finish()
    plain = run_batch(cfg, paper, seed=2, duration_s=10.0)
    plain.log.write_csv(tmp_path / "plain.csv")
    assert r.log.n == 501
    assert out.read_bytes() == (tmp_path / "plain.csv").read_bytes()


def test_writer_killed_mid_way_this_process_writes_the_log(tmp_path: Path, caplog):
    rows, out = _rows(), tmp_path / "log.csv"
    with ls.open_log_stream(out, N_ROWS) as stream:
        pid = stream.writer_pid
        assert pid is not None
        _fly(stream, rows, at=600, then=lambda: os.kill(pid, signal.SIGKILL))
        with caplog.at_level(logging.WARNING, logger="borea.sim"):
            stream.finish()
    assert out.read_bytes() == _expected(tmp_path, rows)
    warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and "writer process failed" in warnings[0].getMessage()
    _assert_clean(out, pid)


def test_writer_that_does_not_answer_is_taken_over(tmp_path: Path, monkeypatch, caplog):
    rows, out = _rows(), tmp_path / "log.csv"
    monkeypatch.setattr(ls, "FINISH_WAIT_S", 0.3)
    with ls.open_log_stream(out, N_ROWS) as stream:
        pid = stream.writer_pid
        assert pid is not None

        def stop_it() -> None:
            time.sleep(0.2)  # let it write some slices first
            os.kill(pid, signal.SIGSTOP)

        _fly(stream, rows, at=700, then=stop_it)
        with caplog.at_level(logging.WARNING, logger="borea.sim"):
            stream.finish()  # kills it, keeps its reported slices, formats the rest
    assert stream._reported[0] > 0  # it had written part of the log
    assert out.read_bytes() == _expected(tmp_path, rows)
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    _assert_clean(out, pid)


@pytest.mark.parametrize("how", ["one core", "no fork", "fork fails", "off"])
def test_without_a_writer_the_log_is_written_at_the_end(tmp_path: Path, monkeypatch, how: str):
    if how == "one core":
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    elif how == "no fork":
        monkeypatch.delattr(os, "fork")
    elif how == "fork fails":
        def fork() -> int:
            raise OSError(11, "Resource temporarily unavailable")
        monkeypatch.setattr(os, "fork", fork)
    else:
        monkeypatch.setenv("BOREA_LOG_STREAM", "0")
    rows, out = _rows(), tmp_path / "log.csv"
    before = _children()
    with ls.open_log_stream(out, N_ROWS) as stream:
        assert stream.writer_pid is None and _children() == before
        _fly(stream, rows)
        assert not out.exists()
        stream.finish()
    assert out.read_bytes() == _expected(tmp_path, rows)


def test_a_log_that_outgrows_its_shared_rows_is_still_complete(tmp_path: Path):
    rows, out = _rows(), tmp_path / "log.csv"
    with ls.open_log_stream(out, 500) as stream:  # fewer rows than the flight records
        pid = stream.writer_pid
        for i, row in enumerate(rows):
            stream.log._grow()
            stream.log.data[i] = row
            stream.log.n = i + 1
            if i % 50 == 0:
                stream.advance()
        stream.finish()
    assert out.read_bytes() == _expected(tmp_path, rows)
    _assert_clean(out, pid)


def test_an_abandoned_flight_leaves_no_file_directory_or_process(tmp_path: Path):
    rows, out = _rows(), tmp_path / "new" / "log.csv"
    with pytest.raises(KeyboardInterrupt), ls.open_log_stream(out, N_ROWS) as stream:
        pid = stream.writer_pid
        _fly(stream, rows[:400])
        raise KeyboardInterrupt
    assert not out.parent.exists()  # made for this log, empty again: removed
    _assert_clean(out, pid)


def test_writer_exits_and_cleans_up_when_the_flight_process_dies(tmp_path: Path):
    out = tmp_path / "log.csv"
    code = ("import os, signal, sys; import borea_sim.mission.log_stream as ls; "
            f"s = ls.open_log_stream({str(out)!r}, 100); s.log.n = 60; s.advance(); "
            "print(s.writer_pid, flush=True); os.kill(os.getpid(), signal.SIGKILL)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == -signal.SIGKILL, r.stderr
    writer = int(r.stdout.split()[0])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{writer}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            break  # gone
        if state == "Z":
            break  # exited, waiting for its new parent to reap it
        time.sleep(0.05)
    else:
        pytest.fail("the writer outlived the flight's process")
    assert not list(tmp_path.glob(".log.csv.*.part")) and not out.exists()
