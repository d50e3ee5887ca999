"""Link faults of the vehicle emulator, one :class:`FaultChannel` per direction (uplink, downlink).

Each frame offered to a channel at simulation time ``t`` goes through, in order:

1. **outage** windows ``(start_s, duration_s)``: everything offered inside one is lost;
2. **burst loss**, the Gilbert–Elliott model (Gilbert 1960, Elliott 1963): a two-state Markov chain
   stepped once per frame, Good → Bad with probability ``p``, Bad → Good with ``r``; a frame is lost with
   probability ``loss_bad`` in Bad (default 1) and ``loss_good`` in Good (default 0). Stationary Bad share
   ``p / (p + r)``, mean burst length ``1 / r`` frames;
3. independent **drop** with ``drop_probability``;
4. **duplication** with ``duplicate_probability`` (the copy follows one step later);
5. **reordering** with ``reorder_probability``: the frame is held ``reorder_delay_s`` longer than the
   others, so later frames overtake it;
6. a fixed **delay** ``delay_s``.

Frames come out of :meth:`FaultChannel.due` in release order. Every effect is counted; every random
stream is seeded. Garbage injection stays with the emulator's byte output (it needs the frame bytes).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, replace
from typing import Generic, TypeVar

import numpy as np

from borea_sim.signals import NS_PER_S

__all__ = ["ChannelFaults", "FaultChannel", "GilbertElliott", "parse_burst", "parse_outage"]

T = TypeVar("T")


def _check_p(name: str, p: float) -> None:
    if not (isinstance(p, int | float) and math.isfinite(p) and 0.0 <= p <= 1.0):
        raise ValueError(f"{name} must be in [0, 1], got {p!r}")


@dataclass(frozen=True)
class GilbertElliott:
    """Burst-loss chain: ``p`` Good→Bad, ``r`` Bad→Good per frame; loss probability in each state."""

    p: float
    r: float
    loss_bad: float = 1.0
    loss_good: float = 0.0

    def __post_init__(self) -> None:
        for name in ("p", "r", "loss_bad", "loss_good"):
            _check_p(f"burst {name}", getattr(self, name))
        if self.r == 0.0:
            raise ValueError("burst r (Bad -> Good) must be > 0, else the link never recovers")

    @property
    def loss_rate(self) -> float:
        """Long-run share of lost frames."""
        bad = self.p / (self.p + self.r) if self.p + self.r > 0 else 0.0
        return bad * self.loss_bad + (1.0 - bad) * self.loss_good

    @property
    def mean_burst_frames(self) -> float:
        """Mean number of consecutive frames in the Bad state."""
        return 1.0 / self.r


@dataclass(frozen=True)
class ChannelFaults:
    """The faults of one direction (see the module docstring)."""

    drop_probability: float = 0.0
    delay_s: float = 0.0
    duplicate_probability: float = 0.0
    reorder_probability: float = 0.0
    reorder_delay_s: float = 0.01
    burst: GilbertElliott | None = None
    outages: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        for name in ("drop_probability", "duplicate_probability", "reorder_probability"):
            _check_p(name, getattr(self, name))
        for name in ("delay_s", "reorder_delay_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        for start, dur in self.outages:
            if not (math.isfinite(start) and math.isfinite(dur) and start >= 0.0 and dur > 0.0):
                raise ValueError(f"outage needs start >= 0 and duration > 0, got {start!r}:{dur!r}")

    @property
    def active(self) -> bool:
        return bool(self.drop_probability or self.delay_s or self.duplicate_probability
                    or self.reorder_probability or self.burst or self.outages)


def _windows_ns(outages: tuple[tuple[float, float], ...]) -> list[tuple[int, int]]:
    """Outage windows ``(start_s, duration_s)`` as ``[start_ns, end_ns)`` intervals."""
    return [(round(s * NS_PER_S), round((s + d) * NS_PER_S)) for s, d in outages]


class FaultChannel(Generic[T]):
    """One direction's fault stage: :meth:`offer` frames, take them back with :meth:`due`."""

    def __init__(self, faults: ChannelFaults, seed: int) -> None:
        self.faults = faults
        self._rng = np.random.default_rng(seed)
        self._bad = False
        self._heap: list[tuple[int, int, T]] = []
        self._seq = 0
        self._outages_ns = _windows_ns(faults.outages)
        self.counters: dict[str, int] = dict.fromkeys(
            ("offered", "outage_lost", "burst_lost", "dropped", "duplicated", "reordered", "delivered"), 0)

    def add_outage(self, start_s: float, duration_s: float) -> None:
        """One more outage window (simulation seconds), decided while the link runs: a test or bench that
        waits for a flight phase (hover) before it cuts the link. Same checks as ``--outage``."""
        self.faults = replace(self.faults, outages=(*self.faults.outages, (start_s, duration_s)))
        self._outages_ns = _windows_ns(self.faults.outages)

    def in_outage(self, t_ns: int) -> bool:
        return any(a <= t_ns < b for a, b in self._outages_ns)

    def offer(self, item: T, t_ns: int) -> None:
        """A frame enters the channel at ``t_ns`` (simulation time)."""
        f, c, rng = self.faults, self.counters, self._rng
        c["offered"] += 1
        if self._outages_ns and self.in_outage(t_ns):
            c["outage_lost"] += 1
            return
        if f.burst is not None:
            ge = f.burst
            self._bad = (rng.random() >= ge.r) if self._bad else (rng.random() < ge.p)
            if rng.random() < (ge.loss_bad if self._bad else ge.loss_good):
                c["burst_lost"] += 1
                return
        if f.drop_probability and rng.random() < f.drop_probability:
            c["dropped"] += 1
            return
        release = t_ns + round(f.delay_s * NS_PER_S)
        if f.reorder_probability and rng.random() < f.reorder_probability:
            c["reordered"] += 1
            release += round(f.reorder_delay_s * NS_PER_S)
        self._push(release, item)
        if f.duplicate_probability and rng.random() < f.duplicate_probability:
            c["duplicated"] += 1
            self._push(release + 1, item)

    def _push(self, release_ns: int, item: T) -> None:
        heapq.heappush(self._heap, (release_ns, self._seq, item))
        self._seq += 1

    def due(self, t_ns: int) -> list[T]:
        """Frames whose release time is ``<= t_ns``, in release order."""
        out: list[T] = []
        while self._heap and self._heap[0][0] <= t_ns:
            out.append(heapq.heappop(self._heap)[2])
        self.counters["delivered"] += len(out)
        return out


def parse_burst(text: str) -> GilbertElliott:
    """``"P,R"`` or ``"P,R,LOSS_BAD[,LOSS_GOOD]"`` → :class:`GilbertElliott`; one-line ValueError."""
    try:
        values = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise ValueError(f"burst must be P,R[,LOSS_BAD[,LOSS_GOOD]] numbers, got {text!r}") from None
    if not 2 <= len(values) <= 4:
        raise ValueError(f"burst must be P,R[,LOSS_BAD[,LOSS_GOOD]], got {text!r}")
    return GilbertElliott(*values)


def parse_outage(text: str) -> tuple[float, float]:
    """``"START:DURATION"`` (seconds of simulated time) → ``(start_s, duration_s)``; one-line ValueError."""
    start, sep, dur = str(text).partition(":")
    try:
        s, d = float(start), float(dur)
    except ValueError:
        raise ValueError(f"outage must be START:DURATION in seconds, got {text!r}") from None
    if not sep or not (math.isfinite(s) and math.isfinite(d) and s >= 0.0 and d > 0.0):
        raise ValueError(f"outage must be START:DURATION with START >= 0 and DURATION > 0, got {text!r}")
    return s, d
