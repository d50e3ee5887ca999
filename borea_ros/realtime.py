"""Real-time graphs: elevated scheduling of the node processes and a control-deadline monitor per node.

* :func:`elevate` (run in each node process of ``borea run sim --realtime`` / ``borea run hw`` between
  fork and exec): ``SCHED_RR`` (config/realtime.yaml ``scheduling``) where permitted (root or
  ``CAP_SYS_NICE``), else a better nice level, else nothing. :func:`describe_policy` tells what a
  process got (the runner logs it per node; each node reports it as ``sched`` on /borea/status).
  Threads created later (Cyclone's) inherit it. Lockstep runs keep their SCHED_BATCH + pinning.
* :class:`DeadlineMonitor`: each node feeds the stamp of every control tick it serves and the wall time
  it served it. The best-case latency (minimum of ``now - stamp``, so the clock offset of a simulated
  clock or a time sync cancels; it may creep up by a quarter period per tick, so a slow clock drift is
  absorbed) is the reference; a tick served more than ``late_factor`` control
  periods later than that, or a skipped tick, is a **deadline miss**. Level over the last ``window_s``:
  WARN from ``warn_misses`` misses, ERROR from ``error_fraction`` of the ticks (control starved).
"""

from __future__ import annotations

import contextlib
import os
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from borea_sim.config import load_config, spec

__all__ = ["DeadlineMonitor", "DeadlineParams", "RealtimeParams", "SchedulingParams", "describe_policy",
           "elevate", "load_realtime"]

OK, WARN, ERROR = 0, 1, 2
#: Nodes that talk to the hardware link: light CPU, served before the compute nodes (``io_rt_priority``).
IO_NODES = frozenset({"mavlink_bridge"})


@dataclass(frozen=True)
class SchedulingParams:
    rt_policy: Literal["rr", "fifo", "none"]
    rt_priority: int = spec(ge=1, le=99)
    io_rt_priority: int = spec(ge=1, le=99)
    vehicle_rt_priority: int = spec(ge=1, le=99)
    nice: int = spec(ge=-20, le=0)

    def for_node(self, name: str) -> SchedulingParams:
        """The scheduling of node ``name``: ``io_rt_priority`` for the nodes on the hardware link."""
        return replace(self, rt_priority=self.io_rt_priority) if name in IO_NODES else self

    def for_vehicle(self) -> SchedulingParams:
        """The scheduling of a vehicle emulator running beside the graph."""
        return replace(self, rt_priority=self.vehicle_rt_priority)


@dataclass(frozen=True)
class DeadlineParams:
    late_factor: float = spec(gt=0.0, le=100.0)
    window_s: float = spec(gt=0.0, le=600.0)
    warn_misses: int = spec(ge=1)
    error_fraction: float = spec(gt=0.0, le=1.0)


@dataclass(frozen=True)
class RealtimeParams:
    scheduling: SchedulingParams
    deadline: DeadlineParams


def load_realtime(path: str | Path | None = None) -> RealtimeParams:
    """config/realtime.yaml (or ``path``); one-line ConfigError on bad input."""
    return load_config(RealtimeParams, "realtime.yaml", path)


def elevate(params: SchedulingParams) -> None:
    """Raise this process's scheduling as far as permitted (see the module docstring); never raises."""
    policies = {"rr": getattr(os, "SCHED_RR", None), "fifo": getattr(os, "SCHED_FIFO", None)}
    policy = policies.get(params.rt_policy)
    if policy is not None:
        try:
            os.sched_setscheduler(0, policy, os.sched_param(params.rt_priority))
            return
        except (OSError, AttributeError):
            pass
    with contextlib.suppress(OSError, AttributeError):
        os.setpriority(os.PRIO_PROCESS, 0, params.nice)


def describe_policy(pid: int = 0) -> str:
    """``"SCHED_RR 10"``, ``"nice -10"`` or ``"normal"`` for process ``pid`` (0 = this one)."""
    try:
        pol = os.sched_getscheduler(pid)
        names = {getattr(os, n): n for n in ("SCHED_RR", "SCHED_FIFO", "SCHED_BATCH", "SCHED_IDLE")
                 if hasattr(os, n)}
        if pol in names:
            return f"{names[pol]} {os.sched_getparam(pid).sched_priority}"
        nice = os.getpriority(os.PRIO_PROCESS, pid)
        return f"nice {nice}" if nice else "normal"
    except OSError:
        return "unknown"


class DeadlineMonitor:
    """Control-deadline misses of one node (see the module docstring)."""

    def __init__(self, params: DeadlineParams, period_ns: int) -> None:
        self.p = params
        self.period_ns = period_ns
        self.best_ns: int | None = None
        self.last_stamp: int | None = None
        self.ticks = self.misses = 0
        self.late_max_ns = 0
        self._window: deque[tuple[int, bool]] = deque()  # (now_ns, missed)
        self._last_now: int | None = None

    def tick(self, stamp_ns: int, now_ns: int) -> bool:
        """Record one served tick; True if it missed its deadline."""
        lat = now_ns - stamp_ns
        # best-case latency, allowed to rise by a quarter period per tick: a slow drift between the
        # stamp clock and the wall (a realtime plant that runs a few % slow) is not a miss, a tick
        # suddenly late by more than a period is
        if self.best_ns is None or lat < self.best_ns:
            self.best_ns = lat
        else:
            self.best_ns = min(lat, self.best_ns + self.period_ns // 4)
        late = lat - self.best_ns
        skipped = 0
        if self.last_stamp is not None and stamp_ns > self.last_stamp:
            skipped = max(0, (stamp_ns - self.last_stamp) // self.period_ns - 1)
        self.last_stamp = stamp_ns if self.last_stamp is None else max(self.last_stamp, stamp_ns)
        missed = late > self.p.late_factor * self.period_ns
        self.ticks += 1 + skipped
        self.misses += int(missed) + skipped
        self.late_max_ns = max(self.late_max_ns, late)
        for _ in range(int(skipped)):
            self._window.append((now_ns, True))
        self._window.append((now_ns, missed))
        self._last_now = now_ns
        self._trim(now_ns)
        return missed

    def _trim(self, now_ns: int) -> None:
        horizon = now_ns - round(self.p.window_s * 1e9)
        while self._window and self._window[0][0] < horizon:
            self._window.popleft()

    def level(self, now_ns: int) -> int:
        """OK / WARN / ERROR over the last window (ERROR too when no tick came for 5 periods)."""
        if self._last_now is not None and now_ns - self._last_now > 5 * self.period_ns:
            return ERROR
        self._trim(now_ns)
        n = len(self._window)
        missed = sum(m for _, m in self._window)
        if n and missed >= self.p.error_fraction * n and missed >= self.p.warn_misses:
            return ERROR
        return WARN if missed >= self.p.warn_misses else OK

    def values(self) -> dict[str, str]:
        return {"deadline_ticks": str(self.ticks), "deadline_misses": str(self.misses),
                "deadline_late_max_ms": f"{self.late_max_ns / 1e6:.1f}"}
