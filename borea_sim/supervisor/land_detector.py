"""Land detector: touchdown is *detected* from what the vehicle does, never read off an estimated altitude.

Modelled on PX4's multicopter land detector (``MulticopterLandDetector``): during a commanded descent,
the vehicle is on the ground when, for a dwell time, all of these hold:

* **ground contact** — the descent reference keeps going down but the vehicle does not follow: the
  estimate stays ``contact_error_m`` above the reference, with the vertical speed estimate below
  ``max_vertical_speed_m_s`` and the horizontal speed below ``max_horizontal_speed_m_s`` (PX4
  ``LNDMC_Z_VEL_MAX`` / ``LNDMC_XY_VEL_MAX``; its "hit ground" test is the same reference-vs-motion one);
* **low thrust** — the commanded thrust acceleration ``a`` of (12)/(17) is below ``low_thrust_ratio · g``:
  the ground, not the rotors, carries the weight (PX4 ``LNDMC_LOW_T_THR`` over the hover thrust);
* **no free fall** — the same low-thrust condition with the vertical speed bounded excludes it: a
  falling vehicle has low thrust but a growing descent speed.

or, independently of the estimate, **the ultrasound reads the ground**: its latest echo (fresh, not a
dropout) is at or below ``ground_range_m`` (REP-117 ``−inf``: closer than the transducer's minimum). The
estimate-based test alone is not enough here: when navigation's vertical channel follows the embedded
model rather than the measurements (the gnss grade's slowed predictors, eqs. 24/26), the estimate keeps
"descending" with the reference after the vehicle stopped on the ground, thrust stays near hover, and the
test never fires (measured: gnss grade, 7 m/s, seed 1: estimate −2.3 m, 7 s after touchdown).

One of the two must hold for ``dwell_s`` (PX4 ``LNDMC_TRIG_TIME``); any tick without restarts the
dwell. Pure state, no clock: one :meth:`LandDetector.step` per control tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from borea_sim.config import spec

__all__ = ["LandDetector", "LandDetectorParams"]


@dataclass(frozen=True)
class LandDetectorParams:
    """``config/gnc.yaml`` ``supervisor.land_detector`` (sources there)."""

    max_vertical_speed_m_s: float = spec(gt=0.0)
    max_horizontal_speed_m_s: float = spec(gt=0.0)
    low_thrust_ratio: float = spec(gt=0.0, lt=1.0)
    contact_error_m: float = spec(ge=0.0)
    ground_range_m: float = spec(ge=0.0)
    range_fresh_s: float = spec(gt=0.0)
    dwell_s: float = spec(gt=0.0)
    #: outside a landing: the ultrasound reading the ground while the estimate is this far above the
    #: arming point is ground contact (the vehicle never lifted, or sank back), not flight
    stranded_height_m: float = spec(gt=0.0, default=1.0)


class LandDetector:
    """Ground contact + low thrust held for the dwell (module docstring)."""

    def __init__(self, params: LandDetectorParams, gravity_m_s2: float, control_dt_s: float) -> None:
        self.params = params
        self.low_thrust_m_s2 = params.low_thrust_ratio * gravity_m_s2
        self.dt = control_dt_s
        self.held_s = 0.0
        self.landed = False

    def reset(self) -> None:
        self.held_s = 0.0
        self.landed = False

    def conditions(self, vz: float, v_h: float, height_above_ref_m: float, thrust_m_s2: float
                   ) -> tuple[bool, bool]:
        """(ground contact, low thrust) for one tick."""
        p = self.params
        contact = (abs(vz) <= p.max_vertical_speed_m_s and v_h <= p.max_horizontal_speed_m_s
                   and height_above_ref_m >= p.contact_error_m)
        return contact, thrust_m_s2 <= self.low_thrust_m_s2

    def ultrasound_ground(self, range_m: float | None) -> bool:
        """The latest fresh echo (None: none) reads the ground."""
        return range_m is not None and range_m <= self.params.ground_range_m

    def step(self, vz: float, v_h: float, height_above_ref_m: float, thrust_m_s2: float,
             range_m: float | None = None) -> bool:
        """One tick of the descent: estimated vertical and horizontal speed (m/s), estimate minus descent
        reference altitude (m), commanded thrust acceleration of the last tick (m/s²), the latest fresh
        ultrasound echo (m, ``−inf`` below its minimum; None: none). True once landed."""
        if self.landed:
            return True
        values = (vz, v_h, height_above_ref_m, thrust_m_s2)
        estimated = all(math.isfinite(v) for v in values) and all(self.conditions(*values))
        self.held_s = self.held_s + self.dt if estimated or self.ultrasound_ground(range_m) else 0.0
        self.landed = self.held_s >= self.params.dwell_s - 1e-9
        return self.landed
