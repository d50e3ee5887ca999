"""``log.csv`` formatted by a second process while the simulation runs (issue 9 §8: start-up).

Formatting the 100 s paper mission's 5 001 × 67 floats at ``%.17g`` costs ~0.12 s of CPU, a third of
the simulation itself, and it is C-level float formatting (no faster writer exists in Python). With a
second core it need not wait for the end of the flight: :func:`open_log_stream` forks a writer process
before the flight; the flight log's rows live in shared memory (``MAP_SHARED``); the flight says how
many rows are final (:meth:`LogStream.advance`, from ``run_batch``'s ``progress`` hook every 50 control
steps: 8 bytes on a pipe); the writer formats each new slice with
:func:`~borea_sim.mission.flight_log.format_rows` into ``.log.csv.<pid>.part`` beside ``log.csv`` and
reports ``(rows, bytes)`` after each slice. :meth:`LogStream.finish` sends the final row count; the
writer formats the last slice, closes and renames the file and says so. The bytes are those of
:meth:`FlightLog.write_csv` (rows format independently of each other).

The writer is kept off the flight's core: Linux wakes a task on its waker's core, where the writer
would preempt the flight, which then waits for it (measured on the shared 2-core machine: the flight
0.35 → 0.48 s, nothing gained). So the writer's CPU affinity is every core but the one the flight last
ran on (re-checked at each :meth:`LogStream.advance`; released at :meth:`LogStream.finish`), and it
runs as ``SCHED_BATCH`` (no wake-up preemption if the flight moves to its core anyway).
``SCHED_IDLE`` was tried: with other load on the machine the writer then got almost no CPU time.

Hand-written rather than ``multiprocessing`` or ``concurrent.futures``: those import ~20 ms of modules,
pickle the rows and start a process that imports numpy again (spawn) or run a manager; here the child
is a bare ``os.fork`` that reads shared memory, formats and writes, and ends with ``os._exit`` (a
forked child must not run the parent's ``atexit`` handlers or flush its inherited buffers).

Never a missing or partial ``log.csv``. Without ``os.fork``, with one usable core or with other
threads running (fork would copy their locks), ``finish`` writes the file in this process as
:meth:`FlightLog.write_csv`; also, with one log line, when the writer failed or died. A writer that
does not answer within :data:`FINISH_WAIT_S` is killed and ``finish`` formats the rows after its last
reported slice itself. A flight that ends by an exception (Ctrl-C) kills and reaps the writer and
removes the part file (and the output directory if this stream created it and it is empty); if this
process dies, the writer sees the pipe close, does the same and exits. No process is left behind:
:meth:`LogStream.close` (the end of the ``with`` block) reaps the writer, which after ``finish`` has
already exited or is exiting.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import struct
import threading
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from borea_sim.mission.flight_log import COLUMNS, CSV_HEADER, FlightLog, format_rows

__all__ = ["FINISH_WAIT_S", "LogStream", "open_log_stream"]

_log = logging.getLogger("borea.sim")
_COUNT = struct.Struct("<q")  # flight → writer: rows final so far (>= 0); -(rows + 1): the last count
_REPORT = struct.Struct("<qq")  # writer → flight: (rows, bytes) in the part file; bytes -1: renamed
#: at most this many rows per slice of the writer
SLICE_ROWS = 250
#: seconds :meth:`LogStream.finish` waits for the writer's last slice before formatting it itself
FINISH_WAIT_S = 2.0


class LogStream:
    """The flight log of one flight and the process writing its ``log.csv`` (see the module docstring).

    Use as a context manager around the flight; call :meth:`advance` as rows are recorded and
    :meth:`finish` when the flight is over (leaving the block without it abandons the file)."""

    def __init__(self, path: str | Path, n_rows: int, *, stream: bool = True) -> None:
        self.path = Path(path)
        self.writer_pid: int | None = None
        self._fd: int | None = None  # write end of the row-count pipe
        self._rep: int | None = None  # read end of the writer's report pipe
        self._reported = (0, 0)  # the writer's last (rows, bytes)
        self._renamed = False  # the writer said: log.csv complete
        self._sent = 0
        self._made_dir = False
        self._failure: str | None = None  # what happened to a writer that ended before finish
        self._cpus: set[int] = set()
        self._away_from: int | None = None  # the writer's affinity excludes this core (the flight's)
        storage = _shared_rows(n_rows) if stream and _can_fork() else None
        self.log = FlightLog(n_rows, storage)
        self._storage = storage
        if storage is not None:
            self._start()

    # ------------------------------------------------------------------------------------------ flight
    def advance(self, _step: int | None = None) -> None:
        """Tell the writer that the log's rows so far are final (a few µs; callable as a ``progress``
        hook)."""
        if self._fd is None or self.log.n == self._sent:
            return
        if self.log.data is not self._storage:  # the log outgrew its shared rows: written by finish
            self._discard()
            return
        if self._send(self.log.n):
            self._read_reports()
            self._keep_off_our_core()

    def finish(self) -> None:
        """The flight is over: ``log.csv`` complete and closed on return (see the module docstring)."""
        if self.writer_pid is not None and self.log.data is not self._storage:
            self._discard()
        if self.writer_pid is not None and self._send(-(self.log.n + 1)):
            if self._cpus:  # the flight is over: any core will do
                with contextlib.suppress(OSError):
                    os.sched_setaffinity(self.writer_pid, self._cpus)
            if self._wait_renamed():
                return
        if self.writer_pid is not None:  # no answer, or gone: take over from its last slice
            pid = self.writer_pid
            why = self._stop()
            if why is None and self._take_over(_part_path(self.path, pid)):
                return
            self._failure = self._failure or why or "its part file is not as reported"
        if self._failure is not None:
            _log.warning("log.csv writer process failed (%s); writing log.csv in this process",
                         self._failure)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.log.write_csv(self.path)

    def close(self) -> None:
        """Reap the writer; one still running (no :meth:`finish`, e.g. Ctrl-C) is killed first and its
        part file removed."""
        if self.writer_pid is None:
            return
        if self._renamed:
            os.waitpid(self.writer_pid, 0)  # exiting after its last answer
            self.writer_pid = None
            return
        self._discard()
        if self._made_dir:
            with contextlib.suppress(OSError):
                self.path.parent.rmdir()  # only if empty

    def __enter__(self) -> LogStream:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ------------------------------------------------------------------------------------------ inside
    def _start(self) -> None:
        assert self._storage is not None
        try:
            self._made_dir = not self.path.parent.exists()
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError:
            return  # finish writes the log (and fails as write_csv does)
        r, w = os.pipe()
        rep_r, rep_w = os.pipe()
        try:
            pid = os.fork()
        except OSError as exc:
            for fd in (r, w, rep_r, rep_w):
                os.close(fd)
            _log.info("log.csv written after the flight (no writer process: %s)", exc)
            return
        if pid == 0:  # the writer
            code = 1
            try:
                os.close(w)
                os.close(rep_r)
                code = _writer(r, rep_w, self._storage, self.path, self._made_dir)
            finally:
                os._exit(code)
        os.close(r)
        os.close(rep_w)
        os.set_blocking(w, False)  # a writer that stopped reading must not stall the flight
        os.set_blocking(rep_r, False)
        self.writer_pid, self._fd, self._rep = pid, w, rep_r
        with contextlib.suppress(AttributeError, OSError):
            self._cpus = os.sched_getaffinity(0)
        self._keep_off_our_core()

    def _send(self, value: int) -> bool:
        """One count to the writer; False when it is gone (or, for the last count, its pipe full)."""
        assert self._fd is not None
        try:
            os.write(self._fd, _COUNT.pack(value))
        except BlockingIOError:  # the writer is behind: the next count says more
            return value >= 0
        except OSError:  # the writer is gone
            return False
        if value >= 0:
            self._sent = value
        return True

    def _keep_off_our_core(self) -> None:
        cpu = _current_cpu()
        if cpu is None or cpu == self._away_from or self.writer_pid is None:
            return
        self._away_from = cpu
        others = self._cpus - {cpu}
        if others:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(self.writer_pid, others)

    def _read_reports(self) -> bool:
        """Take the writer's reports so far; False once its pipe is closed (the writer exited)."""
        assert self._rep is not None
        data, open_ = b"", True
        with contextlib.suppress(BlockingIOError):
            while chunk := os.read(self._rep, 65536):
                data += chunk
            open_ = False
        for rows, size in _REPORT.iter_unpack(data[:len(data) // _REPORT.size * _REPORT.size]):
            if size < 0:
                self._renamed = rows == self.log.n
            else:
                self._reported = (rows, size)
        return open_

    def _wait_renamed(self) -> bool:
        """Wait up to :data:`FINISH_WAIT_S` for the writer's last answer: the log is complete."""
        import select
        import time

        assert self._rep is not None
        deadline = time.monotonic() + FINISH_WAIT_S
        while not self._renamed:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._rep], [], [], left)[0] or not self._read_reports():
                break
        if self._renamed:
            self._close_pipes()
        return self._renamed

    def _take_over(self, part: Path) -> bool:
        """Complete the part file of a stopped writer from its last reported slice and rename it."""
        rows, size = self._reported
        if size == 0:  # not even the header: nothing to keep
            _remove(part)
            return False
        try:
            with open(part, "r+b") as out:
                if os.fstat(out.fileno()).st_size < size or rows > self.log.n:
                    raise OSError("part file shorter than reported")
                out.truncate(size)
                out.seek(size)
                out.write(format_rows(self.log.data[rows:self.log.n]).encode("latin-1"))
            os.replace(part, self.path)
        except OSError:
            _remove(part)
            return False
        return True

    def _stop(self) -> str | None:
        """Stop the writer (SIGKILL) and reap it, its reports read; what went wrong with it if it had
        ended by itself (it only does so on failure)."""
        pid, self.writer_pid = self.writer_pid, None
        assert pid is not None
        done, status = os.waitpid(pid, os.WNOHANG)
        why = None
        if done == 0:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)  # killed first: it must not see the pipe close and clean up
            os.waitpid(pid, 0)
        else:
            code = os.waitstatus_to_exitcode(status)
            why = f"exit status {code}" if code >= 0 else f"killed by signal {-code}"
        self._read_reports()  # everything it said before it died
        self._close_pipes()
        return why

    def _discard(self) -> None:
        """Stop the writer and remove its part file (noting a failure, if it had one)."""
        pid = self.writer_pid
        if pid is None:
            return
        self._failure = self._failure or self._stop()
        _remove(_part_path(self.path, pid))

    def _close_pipes(self) -> None:
        for fd in (self._fd, self._rep):
            if fd is not None:
                os.close(fd)
        self._fd = self._rep = None


