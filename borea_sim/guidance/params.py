"""Parameters of the guidance (``config/gnc.yaml`` ``guidance``): limits of the vertical (18)–(19) and
horizontal (20)–(22) profiles, the geofence, and the wind-envelope monitor."""

from __future__ import annotations

from dataclasses import dataclass

from borea_sim.config import ConfigError, spec
from borea_sim.guidance.wind_monitor import WindEnvelopeParams

__all__ = ["GuidanceParams", "HorizontalGuidanceParams", "VerticalGuidanceParams"]


@dataclass(frozen=True)
class VerticalGuidanceParams:
    max_accel_m_s2: float = spec(gt=0.0)
    max_speed_m_s: float = spec(gt=0.0)


@dataclass(frozen=True)
class HorizontalGuidanceParams:
    #: the manoeuvre's own tilt budget (the reference acceleration alone, calm air)
    max_tilt_deg: float = spec(gt=0.0, lt=60.0)
    max_tilt_rate_deg_s: float = spec(gt=0.0)
    max_speed_m_s: float = spec(gt=0.0)
    min_manoeuvre_s: float = spec(gt=0.0)
    max_manoeuvre_s: float = spec(gt=0.0)
    retarget_threshold_m: float = spec(gt=0.0)
    #: tilt kept below control's demand limit for feedback and gusts: a manoeuvre's total tilt (reference,
    #: wind share, own-motion drag; docs/gnc.md §8 B1-B2) is planned within ``max_tilt - this``
    feedback_margin_deg: float = spec(ge=0.0, lt=60.0)


@dataclass(frozen=True)
class GuidanceParams:
    vertical: VerticalGuidanceParams
    horizontal: HorizontalGuidanceParams
    geofence_radius_m: float = spec(gt=0.0)
    min_altitude_m: float = spec(ge=0.0)
    max_altitude_m: float = spec(gt=0.0)
    landing_altitude_m: float = spec(ge=0.0)
    wind_envelope: WindEnvelopeParams | None = None   # None: no wind-envelope monitor

    def __post_init__(self) -> None:
        if self.max_altitude_m <= self.min_altitude_m:
            raise ConfigError("max_altitude_m must exceed min_altitude_m")
