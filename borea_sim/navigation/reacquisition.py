"""Re-acquisition after a measurement gap: never take control back on a stale estimate.

When the downlink (the vehicle's measurements) was silent for longer than ``gap_limit_s``, the
navigation estimate has run open loop through the gap and is wrong (the predictors (23)-(26)
integrated commands the vehicle did not fly, and no GNSS corrected them). A flight stack then does
what it does at power-up: it restarts navigation from the new measurements
(:meth:`borea_sim.navigation.fusion.Navigation.restart`, :mod:`.initialisation`) and keeps its hands
off the vehicle -- the board keeps flying its own fallback (docs/mavlink.md section 1b) -- until the
estimate is valid again and has stayed valid for ``settle_s`` (the predictors' transient from the
restart). Guidance then starts from the current estimate (:attr:`GateStep.resumed`), not from a
reference planned before the gap.

:class:`ReacquisitionGate` is pure state (no clock, no middleware): one :meth:`~ReacquisitionGate.step`
per measurement (:meth:`~ReacquisitionGate.measured`: True = restart navigation now) and one
:meth:`~ReacquisitionGate.step` per control tick with the estimate's validity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from borea_sim.signals import NS_PER_S

__all__ = ["GateStep", "ReacquisitionGate"]

TRACKING = "tracking"
REACQUIRING = "reacquiring"


@dataclass(frozen=True)
class GateStep:
    """What the gate decided for one control tick."""

    withhold: bool    # do not command the vehicle this tick (the board keeps its fallback)
    resumed: bool     # first tick commanded again: guidance must start from the current estimate
    message: str      # status text ("" while tracking)


class ReacquisitionGate:
    """Restart-and-settle gate (see the module docstring).

    Parameters
    ----------
    gap_limit_s : float
        A measurement gap longer than this restarts navigation (> 0).
    settle_s : float
        The restarted estimate must stay valid this long before commands resume (>= 0).
    """

    def __init__(self, gap_limit_s: float, settle_s: float) -> None:
        if not (math.isfinite(gap_limit_s) and gap_limit_s > 0.0):
            raise ValueError(f"re-acquisition gap limit must be > 0 s, got {gap_limit_s!r}")
        if not (math.isfinite(settle_s) and settle_s >= 0.0):
            raise ValueError(f"re-acquisition settle time must be >= 0 s, got {settle_s!r}")
        self.gap_limit_ns = round(gap_limit_s * NS_PER_S)
        self.settle_ns = round(settle_s * NS_PER_S)
        self.state = TRACKING
        self._last_meas_ns: int | None = None
        self._valid_since: int | None = None
        self._gap_s = 0.0
        self.counters = {"restarts": 0, "resumes": 0, "ticks_withheld": 0}

    @property
    def reacquiring(self) -> bool:
        return self.state == REACQUIRING

    def measured(self, measurement_ns: int) -> bool:
        """A measurement stamped ``measurement_ns`` arrived; True: it ends a gap longer than the limit,
        restart navigation before the next estimate (:meth:`Navigation.restart`)."""
        last = self._last_meas_ns
        if last is not None and measurement_ns <= last:
            return False
        self._last_meas_ns = measurement_ns
        if last is None or measurement_ns - last <= self.gap_limit_ns:
            return False
        self._gap_s = (measurement_ns - last) / NS_PER_S
        self.state = REACQUIRING
        self._valid_since = None
        self.counters["restarts"] += 1
        return True

    def step(self, stamp_ns: int, valid: bool) -> GateStep:
        """One control tick at ``stamp_ns``, after the estimate of the tick: ``valid`` is its
        ``NavEstimate.valid``."""
        resumed = False
        if self.state == REACQUIRING:
            if not valid:
                self._valid_since = None
            elif self._valid_since is None:
                self._valid_since = stamp_ns
            if self._valid_since is not None and stamp_ns - self._valid_since >= self.settle_ns:
                self.state = TRACKING
                resumed = True
                self.counters["resumes"] += 1
        withhold = self.state == REACQUIRING
        self.counters["ticks_withheld"] += withhold
        msg = ""
        if withhold:
            settled = 0.0 if self._valid_since is None else (stamp_ns - self._valid_since) / NS_PER_S
            msg = (f"re-acquiring after link loss ({self._gap_s:.1f} s without measurements): navigation "
                   f"restarted, {'valid' if valid else 'not valid yet'}, settled {settled:.1f}/"
                   f"{self.settle_ns / NS_PER_S:g} s; the board flies its fallback")
        return GateStep(withhold, resumed, msg)
