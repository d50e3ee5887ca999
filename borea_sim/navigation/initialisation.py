"""Initial navigation state from the first measurements (no prior knowledge of the start).

The predictors (24)–(26) need an initial state. Starting them at the origin O is prior knowledge that
is wrong for any other start (and a campaign disperses the start), so navigation initialises from the
first measurements instead, with the vehicle at rest on the ground (the GNC holds the rotors idle until
then, :attr:`borea_sim.signals.NavEstimate.valid`):

* attitude by TRIAD (Shuster & Oh 1981): "up" from the accelerometer (at rest it measures −g, i.e. the
  specific force points up), heading from the magnetometer's horizontal field and the site's
  declination;
* horizontal position from the first GNSS fix (converted to L about the home);
* height by inverse-variance fusion of the GNSS height and the ultrasound heights of the same instant,
  where a below-minimum-range return (REP-117 ``−inf``) is information too: the sensor is closer than
  ``min_range`` to the ground (:func:`below_minimum_height`).

These are pure functions: the navigation unit calls them when it starts, and a bridge that hands the
vehicle back after an outage can call :func:`initial_state_from_measurements` to restart the
predictors (``Navigation.restart``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from borea_sim.maths.frames import matrix_to_quat

__all__ = ["InitialState", "below_minimum_height", "fuse_heights", "initial_attitude",
           "initial_state_from_measurements", "mag_reference_heading"]


@dataclass(frozen=True)
class InitialState:
    """Navigation state at rest: position in L (m), attitude ``quat_LB`` (w, x, y, z), yaw (rad, eq. 1)."""

    position_L_m: tuple[float, float, float]
    quat_LB: tuple[float, float, float, float]
    yaw_rad: float


def mag_reference_heading(mag_declination_rad: float) -> float:
    """ENU heading of the horizontal Earth field (north rotated east by the declination)."""
    return math.atan2(math.cos(mag_declination_rad), math.sin(mag_declination_rad))


def initial_attitude(accel_B: Sequence[float], mag_B: Sequence[float] | None,
                     mag_ref_heading_rad: float) -> tuple[float, float, float, float]:
    """Attitude at rest by TRIAD: "up" from the accelerometer, heading from the magnetometer.

    Without a magnetometer sample the body x axis is taken to point along L's x (east).
    """
    up_B = np.asarray(accel_B, dtype=float)
    up_B = up_B / np.linalg.norm(up_B)
    if mag_B is not None:
        ref_B = np.asarray(mag_B, dtype=float)
        ref_L = np.array([math.cos(mag_ref_heading_rad), math.sin(mag_ref_heading_rad), 0.0])
    else:
        ref_B = np.array([1.0, 0.0, 0.0])
        ref_L = np.array([1.0, 0.0, 0.0])
    h_B = ref_B - up_B * float(up_B @ ref_B)
    h_B = h_B / np.linalg.norm(h_B)
    M_B = np.column_stack([up_B, h_B, np.cross(up_B, h_B)])
    up_L = np.array([0.0, 0.0, 1.0])
    M_L = np.column_stack([up_L, ref_L, np.cross(up_L, ref_L)])
    w, x, y, z = (float(v) for v in matrix_to_quat(M_L @ M_B.T))
    return w, x, y, z


def below_minimum_height(min_range_m: float) -> tuple[float, float]:
    """(height, variance) a below-minimum ultrasound return stands for.

    The return says only ``0 ≤ h < min_range``; the vehicle that reads it rests on the ground (or is
    about to touch down), so the height is taken as 0 with the mean-square error of that choice for
    ``h`` uniform on ``[0, min_range)``: ``E[h²] = min_range² / 3`` (σ = 0.115 m for the 0.2 m
    MB1242). Against a standalone GNSS height (σ ≈ 4 m) it dominates the fusion; against RTK
    (σ ≈ 2 cm) it hardly counts.
    """
    return 0.0, min_range_m * min_range_m / 3.0


def fuse_heights(heights: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """Inverse-variance fusion of ``(height, variance)`` pairs → (height, variance)."""
    w = sum(1.0 / v for _, v in heights)
    return sum(h / v for h, v in heights) / w, 1.0 / w


def _yaw(q: tuple[float, float, float, float]) -> float:
    w, x, y, z = q
    return math.atan2(-(2 * (x * y - w * z)), 1 - 2 * (y * y + z * z))


def initial_state_from_measurements(accel_B: Sequence[float], mag_B: Sequence[float] | None,
                                    gnss_L_m: Sequence[float], gnss_var_z_m2: float,
                                    heights: Sequence[tuple[float, float]], mag_declination_rad: float,
                                    ) -> InitialState:
    """The navigation state at rest from one set of first measurements.

    ``accel_B``: mean specific force at rest (m/s²); ``mag_B``: a magnetometer sample (any unit) or
    None; ``gnss_L_m``: the GNSS fix in L (m) with its vertical variance ``gnss_var_z_m2``;
    ``heights``: ``(height, variance)`` from the ultrasound at the same instant (valid returns after the
    beam-geometry correction, and :func:`below_minimum_height` for a below-minimum return).
    """
    q = initial_attitude(accel_B, mag_B, mag_reference_heading(mag_declination_rad))
    z, _ = fuse_heights([(float(gnss_L_m[2]), gnss_var_z_m2), *heights])
    return InitialState((float(gnss_L_m[0]), float(gnss_L_m[1]), z), q, _yaw(q))
