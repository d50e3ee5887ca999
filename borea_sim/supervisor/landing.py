"""The landing descent: a vertical reference that descends at a scheduled speed until touchdown is detected.

Whatever the altitude estimate says, the descent reference never stops at an estimated ground: it keeps
descending at ``land_speed_m_s`` until the land detector (:mod:`.land_detector`) sees the touchdown, so the
vehicle meets the ground at the descent speed even when the estimate runs metres off (the gnss grade's
height estimate can be 2–6 m wrong near the ground in wind). Above ``slow_altitude_m`` (estimated) it
descends at ``descent_speed_m_s`` (PX4's ``MPC_Z_V_AUTO_DN`` above ``MPC_LAND_ALT2``, ``MPC_LAND_SPEED``
below). The commanded speed is reached at the vertical guidance's acceleration bound, so the reference
of the vertical law (eq. 27) stays continuous in position and velocity: ``z̈_r = ±a_max`` while the speed
slews, 0 after, ``ż_r = −v``, ``z_r = ∫ ż_r`` — the constant-velocity reference of the paper's descent
phase (eq. 18 with the speed bound active).

Backstop: the reference stops at ``floor_m`` below the home plane (``supervisor.overrun_m``). If the
detector has not seen the touchdown by then (ultrasound lost and an estimate that follows the embedded
model instead of the measurements), the held reference lets the estimate's recovery towards the
measurements show as "not following", which the detector's no-motion test then sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LandingDescent"]


@dataclass
class LandingDescent:
    """Vertical descent state (``z_r``, ``ż_r``) from the onset reference; :meth:`step` once per tick."""

    z_m: float
    vz_m_s: float
    descent_speed_m_s: float
    land_speed_m_s: float
    slow_altitude_m: float
    max_accel_m_s2: float
    dt_s: float
    floor_m: float = -math.inf
    az_m_s2: float = 0.0

    def speed_for(self, altitude_estimate_m: float) -> float:
        """The commanded descent speed (> 0) at the estimated altitude."""
        return self.descent_speed_m_s if altitude_estimate_m > self.slow_altitude_m else self.land_speed_m_s

    @property
    def at_floor(self) -> bool:
        """The reference reached ``floor_m`` and stays there."""
        return self.z_m <= self.floor_m

    def step(self, altitude_estimate_m: float) -> tuple[float, float, float]:
        """Advance one tick; ``(z_r, ż_r, z̈_r)`` of this tick. At ``floor_m`` the reference stops (a hold):
        a touchdown the detector missed then shows as an estimate that no longer follows it."""
        if self.at_floor:
            self.z_m, self.vz_m_s, self.az_m_s2 = self.floor_m, 0.0, 0.0
            return self.z_m, 0.0, 0.0
        target = -self.speed_for(altitude_estimate_m)
        dv = target - self.vz_m_s
        a = self.max_accel_m_s2 * self.dt_s
        dv = max(-a, min(a, dv))
        v0 = self.vz_m_s
        self.vz_m_s = v0 + dv
        self.az_m_s2 = dv / self.dt_s
        self.z_m += 0.5 * (v0 + self.vz_m_s) * self.dt_s
        return self.z_m, self.vz_m_s, self.az_m_s2
