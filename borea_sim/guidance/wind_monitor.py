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

One step of the monitor in flight is a numba kernel (:func:`envelope_step`) on its state vector.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import hypot
from borea_sim.config import spec
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.signals import ENVELOPE_EXCEEDED, ENVELOPE_OK, ENVELOPE_TILT_LIMITED, NavEstimate

__all__ = ["WindEnvelopeMonitor", "WindEnvelopeParams", "envelope_step"]

#: the monitor's constants (:class:`WindEnvelopeMonitor`): drag rate k, tilt authority g tan(max tilt),
#: low-pass gain, control period, the two ratio thresholds, hold time, drift threshold
W = Layout("WindEnvelopeConstants", k=1, authority=1, k_lp=1, T=1, limited=1, exceeded=1, hold=1, drift=1)
#: the monitor's state: low-passed ratio, status, time above the exceedance conditions
S = Layout("WindEnvelopeState", ratio=1, status=1, above=1)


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


@njit
def wind_acceleration_of(k: float, dx: float, dy: float, vx: float, vy: float) -> tuple[float, float]:
    """(W5): the horizontal acceleration the wind imposes at hover, from the disturbance ``(dx, dy)`` and
    velocity ``(vx, vy)`` estimates and the hover drag rate ``k`` (L axes, m/s²)."""
    return dx + k * vx, dy + k * vy


@njit
def envelope_step(p: Vec, state: Vec, tracking_error_m: float, dx: float, dy: float, vx: float, vy: float
                  ) -> int:
    """One in-flight step of :meth:`WindEnvelopeMonitor.update` on floats: the wind acceleration (W5)
    from the horizontal disturbance ``(dx, dy)`` and velocity ``(vx, vy)`` estimates, its utilisation of
    the tilt authority (W6) low-passed, the thresholds and the EXCEEDED hold time. Returns the status."""
    ax, ay = wind_acceleration_of(p[W.k], dx, dy, vx, vy)
    rho = hypot(ax, ay) / p[W.authority]
    state[S.ratio] += p[W.k_lp] * (rho - state[S.ratio])
    if state[S.status] == ENVELOPE_EXCEEDED:
        return ENVELOPE_EXCEEDED
    if state[S.ratio] >= p[W.exceeded] and tracking_error_m >= p[W.drift]:
        state[S.above] += p[W.T]
        if state[S.above] >= p[W.hold]:
            state[S.status] = ENVELOPE_EXCEEDED
            return ENVELOPE_EXCEEDED
    else:
        state[S.above] = 0.0
    status = ENVELOPE_TILT_LIMITED if state[S.ratio] >= p[W.limited] else ENVELOPE_OK
    state[S.status] = status
    return status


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
        p = np.zeros(W.size)
        p[W.k], p[W.authority], p[W.k_lp] = params.drag_rate_per_s, self.authority, self._k_lp
        p[W.T] = control_dt_s
        p[W.limited], p[W.exceeded] = params.limited_ratio, params.exceeded_ratio
        p[W.hold], p[W.drift] = params.hold_s, params.drift_m
        self._p = p
        self._state = np.zeros(S.size)

    @property
    def ratio(self) -> float:
        """Low-passed utilisation ``ρ̄`` of the tilt authority (W6)."""
        return float(self._state[S.ratio])

    @property
    def status(self) -> int:
        """The envelope status (``ENVELOPE_*``)."""
        return int(self._state[S.status])

    @property
    def _above_s(self) -> float:
        return float(self._state[S.above])

    @property
    def counting(self) -> bool:
        """The exceedance conditions hold (or held): the status may become EXCEEDED within ``hold_s``."""
        return self._above_s > 0.0 or self.status == ENVELOPE_EXCEEDED

    def reset(self) -> None:
        """Back to OK (after a landing)."""
        self._state[:] = 0.0

    def wind_acceleration(self, nav: NavEstimate) -> tuple[float, float]:
        """(W5): the horizontal acceleration the wind imposes at hover, L axes (m/s²)."""
        d, v = nav.accel_disturbance_m_s2, nav.velocity_m_s
        return wind_acceleration_of(self.params.drag_rate_per_s, d[0], d[1], v[0], v[1])  # type: ignore[no-any-return]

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
        d, v = nav.accel_disturbance_m_s2, nav.velocity_m_s
        return envelope_step(self._p, self._state, tracking_error_m, d[0], d[1], v[0], v[1])  # type: ignore[no-any-return]
