"""``log.csv`` written by a second process while the simulation runs (issue 9 §8: start-up).

Formatting the 100 s paper mission's 5 001 × 67 floats at ``%.17g`` costs ~0.12 s of CPU, a third of
the simulation itself, and it is pure C-level float formatting (no faster writer exists in Python). On
a machine with a second core it need not wait for the end of the flight: :func:`open_log_stream` forks
a writer process before the flight, the flight log's rows live in shared memory (``MAP_SHARED``), and
the flight tells the writer how many rows are done (:meth:`LogStream.advance`, from ``run_batch``'s
``progress`` hook, every 50 control steps: 8 bytes on a pipe). The writer formats each new slice with
:func:`~borea_sim.mission.flight_log.format_rows` into ``.log.csv.<pid>.part`` next to ``log.csv``
and renames it when :meth:`LogStream.finish` says the flight is over, so only the last slice is left
after the flight. The bytes are those of :meth:`FlightLog.write_csv` (rows format independently).

Hand-written rather than ``multiprocessing`` or ``concurrent.futures``: those import ~20 ms of modules,
pickle the rows and start a process that re-imports numpy (spawn) or a manager; here the child is a
bare ``os.fork`` that only reads shared memory, formats and writes, and ends with ``os._exit`` (a
forked child must not run the parent's ``atexit`` handlers or flush its inherited buffers).

Never a missing or partial ``log.csv``: without ``os.fork``, with one usable core, with threads running
(fork would copy their locks), or when the writer fails or dies, :meth:`LogStream.finish` writes the file
in this process as :meth:`FlightLog.write_csv` (one log line when the writer failed). A flight that ends
by an exception (Ctrl-C) closes the pipe: the writer removes its part file (and the output directory if
it created it and it is empty) and exits, and is waited for, so no process is left behind.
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

import numpy as np
from numpy.typing import NDArray

from borea_sim.mission.flight_log import COLUMNS, CSV_HEADER, FlightLog, format_rows

__all__ = ["LogStream", "open_log_stream"]

_log = logging.getLogger("borea.sim")
_MSG = struct.Struct("<q")  # rows done (>= 0), or -(rows + 1): the flight is over with that many rows
#: seconds :meth:`LogStream.finish` waits for the writer's last slice before writing the log itself
FINISH_TIMEOUT_S = 60.0


class LogStream:
    """The flight log of one flight and the process writing its ``log.csv`` (see the module docstring).

    Use as a context manager around the flight; call :meth:`advance` as rows are recorded and
    :meth:`finish` when the flight is over (leaving the block without it abandons the file)."""

    def __init__(self, path: str | Path, n_rows: int, *, stream: bool = True) -> None:
        self.path = Path(path)
        self.writer_pid: int | None = None
        self._fd: int | None = None  # write end of the row-count pipe
        self._ack: int | None = None  # read end of the writer's completion pipe
        self._sent = 0
        storage = _shared_rows(n_rows) if stream and _can_fork() else None
        self.log = FlightLog(n_rows, storage)
        if storage is not None:
            self._storage = storage
            self._start()

    # ------------------------------------------------------------------------------------------ parent
    def advance(self, _step: int | None = None) -> None:
        """Tell the writer that the log's rows so far are final (cheap; callable as a ``progress``
        hook)."""
        if self._fd is None or self.log.n == self._sent:
            return
        if self.log.data is not self._storage:  # the log outgrew its shared rows: write it at the end
            self._abandon("the flight log outgrew its shared memory")
            return
        self._send(self.log.n)

    def finish(self) -> None:
        """The flight is over: ``log.csv`` complete and closed on return, by the writer or else here."""
        sent = self._fd is not None and self.log.data is self._storage and self._send(-(self.log.n + 1))
        acked, why = self._reap(FINISH_TIMEOUT_S if sent else 5.0)
        if sent and acked and why is None:
            return
        if sent:
            _log.warning("log.csv writer process failed (%s); writing log.csv in this process",
                         why or "no answer")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.log.write_csv(self.path)

    def close(self) -> None:
        """Abandon the writer (if still running): it removes its part file and exits; waited for."""
        self._reap(5.0)

    def __enter__(self) -> LogStream:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def _start(self) -> None:
        r, w = os.pipe()
        ack_r, ack_w = os.pipe()
        try:
            pid = os.fork()
        except OSError as exc:
            for fd in (r, w, ack_r, ack_w):
                os.close(fd)
            _log.info("log.csv written after the flight (no writer process: %s)", exc)
            return
        if pid == 0:  # the writer
            code = 1
            try:
                os.close(w)
                os.close(ack_r)
                code = _writer(r, ack_w, self._storage, self.path)
            finally:
                os._exit(code)
        os.close(r)
        os.close(ack_w)
        os.set_blocking(w, False)  # a writer that stopped reading must not stall the flight
        self.writer_pid, self._fd, self._ack = pid, w, ack_r

    def _send(self, value: int) -> bool:
        assert self._fd is not None
        try:
            os.write(self._fd, _MSG.pack(value))
        except BlockingIOError:  # the pipe is full (the writer is behind): the next count says more
            return value >= 0
        except OSError:  # the writer is gone
            self._abandon(None)
            return False
        if value >= 0:
            self._sent = value
        return True

    def _abandon(self, why: str | None) -> None:
        if why:
            _log.info("log.csv written after the flight (%s)", why)
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _reap(self, timeout_s: float) -> tuple[bool, str | None]:
        """Close the pipes and wait (up to ``timeout_s``, then kill) for the writer to exit: whether it
        said the log is complete, and what went wrong with it, if anything."""
        self._abandon(None)  # the writer sees the end of the pipe: done (after the end count) or abandon
        acked, exited = False, True
        if self._ack is not None:
            acked, exited = _read_to_eof(self._ack, timeout_s)
            os.close(self._ack)
            self._ack = None
        if self.writer_pid is None:
            return False, None
        pid, self.writer_pid = self.writer_pid, None
        if not exited:
            os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
        code = os.waitstatus_to_exitcode(status)
        if code == 0 and acked:
            return True, None
        _remove(_part_path(self.path, pid))
        if code == 0:
            return False, "no answer"
        return False, f"exit status {code}" if code > 0 else f"killed by signal {-code}"


def open_log_stream(path: str | Path, n_rows: int) -> LogStream:
    """A :class:`LogStream` for ``n_rows`` rows into ``path`` (a writer process when this machine and
    process allow one; ``BOREA_LOG_STREAM=0`` turns it off)."""
    return LogStream(path, n_rows, stream=os.environ.get("BOREA_LOG_STREAM", "1") != "0")


# ---------------------------------------------------------------------------------------------- writer
def _writer(fd: int, ack: int, rows: NDArray[np.float64], path: Path) -> int:
    """The writer process: format the rows the pipe announces into the part file; rename it when the
    flight is over (exit 0, ``b"1"`` on ``ack``); remove it when the pipe closes first (exit 1)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the process group: the parent decides
    null = os.open(os.devnull, os.O_RDWR)
    for std in (0, 1, 2):  # do not hold the caller's pipes (a `subprocess.run` capture) open
        os.dup2(null, std)
    made_dir = False
    try:
        path.parent.mkdir(parents=True)
        made_dir = True
    except FileExistsError:
        pass
    part = _part_path(path, os.getpid())
    done, end, pending = 0, False, b""
    try:
        with open(part, "wb", buffering=0) as out:
            out.write(CSV_HEADER.encode("latin-1"))
            while not end:
                chunk = os.read(fd, 4096)
                if not chunk:
                    raise EOFError("the flight ended without finishing the log")
                pending += chunk
                k = len(pending) // _MSG.size * _MSG.size
                n = done
                for (v,) in _MSG.iter_unpack(pending[:k]):
                    if v < 0:
                        n, end = -v - 1, True
                        break
                    n = max(n, v)
                pending = pending[k:]
                if n > done:
                    out.write(format_rows(rows[done:n]).encode("latin-1"))
                    done = n
        os.replace(part, path)
    except BaseException:
        _remove(part)
        if made_dir:
            with contextlib.suppress(OSError):
                path.parent.rmdir()
        return 1
    os.write(ack, b"1")
    return 0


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


def _shared_rows(n_rows: int) -> NDArray[np.float64] | None:
    """``(n_rows, len(COLUMNS))`` float64 in anonymous shared memory (seen by a forked child)."""
    import mmap

    try:
        buf = mmap.mmap(-1, max(n_rows, 1) * len(COLUMNS) * 8, flags=mmap.MAP_SHARED | mmap.MAP_ANONYMOUS)
    except (OSError, AttributeError, ValueError):
        return None
    return np.frombuffer(buf, dtype=np.float64, count=n_rows * len(COLUMNS)).reshape(n_rows, len(COLUMNS))


def _part_path(path: Path, pid: int) -> Path:
    return path.with_name(f".{path.name}.{pid}.part")


def _remove(p: Path) -> None:
    with contextlib.suppress(OSError):
        p.unlink()


def _read_to_eof(fd: int, timeout_s: float) -> tuple[bool, bool]:
    """Read the writer's completion pipe until it closes (the writer exited) or ``timeout_s``: whether
    it said ``1`` (the log is complete), and whether it closed."""
    import select
    import time

    deadline = time.monotonic() + timeout_s
    said = b""
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            return said == b"1", False
        chunk = os.read(fd, 16)
        if not chunk:
            return said == b"1", True
        said += chunk
