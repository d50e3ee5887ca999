"""Down-looking ultrasound altimeter over flat ground ``z = 0`` (REP-117 range conventions).

Geometry: the transducer looks along ``−b3`` (mounted at the centre of mass, an assumption) with
a detection cone of half-angle ``α``. With the body tilt ``ϑ`` (angle between ``−b3`` and the
vertical ``−l3``, ``cos ϑ = R_LB[2, 2]``) and height ``z`` of the sensor above the ground, the
first echo comes from the nearest ground point inside the cone:

* ``ϑ ≤ α``: the vertical ray is inside the cone, ``r = z``;
* ``ϑ > α``: the nearest ray is the cone edge at ``ϑ − α`` from the vertical, ``r = z / cos(ϑ − α)``;
* ``ϑ − α ≥ 90°`` or no echo (dropout): nothing detected, ``+inf``.

The measured value adds white noise, is quantised to the sensor resolution, then
``r < min_range`` → ``−inf`` and ``r > max_range`` → ``+inf`` (REP-117), and finally cast to
float32 because sensor_msgs/Range carries float32.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_sim.config import spec
from borea_sim.signals import RangeSample, Truth

__all__ = ["Ultrasound", "UltrasoundParams", "slant_range", "tilt_angle"]

#: Readings pre-generated per block.
BLOCK_READINGS = 1024


@dataclass(frozen=True)
class UltrasoundParams:
    """Ultrasound parameters, SI units; see ``config/sensors.yaml`` (section ``ultrasound``)."""

    part: str
    rate_hz: float = spec(gt=0.0)
    min_range_m: float = spec(ge=0.0)
    max_range_m: float = spec(gt=0.0)
    resolution_m: float = spec(ge=0.0)
    beam_half_angle_rad: float = spec(ge=0.0, lt=math.pi / 2.0)
    noise_std_m: float = spec(ge=0.0)
    dropout_probability: float = spec(ge=0.0, le=1.0)

    def __post_init__(self) -> None:
        if not self.min_range_m < self.max_range_m:
            raise ValueError(f"min_range_m {self.min_range_m} must be < max_range_m {self.max_range_m}")

    @property
    def field_of_view_rad(self) -> float:
        """Full cone angle ``2α`` (sensor_msgs/Range ``field_of_view``)."""
        return 2.0 * self.beam_half_angle_rad

    @property
    def variance_m2(self) -> float:
        """Variance of a valid reading: white noise plus quantisation ``q²/12``."""
        return self.noise_std_m**2 + self.resolution_m**2 / 12.0


def tilt_angle(quat_LB: np.ndarray) -> float:
    """Angle (rad) between ``−b3`` and ``−l3``: ``acos(R_LB[2,2])``, ``R[2,2] = 1 − 2(x² + y²)``."""
    _, x, y, _ = quat_LB
    n2 = float(quat_LB[0] ** 2 + x * x + y * y + quat_LB[3] ** 2)
    c = 1.0 - 2.0 * float(x * x + y * y) / n2
    return math.acos(min(1.0, max(-1.0, c)))


def slant_range(height_m: float, tilt_rad: float, half_angle_rad: float) -> float:
    """Distance to flat ground along the nearest ray inside the cone (module docstring).

    Returns ``0`` for a sensor at or below the ground and ``+inf`` when the cone misses it.
    """
    if height_m <= 0.0:
        return 0.0
    off = tilt_rad - half_angle_rad
    if off <= 0.0:
        return height_m
    if off >= math.pi / 2.0:
        return math.inf
    return height_m / math.cos(off)


class Ultrasound:
    """Ultrasound altimeter of :class:`UltrasoundParams`.

    Parameters
    ----------
    params : UltrasoundParams
    rng : numpy.random.Generator
        This sensor's own stream; per block it draws normals (noise) then uniforms (dropouts).
    ideal : bool
        Exact geometric range (still ±inf out of range, still float32); variance stays nominal.
    """

    def __init__(self, params: UltrasoundParams, rng: np.random.Generator, ideal: bool = False) -> None:
        self.params = params
        self.ideal = ideal
        self._rng = rng
        self._noise = np.empty(0)
        self._drop = np.empty(0, dtype=bool)
        self._k = 0
        p = params
        # float32 like every field of sensor_msgs/Range, so a sample survives the message unchanged
        self._min = float(np.float32(p.min_range_m))
        self._max = float(np.float32(p.max_range_m))
        self._fov = float(np.float32(p.field_of_view_rad))
        self._var = float(np.float32(p.variance_m2))

    def _refill(self) -> None:
        p = self.params
        self._noise = (self._rng.standard_normal(BLOCK_READINGS) * p.noise_std_m).tolist()
        self._drop = (self._rng.random(BLOCK_READINGS) < p.dropout_probability).tolist()
        self._k = 0

    def measure(self, truth: Truth) -> RangeSample:
        """The range reading at ``truth.stamp_ns``."""
        p = self.params
        r = slant_range(float(truth.position_L[2]), tilt_angle(truth.quat_LB), p.beam_half_angle_rad)
        if not self.ideal:
            if self._k >= len(self._noise):
                self._refill()
            k = self._k
            self._k = k + 1
            if self._drop[k]:
                r = math.inf
            elif r != math.inf:
                r += self._noise[k]
                if p.resolution_m > 0.0:
                    r = round(r / p.resolution_m) * p.resolution_m
        if r < self._min:
            r = -math.inf
        elif r > self._max:
            r = math.inf
        return RangeSample(truth.stamp_ns, float(np.float32(r)), self._min, self._max, self._fov, self._var)