def open_log_stream(path: str | Path, n_rows: int) -> LogStream:
    """A :class:`LogStream` for ``n_rows`` rows into ``path`` (a writer process when this machine and
    process allow one; ``BOREA_LOG_STREAM=0`` turns it off)."""
    return LogStream(path, n_rows, stream=os.environ.get("BOREA_LOG_STREAM", "1") != "0")


# ---------------------------------------------------------------------------------------------- writer
def _writer(fd: int, rep: int, rows: NDArray[np.float64], path: Path, made_dir: bool) -> int:
    """The writer process: format the rows the pipe announces into the part file, reporting (rows,
    bytes) after each slice; after the last count, close, rename and say so (exit 0). When the pipe
    closes first (the flight's process died) or anything fails, remove the part file (and the
    directory if the flight made it for this log and it is empty) and exit 1."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the process group: the flight decides
    with contextlib.suppress(AttributeError, OSError):  # no wake-up preemption of the flight
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    null = os.open(os.devnull, os.O_RDWR)
    for std in (0, 1, 2):  # do not hold the caller's pipes (a `subprocess.run` capture) open
        os.dup2(null, std)
    part = _part_path(path, os.getpid())
    try:
        out = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        size = _write_all(out, CSV_HEADER.encode("latin-1"))
        done, last, pending = 0, -1, b""
        os.write(rep, _REPORT.pack(done, size))
        while last < 0:
            chunk = os.read(fd, 4096)
            if not chunk:
                raise EOFError("the flight's process is gone")
            pending += chunk
            k = len(pending) // _COUNT.size
            n = done
            for (v,) in _COUNT.iter_unpack(pending[:k * _COUNT.size]):
                if v < 0:
                    last = -v - 1
                n = max(n, v, last)
            pending = pending[k * _COUNT.size:]
            n = min(n, len(rows))
            while done < n:
                upto = min(n, done + SLICE_ROWS)
                size += _write_all(out, format_rows(rows[done:upto]).encode("latin-1"))
                done = upto
                os.write(rep, _REPORT.pack(done, size))
        os.close(out)
        os.replace(part, path)
        os.write(rep, _REPORT.pack(done, -1))
        return 0
    except BaseException:
        _remove(part)
        if made_dir:
            with contextlib.suppress(OSError):
                path.parent.rmdir()
        return 1


# ---------------------------------------------------------------------------------------------- helpers
def _can_fork() -> bool:
    """A writer process only pays with a second core, and is only safe without other threads."""
    if not hasattr(os, "fork") or threading.active_count() > 1:
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return cores >= 2


def _current_cpu() -> int | None:
    """The core this process runs on (libc ``sched_getcpu``; None where unavailable)."""
    global _sched_getcpu
    if _sched_getcpu is None:
        try:
            import ctypes

            _sched_getcpu = ctypes.CDLL(None, use_errno=True).sched_getcpu
        except (ImportError, OSError, AttributeError):
            _sched_getcpu = False
    if _sched_getcpu is False:
        return None
    cpu = int(_sched_getcpu())
    return cpu if cpu >= 0 else None


_sched_getcpu: Any = None  # the libc function, False where unavailable, None before the first call


def _shared_rows(n_rows: int) -> NDArray[np.float64] | None:
    """``(n_rows, len(COLUMNS))`` float64 in anonymous shared memory (seen by a forked child)."""
    import mmap

    try:
        buf = mmap.mmap(-1, max(n_rows, 1) * len(COLUMNS) * 8, flags=mmap.MAP_SHARED | mmap.MAP_ANONYMOUS)
    except (OSError, AttributeError, ValueError):
        return None
    return np.frombuffer(buf, dtype=np.float64, count=n_rows * len(COLUMNS)).reshape(n_rows, len(COLUMNS))


def _write_all(fd: int, data: bytes) -> int:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]
    return len(data)


def _part_path(path: Path, pid: int) -> Path:
    return path.with_name(f".{path.name}.{pid}.part")


def _remove(p: Path) -> None:
    with contextlib.suppress(OSError):
        p.unlink()
