"""The operator's events of a flight read off the guidance reference: take-off, phase changes, landing,
the wind-envelope failsafe — each one ``(level, text)`` for :meth:`borea_ros.node.BoreaNode.log_events`.

A stopgap of the node shell until the flight supervisor in ``borea_sim`` returns these events itself: it
only compares two consecutive references (``GuidanceState`` phases and envelope status), no rule of its own.
"""

from __future__ import annotations

from typing import NamedTuple

from borea_sim.signals import (
    ENVELOPE_EXCEEDED,
    ENVELOPE_OK,
    ENVELOPE_TILT_LIMITED,
    PHASE_HOLD,
    PHASE_IDLE,
    PHASE_MANOEUVRE,
    GuidanceState,
)

__all__ = ["FlightEvent", "PhaseWatch"]

_PHASE = {PHASE_HOLD: "hold", PHASE_MANOEUVRE: "manoeuvre", PHASE_IDLE: "idle"}
_ENVELOPE = {ENVELOPE_OK: ("info", "wind envelope: back inside, tracking normally"),
             ENVELOPE_TILT_LIMITED: ("warn", "wind envelope: the estimated wind uses most of the tilt "
                                             "authority, tracking degrades"),
             ENVELOPE_EXCEEDED: ("error", "wind envelope exceeded: holding the tilt limit, drifting, "
                                          "landing (failsafe)")}


class FlightEvent(NamedTuple):
    """One operator event: ``level`` ``"info" | "warn" | "error"``, one line of ``text``."""

    level: str
    text: str


def _xyz(v: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{float(c):.2f}" for c in v) + ") m"


#: Served ticks a lower wind-envelope status must hold before it is reported (50 = 1 s at T = 20 ms,
#: Table 2): the monitor's status flickers near its thresholds, a worse one is reported at once.
ENVELOPE_CALM_TICKS = 50


class PhaseWatch:
    """Events between the previous reference and ``ref`` (:meth:`update`, once per served tick)."""

    def __init__(self, calm_ticks: int = ENVELOPE_CALM_TICKS) -> None:
        self.phase: tuple[int, int] | None = None  # (vertical, horizontal)
        self.envelope = ENVELOPE_OK
        self.calm_ticks = calm_ticks
        self._calm = 0  # consecutive ticks below the reported envelope status

    def update(self, ref: GuidanceState) -> list[FlightEvent]:
        out: list[FlightEvent] = []
        phase = (int(ref.phase_vertical), int(ref.phase_horizontal))
        prev, self.phase = self.phase, phase
        if prev is not None and phase != prev:
            t = f"t = {ref.stamp_ns * 1e-9:.2f} s"
            if prev[0] == PHASE_IDLE:
                out.append(FlightEvent("info", f"take-off: climbing towards {_xyz(ref.target_m)} ({t})"))
            elif phase == (PHASE_IDLE, PHASE_IDLE):
                out.append(FlightEvent("info", f"landed: touchdown at {_xyz(ref.position_m)}, rotors idle "
                                               f"until the next setpoint ({t})"))
            else:
                v, h = (_PHASE.get(p, p) for p in phase)
                out.append(FlightEvent("info", f"phase: vertical {v}, horizontal {h} "
                                               f"(target {_xyz(ref.target_m)}, {t})"))
        envelope = int(ref.envelope)
        self._calm = self._calm + 1 if envelope < self.envelope else 0
        if envelope > self.envelope or self._calm >= self.calm_ticks:
            self.envelope, self._calm = envelope, 0
            out.append(FlightEvent(*_ENVELOPE.get(envelope, ("warn", f"wind envelope status {envelope}"))))
        return out
