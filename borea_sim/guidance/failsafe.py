"""Link-loss failsafe references (hardware mode): the ``descend`` mode's guidance override.

When the MAVLink link is lost while armed, the ``descend`` failsafe (config/gnc.yaml
``control.failsafe``) replaces guidance's reference by a straight vertical descent on the last
estimate: hold the estimated horizontal position and yaw at the onset, lower the vertical reference at
``failsafe_descent_m_s`` from the estimated altitude down to the ground (z = 0 in L, the landing
plane of section 2), and idle the motors once the estimate is within the touchdown height of the
ground. The reference is a ramp ``z_r(t) = max(z_0 - v t, 0)``, ``ż_r = -v`` while above ground;
higher derivatives are zero, so the vertical law (eq. 27) sees a constant-velocity reference and the
horizontal law a hold (the HOLD phase of eq. 18-22). ``cut`` needs no reference (rotors zeroed).

:class:`FailsafeMode` is the one encoding of the mode: its values are the ``borea_msgs/Failsafe``
``MODE_*`` constants (the wire), its lower-case names the config value (config/gnc.yaml
``control.failsafe``, the one key) and the status text.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from borea_sim.signals import NS_PER_S, PHASE_HOLD, PHASE_IDLE, PHASE_MANOEUVRE, GuidanceState, NavEstimate

__all__ = ["DescentOnset", "FailsafeDescent", "FailsafeMode", "descent_reference"]


class FailsafeMode(enum.IntEnum):
    """What the GNC does when the link to the board is lost while armed (docs/mavlink.md "Failsafe").

    Values = ``borea_msgs/msg/Failsafe`` ``MODE_NONE/MODE_CUT/MODE_DESCEND``; ``label`` = the config
    and status spelling (``none``, ``cut``, ``descend``).
    """

    NONE = 0
    CUT = 1
    DESCEND = 2

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def parse(cls, text: str) -> FailsafeMode:
        """``"descend"`` → ``DESCEND``; raises a one-line ``ValueError`` for anything else."""
        try:
            return cls[str(text).upper()]
        except KeyError:
            raise ValueError(f"failsafe mode must be one of {[m.label for m in cls]}, got {text!r}") from None

    @classmethod
    def from_wire(cls, code: int) -> FailsafeMode:
        """A ``borea_msgs/Failsafe.mode`` byte; an unknown code is read as DESCEND (the safe side)."""
        try:
            return cls(int(code))
        except ValueError:
            return cls.DESCEND

_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class DescentOnset:
    """Where and when the descent started: the last estimate at the failsafe onset (L, m, rad)."""

    stamp_ns: int
    position_m: tuple[float, float, float]
    yaw_rad: float


def descent_reference(onset: DescentOnset, stamp_ns: int, descent_m_s: float, touched_down: bool
                      ) -> GuidanceState:
    """Reference at ``stamp_ns`` for a vertical descent from ``onset`` at ``descent_m_s``.

    Parameters
    ----------
    onset : DescentOnset
        Last estimate at the failsafe onset (horizontal hold point, start altitude, yaw).
    stamp_ns : int
        Time of the reference (same clock as ``onset.stamp_ns``).
    descent_m_s : float
        Descent speed, > 0 (config/gnc.yaml ``control.failsafe_descent_m_s``).
    touched_down : bool
        Ground reached: the reference becomes PHASE_IDLE (motors idle, :meth:`Controller.update`).

    Raises
    ------
    ValueError
        ``descent_m_s`` not a positive finite number.
    """
    if not (math.isfinite(descent_m_s) and descent_m_s > 0.0):
        raise ValueError(f"failsafe descent speed must be > 0 m/s, got {descent_m_s!r}")
    x0, y0, z0 = onset.position_m
    t = max(0.0, (stamp_ns - onset.stamp_ns) / NS_PER_S)
    z = max(z0 - descent_m_s * t, 0.0)
    descending = z > 0.0 and not touched_down
    phase_v = PHASE_IDLE if touched_down else (PHASE_MANOEUVRE if descending else PHASE_HOLD)
    phase_h = PHASE_IDLE if touched_down else PHASE_HOLD
    vz = -descent_m_s if descending else 0.0
    return GuidanceState(stamp_ns, (x0, y0, z), (0.0, 0.0, vz), _ZERO3, _ZERO3, _ZERO3, onset.yaw_rad,
                         (x0, y0, 0.0), phase_h, phase_v, t)


class FailsafeDescent:
    """Stateful shell of :func:`descent_reference` for the control node (one per failsafe episode).

    Parameters
    ----------
    descent_m_s : float
        Descent speed (config/gnc.yaml ``control.failsafe_descent_m_s``).
    touchdown_m : float
        Estimated altitude at or below which the vehicle counts as landed once the ramp reached the
        ground (config/gnc.yaml ``guidance.landing_altitude_m``, the guidance's landing criterion).
    """

    def __init__(self, descent_m_s: float, touchdown_m: float) -> None:
        if not (math.isfinite(touchdown_m) and touchdown_m >= 0.0):
            raise ValueError(f"touchdown height must be >= 0 m, got {touchdown_m!r}")
        self.descent_m_s = descent_m_s
        self.touchdown_m = touchdown_m
        self.onset: DescentOnset | None = None
        self.touched_down = False

    @property
    def active(self) -> bool:
        return self.onset is not None

    def reset(self) -> None:
        """Failsafe cleared: the next :meth:`reference` starts a new episode."""
        self.onset = None
        self.touched_down = False

    def reference(self, nav: NavEstimate) -> GuidanceState:
        """The descent reference for this control tick (the first call fixes the onset on ``nav``)."""
        if self.onset is None:
            self.onset = DescentOnset(nav.stamp_ns, nav.position_m, nav.yaw_rad)
        ref = descent_reference(self.onset, nav.stamp_ns, self.descent_m_s, self.touched_down)
        if not self.touched_down and ref.position_m[2] <= 0.0 and nav.position_m[2] <= self.touchdown_m:
            self.touched_down = True
            ref = descent_reference(self.onset, nav.stamp_ns, self.descent_m_s, True)
        return ref
