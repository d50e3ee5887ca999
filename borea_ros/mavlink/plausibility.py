"""Plausibility of decoded vehicle samples: reject what no sensor of the vehicle can report.

A frame can pass CRC, signing and the source checks and still carry nonsense (a fuzzer, a buggy board,
a spoofer on an unsigned link): an acceleration of 1e30 m/s² or a latitude of 91° must never reach the
estimator. The limits are the sensors' full-scale ranges, in ``config/mavlink.yaml`` ``plausibility``
with their sources. Pure: :func:`implausible` returns the reason (one line) or ``None``.
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample

from .config import PlausibilityLimits
from .samples import BatteryStateSample, EscSample

__all__ = ["implausible"]

GAUSS_TO_TESLA = 1e-4
LAT_MAX_DEG = 90.0
LON_MAX_DEG = 180.0


def _over(values: np.ndarray, limit: float) -> bool:
    return bool(np.max(np.abs(values)) > limit)


def implausible(sample: object, lim: PlausibilityLimits) -> str | None:
    """Why ``sample`` cannot be a real measurement, or None if it can."""
    if isinstance(sample, ImuSample):
        if _over(sample.accel_B, lim.accel_max_m_s2):
            return f"IMU acceleration {np.abs(sample.accel_B).max():.3g} m/s^2 beyond ±{lim.accel_max_m_s2:g}"
        if _over(sample.gyro_B, lim.gyro_max_rad_s):
            return f"IMU rate {np.abs(sample.gyro_B).max():.3g} rad/s beyond ±{lim.gyro_max_rad_s:g}"
    elif isinstance(sample, MagSample):
        if _over(sample.field_B, lim.mag_max_gauss * GAUSS_TO_TESLA):
            return f"magnetic field {np.abs(sample.field_B).max():.3g} T beyond ±{lim.mag_max_gauss:g} gauss"
    elif isinstance(sample, GpsSample):
        if not abs(sample.latitude_deg) <= LAT_MAX_DEG or not abs(sample.longitude_deg) <= LON_MAX_DEG:
            return f"GNSS position ({sample.latitude_deg:.7g}, {sample.longitude_deg:.7g}) deg off the globe"
        if not lim.altitude_min_m <= sample.altitude_m <= lim.altitude_max_m:
            return (f"GNSS altitude {sample.altitude_m:.6g} m outside "
                    f"[{lim.altitude_min_m:g}, {lim.altitude_max_m:g}] m")
        for name, v in (("h", sample.h_std_m), ("v", sample.v_std_m)):
            if not (math.isnan(v) or v >= 0.0):
                return f"GNSS {name} accuracy {v:g} m negative"
    elif isinstance(sample, GpsVelocitySample):
        speed = math.hypot(*sample.velocity_L_m_s)
        if not speed <= lim.gnss_speed_max_m_s:
            return f"GNSS velocity {speed:.4g} m/s beyond {lim.gnss_speed_max_m_s:g} m/s"
        if not (sample.h_std_m_s >= 0.0 and sample.v_std_m_s >= 0.0):
            return "GNSS velocity accuracy negative or NaN"
    elif isinstance(sample, BatteryStateSample):
        if not (math.isnan(sample.voltage_V) or 0.0 <= sample.voltage_V <= lim.battery_voltage_max_V):
            return f"battery voltage {sample.voltage_V:.4g} V outside [0, {lim.battery_voltage_max_V:g}] V"
    elif isinstance(sample, RangeSample):
        if sample.min_range_m > sample.max_range_m:
            return f"range sensor min {sample.min_range_m:g} m above max {sample.max_range_m:g} m"
    elif isinstance(sample, EscSample) and not np.all(np.isfinite(sample.rpm)):
        return "ESC rpm not finite"
    return None
