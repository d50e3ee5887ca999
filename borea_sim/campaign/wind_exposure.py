"""Is a drawn run inside the wind envelope the GNC claims? (docs/gnc.md §8, docs/campaign.md)

The dispersions draw winds up to a strong breeze and turbulence up to 'moderate', on purpose beyond what
the GNC holds, so the report gives success inside and outside the envelope separately. The checkpoint
envelope of docs/gnc.md §8 is station keeping at the tilt demand limit (the usable tilt), ``W_h``
(W1–W2 solved exactly for the nominal vehicle, :func:`borea_sim.design.wind_envelope.hover_wind_limit`),
against the worst wind the run meets:

    W_worst = |w̄_h| + 3 σ_u + Σ |A_gust,h|

(mean horizontal wind, three standard deviations of the MIL-F-8785C longitudinal turbulence at the
turbulence model's altitude — excursions of 2–3 σ last tens of seconds — and every discrete gust's
horizontal peak, conservatively in line with the mean). A run is *inside* when ``W_worst ≤ W_h``.
"""

from __future__ import annotations

import math
import pickle
from typing import Any

from borea_sim.design.wind_envelope import hover_wind_limit
from borea_sim.plant.wind import EnvironmentParams, turbulence_sigma_tau

__all__ = ["ENVELOPE_SIGMAS", "envelope_wind_limit", "worst_wind"]

#: turbulence standard deviations the envelope must hold (docs/gnc.md §8: W_h − 3 σ_u, every seed)
ENVELOPE_SIGMAS = 3.0


def worst_wind(environment: EnvironmentParams) -> float:
    """``W_worst`` (m/s) of the plant's environment (0 in still air)."""
    wind = environment.wind
    if not wind.enabled:
        return 0.0
    w = math.hypot(wind.mean_L_m_s[0], wind.mean_L_m_s[1])
    if wind.turbulence.enabled:
        sigma, _ = turbulence_sigma_tau(wind.turbulence)
        w += ENVELOPE_SIGMAS * float(sigma[0])
    for g in wind.gusts:
        w += math.hypot(g.amplitude_L_m_s[0], g.amplitude_L_m_s[1])
    return w


_LIMITS: dict[bytes, float] = {}


def envelope_wind_limit(cfg: Any) -> float:
    """``W_h`` (m/s): the steady wind the nominal vehicle holds in hover at ``control.max_tilt_deg``, the
    tilt demand limit (the usable tilt; the safety limit ``control.safety_tilt_deg`` is above it by the
    margin for overshoot and tilt-estimate error, docs/gnc.md §8).

    Memoised per process on the exact inputs (pickled): every row of a campaign asks for the same
    nominal vehicle, and the bisection costs ~10 ms.
    """
    args = (math.radians(cfg.gnc.control.max_tilt_deg), cfg.vehicle, cfg.environment.gravity_m_s2,
            cfg.environment.air_density_kg_m3)
    try:
        key = pickle.dumps(args)
    except (pickle.PicklingError, TypeError, AttributeError):
        return hover_wind_limit(*args)
    if key not in _LIMITS:
        _LIMITS[key] = hover_wind_limit(*args)
    return _LIMITS[key]
