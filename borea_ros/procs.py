"""Stopping child processes: SIGTERM, a grace period, SIGKILL for what is left.

One rule for the runner's nodes and for the tools that start a bridge, a board or a graph of their own
(``borea bench mavlink``, the HIL-parity check).
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Sequence
from typing import Any

__all__ = ["stop_processes"]


def stop_processes(procs: Sequence[subprocess.Popen], grace_s: float) -> list[Any]:
    """SIGTERM each process still running, give them ``grace_s`` in all to exit, SIGKILL the rest.

    Waits with ``communicate``, so a child blocked on a full stdout/stderr pipe still exits; returns
    each process's unread stderr (``None`` where stderr is not a pipe), in the order of ``procs``.
    """
    for p in procs:
        if p.poll() is None:
            p.terminate()
    deadline = time.monotonic() + grace_s
    errs = []
    for p in procs:
        try:
            _, err = p.communicate(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            _, err = p.communicate()
        errs.append(err)
    return errs
