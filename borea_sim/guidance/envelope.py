"""Wind-envelope monitor: is the tilt limit enough to hold station in the estimated wind? (docs/gnc.md §8)

The horizontal disturbance estimate of navigation is the rotor + body drag at the air-relative velocity
``u = v − w``; with the linear rotor-drag model (W2) ``d̂ ≈ −k (v̂ − w)``, so the part due to the wind
alone — the acceleration that station keeping must balance, whatever the vehicle's own motion — is

    â_w = d̂_h + k v̂_h                                                                          (W5)

and the utilisation of the tilt authority is ``ρ = |â_w| / (g tan ϑ_max)`` (W6), ``ϑ_max`` the *demand*
limit ``control.max_tilt_deg`` — the usable tilt, below the safety limit ``control.safety_tilt_deg`` by the
margin for attitude overshoot and tilt-estimate error; passed in, not repeated in this block's config.
``ρ`` is low-passed (time constant ``filter_s``) and compared with two thresholds:

* ``ρ̄ ≥ limited_ratio`` → :data:`ENVELOPE_TILT_LIMITED` (the margin for manoeuvres and gusts is gone);
* ``ρ̄ ≥ exceeded_ratio`` *and* a horizontal tracking error above ``drift_m`` (the symptom: it is not
  holding) for ``hold_s`` → :data:`ENVELOPE_EXCEEDED`, latched: the vehicle cannot hold station;
  guidance then lands where it is, letting it drift (W7). The error condition keeps slow turbulence
  excursions that the margins still absorb from ending a flight.

``k`` is the nominal hover drag rate of ``config/vehicle.yaml`` (GNC's model, not the plant's draw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from borea_sim.config import spec
from borea_sim.signals import ENVELOPE_EXCEEDED, ENVELOPE_OK, ENVELOPE_TILT_LIMITED, NavEstimate

__all__ = ["WindEnvelopeMonitor", "WindEnvelopeParams"]


@dataclass(frozen=True)
class WindEnvelopeParams:
    """Thresholds of the monitor (``config/gnc.yaml``, ``guidance.wind_envelope``)."""

    enabled: bool
    drag_rate_per_s: float = spec(ge=0.0, le=5.0)
    limited_ratio: float = spec(gt=0.0, le=2.0)
    exceeded_ratio: float = spec(gt=0.0, le=2.0)
    hold_s: float = spec(ge=0.0)
    filter_s: float = spec(gt=0.0)
    drift_m: float = spec(ge=0.0, default=3.0)


class WindEnvelopeMonitor:
    """Status of the wind envelope from the navigation estimate; :meth:`update` once per control step.

    ``max_tilt_deg``: the tilt control may demand (``control.max_tilt_deg``), whose authority
    ``g tan ϑ_max`` the wind uses up.
    """

    def __init__(self, params: WindEnvelopeParams, gravity_m_s2: float, control_dt_s: float,
                 max_tilt_deg: float) -> None:
        self.params = params
        self.authority = gravity_m_s2 * math.tan(math.radians(max_tilt_deg))
        self._k_lp = min(1.0, control_dt_s / params.filter_s)
        self.dt = control_dt_s
        self.ratio = 0.0
        self.status = ENVELOPE_OK
        self._above_s = 0.0

    @property
    def counting(self) -> bool:
        """The exceedance conditions hold (or held): the status may become EXCEEDED within ``hold_s``."""
        return self._above_s > 0.0 or self.status == ENVELOPE_EXCEEDED

    def reset(self) -> None:
        """Back to OK (after a landing)."""
        self.ratio = 0.0
        self.status = ENVELOPE_OK
        self._above_s = 0.0

    def wind_acceleration(self, nav: NavEstimate) -> tuple[float, float]:
        """(W5): the horizontal acceleration the wind imposes at hover, L axes (m/s²)."""
        k = self.params.drag_rate_per_s
        d, v = nav.accel_disturbance_m_s2, nav.velocity_m_s
        return d[0] + k * v[0], d[1] + k * v[1]

    def update(self, nav: NavEstimate, flying: bool, tracking_error_m: float = math.inf) -> int:
        """Status after the estimate ``nav``; on the ground (``flying`` False) the monitor rests.

        ``tracking_error_m``: horizontal distance between the reference and the estimate.
        """
        p = self.params
        if not p.enabled or not nav.valid:
            return self.status
        if not flying:
            self.reset()
            return self.status
        ax, ay = self.wind_acceleration(nav)
        rho = math.hypot(ax, ay) / self.authority
        self.ratio += self._k_lp * (rho - self.ratio)
        if self.status == ENVELOPE_EXCEEDED:
            return self.status
        if self.ratio >= p.exceeded_ratio and tracking_error_m >= p.drift_m:
            self._above_s += self.dt
            if self._above_s >= p.hold_s:
                self.status = ENVELOPE_EXCEEDED
                return self.status
        else:
            self._above_s = 0.0
        self.status = ENVELOPE_TILT_LIMITED if self.ratio >= p.limited_ratio else ENVELOPE_OK
        return self.status
