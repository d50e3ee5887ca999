"""Supervisor events: what an operator reads in the log (/rosout) and in a batch run's summary.

A phase change, an arming decision (with the refusal's reason), a take-off, a failsafe, a landing, a
touchdown, a disarm: each is one :class:`Event` — a level and one line of text at a simulation stamp. The
supervisor (:mod:`borea_sim.supervisor.supervisor`) only *returns* them; the node shells log them through
their logger at the level given, the batch loop keeps them in :class:`borea_sim.simulation.BatchResult`.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ERROR", "INFO", "WARN", "Event"]

INFO = "INFO"
WARN = "WARN"
ERROR = "ERROR"


@dataclass(frozen=True)
class Event:
    """One supervisor event: ``level`` is ``INFO`` | ``WARN`` | ``ERROR``, ``text`` one line."""

    stamp_ns: int
    level: str
    text: str

    def as_dict(self) -> dict[str, object]:
        """JSON form (``summary.json``): ``{"t_s", "level", "text"}``."""
        return {"t_s": self.stamp_ns * 1e-9, "level": self.level, "text": self.text}

    def __str__(self) -> str:
        return f"[{self.stamp_ns * 1e-9:8.2f} s] {self.level:5s} {self.text}"
