"""Test support: stop the node processes a test started (SIGTERM, then SIGKILL after a grace period)."""

from __future__ import annotations

import subprocess


def stop(*procs: subprocess.Popen, grace_s: float = 30.0) -> None:
    """Terminate every process still running, wait up to ``grace_s`` each, kill what is left."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
