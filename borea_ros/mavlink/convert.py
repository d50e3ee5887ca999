"""Pure conversions between MAVLink messages and the Borea signal dataclasses, both directions.

Decoders take the message and the already time-synchronised ``stamp_ns`` (see :mod:`.timesync`; the
vehicle time of a message is :func:`vehicle_time_ns`) and return a sample, ``None`` when the message
carries nothing for us (e.g. a range sensor that does not look down), or raise ``ValueError`` (one
line) for content we must not fly on (non-finite values). Encoders are what the vehicle emulator sends.
Frames are converted only through :mod:`.frames_ned` (MAVLink NED/FRD ↔ Borea ENU/FLU).

Units on the wire → ours: accel m/s² (FRD → FLU), gyro rad/s (FRD → FLU), mag gauss → tesla
(1 G = 1e-4 T, FRD → FLU), lat/lon degE7 → deg, altitude mm → m, accuracies mm/cm → m,
distance cm → m, voltages mV/cV → V, currents cA → A, temperatures cdegC/degC → °C.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import constants

from borea_sim.signals import GpsSample, GpsVelocitySample, ImuSample, MagSample, RangeSample, RotorCommand

from .config import NodeId, ServoOutputParams
from .dialect import BOARD_OUTPUTS_FALLBACK
from .dialect import mavlink2 as m
from .frames_ned import flu_to_frd, frd_to_flu
from .samples import BatteryStateSample, BoardOutputSample, EscSample

__all__ = [
    "DEFAULT_UERE_M",
    "GAUSS_TO_TESLA",
    "IMU_FIELDS",
    "MAG_FIELDS",
    "AltitudeReference",
    "actuator_output_status_from_board",
    "actuator_target_from_rotor",
    "battery_from_battery_status",
    "battery_status_from_sample",
    "board_outputs_from_actuator_output_status",
    "board_outputs_from_servo_output_raw",
    "distance_sensor_from_sample",
    "esc_from_esc_telemetry",
    "esc_telemetry_from_sample",
    "gps_from_gps_raw_int",
    "gps_from_hil_gps",
    "gps_raw_int_from_sample",
    "gps_velocity_from_gps_raw_int",
    "gps_velocity_from_hil_gps",
    "highres_imu_from_samples",
    "imu_mag_from_highres",
    "imu_mag_from_scaled_imu",
    "range_from_distance_sensor",
    "rotor_normalized_from_actuator_target",
    "scaled_imu_from_samples",
    "vehicle_time_ns",
]

GAUSS_TO_TESLA = 1e-4
MILLI = 1e-3
STANDARD_GRAVITY_M_S2 = constants.g   # g_n = 9.80665 m/s^2 exactly: the G of mG (ArduPilot's GRAVITY_MSS)
#: SCALED_IMU, SCALED_IMU2, SCALED_IMU3: instances 0, 1, 2 of the same int16 layout (common.xml)
SCALED_IMU_INSTANCE = {"SCALED_IMU": 0, "SCALED_IMU2": 1, "SCALED_IMU3": 2}
UINT8_MAX = 0xFF
UINT16_MAX = 0xFFFF
INT16_MAX = 0x7FFF
NS_PER_US = 1_000
NS_PER_MS = 1_000_000
M_TO_CM = 100.0
M_TO_MM = 1000.0
DEG_TO_DEGE7 = 1e7
RPM_MAX = UINT16_MAX

#: HIGHRES_IMU / HIL_SENSOR ``fields_updated`` bits (same layout in both messages).
IMU_FIELDS = (m.HIGHRES_IMU_UPDATED_XACC | m.HIGHRES_IMU_UPDATED_YACC | m.HIGHRES_IMU_UPDATED_ZACC
              | m.HIGHRES_IMU_UPDATED_XGYRO | m.HIGHRES_IMU_UPDATED_YGYRO | m.HIGHRES_IMU_UPDATED_ZGYRO)
MAG_FIELDS = m.HIGHRES_IMU_UPDATED_XMAG | m.HIGHRES_IMU_UPDATED_YMAG | m.HIGHRES_IMU_UPDATED_ZMAG

#: GpsSample.status (sensor_msgs/NavSatStatus) ↔ GPS_FIX_TYPE.
_STATUS_TO_FIX = {-1: m.GPS_FIX_TYPE_NO_FIX, 0: m.GPS_FIX_TYPE_3D_FIX, 1: m.GPS_FIX_TYPE_DGPS,
                  2: m.GPS_FIX_TYPE_RTK_FIXED}


#: 1-σ user-equivalent range error of a standalone single-frequency GNSS receiver: the fallback
#: accuracy is DOP x UERE when h_acc/v_acc are not reported (config/mavlink.yaml inputs.gps_uere_m).
DEFAULT_UERE_M = 5.0


def _fix_to_status(fix_type: int) -> int:
    """GPS_FIX_TYPE → NavSatStatus.status; a 2D fix has no altitude: not a fix for navigation or home."""
    if fix_type < m.GPS_FIX_TYPE_3D_FIX:
        return -1
    if fix_type == m.GPS_FIX_TYPE_DGPS:
        return 1
    if fix_type in (m.GPS_FIX_TYPE_RTK_FLOAT, m.GPS_FIX_TYPE_RTK_FIXED):
        return 2
    return 0


def _finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{name}: non-finite value {v!r}")


def _clip_int(x: float, lo: int, hi: int) -> int:
    return int(min(hi, max(lo, round(x))))


# -- time ------------------------------------------------------------------------------------------
def vehicle_time_ns(msg: Any) -> int | None:
    """The vehicle time of a message in ns: ``time_usec`` or ``time_boot_ms``; None if absent or 0.

    0 means "not set" (MAVLink convention): ArduPilot sends GPS_RAW_INT with ``time_usec = 0`` before
    its GNSS has a time, and taken literally that is a clock jump back to the vehicle's boot."""
    t_us = getattr(msg, "time_usec", None)
    if t_us is not None:
        return int(t_us) * NS_PER_US or None
    t_ms = getattr(msg, "time_boot_ms", None)
    if t_ms is not None:
        return int(t_ms) * NS_PER_MS or None
    return None


# -- IMU + magnetometer (HIGHRES_IMU #105, HIL_SENSOR #107) ------------------------------------------
def imu_mag_from_highres(msg: Any, stamp_ns: int) -> tuple[ImuSample | None, MagSample | None]:
    """HIGHRES_IMU or HIL_SENSOR → (ImuSample if accel+gyro updated, MagSample if mag updated).

    Body FRD → FLU, gauss → tesla. A message with neither group fully updated gives ``(None, None)``.
    """
    flags = int(msg.fields_updated)
    imu = mag = None
    if flags & IMU_FIELDS == IMU_FIELDS:
        acc = (msg.xacc, msg.yacc, msg.zacc)
        gyr = (msg.xgyro, msg.ygyro, msg.zgyro)
        _finite("HIGHRES_IMU accel/gyro", *acc, *gyr)
        imu = ImuSample(stamp_ns=stamp_ns, accel_B=frd_to_flu(acc), gyro_B=frd_to_flu(gyr))
    if flags & MAG_FIELDS == MAG_FIELDS:
        mg = (msg.xmag, msg.ymag, msg.zmag)
        _finite("HIGHRES_IMU mag", *mg)
        mag = MagSample(stamp_ns=stamp_ns, field_B=frd_to_flu(mg) * GAUSS_TO_TESLA)
    return imu, mag


def imu_mag_from_scaled_imu(msg: Any, stamp_ns: int) -> tuple[ImuSample, MagSample | None]:
    """SCALED_IMU/2/3 → (ImuSample, MagSample or None).

    common.xml: accel in mG, gyro in mrad/s, mag in mgauss, int16, body FRD. ArduPilot's
    ``GCS_MAVLINK::send_scaled_imu`` writes ``accel·1000/GRAVITY_MSS``, ``gyro·1000`` and the compass
    field (mgauss), and zeros for a sensor it does not have: an all-zero mag is "no compass" (Earth's
    field is never 0), not a sample. Body FRD → FLU, mG → m/s², mrad/s → rad/s, mgauss → tesla."""
    acc = np.array((msg.xacc, msg.yacc, msg.zacc), dtype=float) * (MILLI * STANDARD_GRAVITY_M_S2)
    gyr = np.array((msg.xgyro, msg.ygyro, msg.zgyro), dtype=float) * MILLI
    imu = ImuSample(stamp_ns=stamp_ns, accel_B=frd_to_flu(acc), gyro_B=frd_to_flu(gyr))
    mg = np.array((msg.xmag, msg.ymag, msg.zmag), dtype=float)
    mag = None if not mg.any() else MagSample(stamp_ns=stamp_ns,
                                              field_B=frd_to_flu(mg * MILLI) * GAUSS_TO_TESLA)
    return imu, mag


def scaled_imu_from_samples(imu: ImuSample, mag: MagSample | None, time_boot_ms: int) -> Any:
    """ImuSample (+ MagSample) → SCALED_IMU as ArduPilot sends it (the inverse of
    :func:`imu_mag_from_scaled_imu`, rounded to the int16 steps; for stand-in boards and tests)."""
    acc = flu_to_frd(imu.accel_B) / (MILLI * STANDARD_GRAVITY_M_S2)
    gyr = flu_to_frd(imu.gyro_B) / MILLI
    mg = np.zeros(3) if mag is None else flu_to_frd(mag.field_B) / GAUSS_TO_TESLA / MILLI
    i16 = [_clip_int(float(x), -INT16_MAX - 1, INT16_MAX) for x in (*acc, *gyr, *mg)]
    return m.MAVLink_scaled_imu_message(int(time_boot_ms), *i16)


def highres_imu_from_samples(imu: ImuSample | None, mag: MagSample | None) -> Any:
    """ImuSample and/or MagSample (same stamp) → HIGHRES_IMU (FLU → FRD, tesla → gauss)."""
    if imu is None and mag is None:
        raise ValueError("highres_imu_from_samples: need an ImuSample or a MagSample")
    if imu is not None and mag is not None and imu.stamp_ns != mag.stamp_ns:
        raise ValueError(f"highres_imu_from_samples: stamps differ ({imu.stamp_ns} vs {mag.stamp_ns})")
    stamp_ns = imu.stamp_ns if imu is not None else mag.stamp_ns
    flags = 0
    acc = gyr = mg = (0.0, 0.0, 0.0)
    if imu is not None:
        acc, gyr = tuple(flu_to_frd(imu.accel_B)), tuple(flu_to_frd(imu.gyro_B))
        flags |= IMU_FIELDS
    if mag is not None:
        mg = tuple(flu_to_frd(mag.field_B) / GAUSS_TO_TESLA)
        flags |= MAG_FIELDS
    return m.MAVLink_highres_imu_message(
        stamp_ns // NS_PER_US, *acc, *gyr, *mg, 0.0, 0.0, 0.0, 0.0, flags, 0)


# -- GNSS (GPS_RAW_INT #24, HIL_GPS #113) -----------------------------------------------------------
def _accuracy_m(acc_mm: int, dop_x100: int, uere_m: float) -> float:
    """1-σ accuracy: ``h_acc``/``v_acc`` (mm) if reported (> 0); else the documented fallback
    DOP x UERE, ``eph``/``epv`` being HDOP/VDOP x 100 (common.xml); NaN if neither is known."""
    if acc_mm > 0:
        return acc_mm / M_TO_MM
    if dop_x100 != UINT16_MAX:
        return dop_x100 / 100.0 * uere_m
    return math.nan


def gps_from_gps_raw_int(msg: Any, stamp_ns: int, uere_m: float = DEFAULT_UERE_M,
                         altitude_m: float | None = None) -> GpsSample:
    """GPS_RAW_INT → GpsSample (degE7 → deg). ``altitude_m``: the altitude on the flight's one reference
    (:class:`AltitudeReference`); default ``alt_ellipsoid`` if set, else ``alt``."""
    if altitude_m is None:
        altitude_m = (msg.alt_ellipsoid if msg.alt_ellipsoid != 0 else msg.alt) / M_TO_MM
    return GpsSample(
        stamp_ns=stamp_ns,
        latitude_deg=msg.lat / DEG_TO_DEGE7,
        longitude_deg=msg.lon / DEG_TO_DEGE7,
        altitude_m=altitude_m,
        status=_fix_to_status(int(msg.fix_type)),
        h_std_m=_accuracy_m(int(msg.h_acc), int(msg.eph), uere_m),
        v_std_m=_accuracy_m(int(msg.v_acc), int(msg.epv), uere_m),
    )


def gps_from_hil_gps(msg: Any, stamp_ns: int, uere_m: float = DEFAULT_UERE_M) -> GpsSample:
    """HIL_GPS → GpsSample (MSL altitude; ``eph``/``epv`` are HDOP/VDOP x 100: σ = DOP x UERE)."""
    return GpsSample(
        stamp_ns=stamp_ns,
        latitude_deg=msg.lat / DEG_TO_DEGE7,
        longitude_deg=msg.lon / DEG_TO_DEGE7,
        altitude_m=msg.alt / M_TO_MM,
        status=_fix_to_status(int(msg.fix_type)),
        h_std_m=_accuracy_m(0, int(msg.eph), uere_m),
        v_std_m=_accuracy_m(0, int(msg.epv), uere_m),
    )


#: 1-σ per-axis velocity accuracy assumed when the board reports none (GPS_RAW_INT without ``vel_acc``,
#: HIL_GPS): ASSUMPTION 0.3 m/s, six times the u-blox datasheet figure (0.05 m/s for ZED-F9P and NEO-M8),
#: so an unknown receiver is trusted less than a known one.
DEFAULT_VELOCITY_STD_M_S = 0.3
CM_TO_M = 0.01
CDEG_TO_RAD = math.pi / 18000.0


def gps_velocity_from_gps_raw_int(msg: Any, stamp_ns: int, default_std_m_s: float = DEFAULT_VELOCITY_STD_M_S
                                  ) -> GpsVelocitySample | None:
    """GPS_RAW_INT ``vel`` (ground speed, cm/s) and ``cog`` (course over ground, cdeg from north, clockwise)
    → the horizontal Doppler velocity in ENU; GPS_RAW_INT has no vertical velocity (``v_std = inf``).
    ``vel_acc`` (mm/s, MAVLink 2 extension) is its accuracy, else ``default_std_m_s``. None without a 3D
    fix or when ``vel`` or ``cog`` is unknown (UINT16_MAX)."""
    if int(msg.fix_type) < m.GPS_FIX_TYPE_3D_FIX or msg.vel == UINT16_MAX or msg.cog == UINT16_MAX:
        return None
    speed, course = msg.vel * CM_TO_M, msg.cog * CDEG_TO_RAD
    acc = int(getattr(msg, "vel_acc", 0) or 0)
    std = acc / M_TO_MM if acc > 0 else default_std_m_s
    east, north = speed * math.sin(course), speed * math.cos(course)
    return GpsVelocitySample(stamp_ns, (east, north, 0.0), std, math.inf)


def gps_velocity_from_hil_gps(msg: Any, stamp_ns: int, default_std_m_s: float = DEFAULT_VELOCITY_STD_M_S
                              ) -> GpsVelocitySample | None:
    """HIL_GPS ``vn``/``ve``/``vd`` (cm/s, NED) → the Doppler velocity in ENU (σ ``default_std_m_s``, HIL_GPS
    reports no velocity accuracy). None without a 3D fix."""
    if int(msg.fix_type) < m.GPS_FIX_TYPE_3D_FIX:
        return None
    enu = (msg.ve * CM_TO_M, msg.vn * CM_TO_M, -msg.vd * CM_TO_M)
    return GpsVelocitySample(stamp_ns, enu, default_std_m_s, default_std_m_s)


class AltitudeReference:
    """One altitude reference for the whole flight (GPS_RAW_INT ``alt`` is MSL, ``alt_ellipsoid`` WGS-84).

    The first 3D fix latches the reference: ``ellipsoid`` if it carries ``alt_ellipsoid`` (≠ 0), else
    ``msl``. A later fix on the other reference is converted with the geoid separation
    ``alt_ellipsoid − alt`` of the last fix that had both; without one it is rejected (ValueError): an
    altitude that jumps by the geoid undulation (up to ~100 m) mid-flight must never reach navigation.
    """

    def __init__(self) -> None:
        self.reference: str | None = None
        self.separation_m: float | None = None

    def altitude_m(self, msg: Any) -> float:
        msl = msg.alt / M_TO_MM
        ell = msg.alt_ellipsoid / M_TO_MM if msg.alt_ellipsoid != 0 else None
        if ell is not None:
            self.separation_m = ell - msl
        if self.reference is None:
            if int(msg.fix_type) < m.GPS_FIX_TYPE_3D_FIX:
                return ell if ell is not None else msl        # not a fix: nobody navigates on it
            self.reference = "ellipsoid" if ell is not None else "msl"
        if self.reference == "msl":
            return msl
        if ell is not None:
            return ell
        if self.separation_m is not None:
            return msl + self.separation_m
        raise ValueError("GPS_RAW_INT without alt_ellipsoid on an ellipsoid-referenced flight, "
                         "geoid separation unknown")


def gps_raw_int_from_sample(s: GpsSample, satellites: int = UINT8_MAX) -> Any:
    """GpsSample → GPS_RAW_INT (``time_usec`` = time of validity; ``alt`` = ``alt_ellipsoid``: no geoid)."""
    _finite("GpsSample", s.latitude_deg, s.longitude_deg, s.altitude_m)
    alt_mm = round(s.altitude_m * M_TO_MM)
    alt_mm = alt_mm if alt_mm != 0 else 1  # 0 would read as "alt_ellipsoid not set"
    # eph/epv are HDOP/VDOP x 100; the emulator derives a DOP from its 1-σ (σ / UERE) for the fallback
    eph = UINT16_MAX if not math.isfinite(s.h_std_m) else _clip_int(
        s.h_std_m / DEFAULT_UERE_M * 100.0, 0, UINT16_MAX - 1)
    epv = UINT16_MAX if not math.isfinite(s.v_std_m) else _clip_int(
        s.v_std_m / DEFAULT_UERE_M * 100.0, 0, UINT16_MAX - 1)
    h_acc = 0 if not math.isfinite(s.h_std_m) else _clip_int(s.h_std_m * M_TO_MM, 1, 2**32 - 1)
    v_acc = 0 if not math.isfinite(s.v_std_m) else _clip_int(s.v_std_m * M_TO_MM, 1, 2**32 - 1)
    fix = _STATUS_TO_FIX.get(int(s.status), m.GPS_FIX_TYPE_NO_FIX)
    return m.MAVLink_gps_raw_int_message(
        s.stamp_ns // NS_PER_US, fix, round(s.latitude_deg * DEG_TO_DEGE7),
        round(s.longitude_deg * DEG_TO_DEGE7), alt_mm, eph, epv, UINT16_MAX, UINT16_MAX, satellites,
        alt_mm, h_acc, v_acc, 0, 0, 0)


# -- ultrasound range (DISTANCE_SENSOR #132, PITCH_270 = down-looking) -------------------------------
def range_from_distance_sensor(msg: Any, stamp_ns: int) -> RangeSample | None:
    """DISTANCE_SENSOR → RangeSample (cm → m); None unless it looks down (ROTATION_PITCH_270).

    Out of range follows REP-117: reading > max (or UINT16_MAX, no echo) → +inf, < min → -inf.
    """
    if int(msg.orientation) != m.MAV_SENSOR_ROTATION_PITCH_270:
        return None
    d_cm = int(msg.current_distance)
    lo_cm, hi_cm = int(msg.min_distance), int(msg.max_distance)
    if d_cm == UINT16_MAX or d_cm > hi_cm:
        r = math.inf
    elif d_cm < lo_cm:
        r = -math.inf
    else:
        r = float(np.float32(d_cm / M_TO_CM))
    cov = int(msg.covariance)
    variance = math.nan if cov == UINT8_MAX else cov / (M_TO_CM * M_TO_CM)
    return RangeSample(stamp_ns=stamp_ns, range_m=r, min_range_m=lo_cm / M_TO_CM,
                       max_range_m=hi_cm / M_TO_CM, field_of_view_rad=float(msg.horizontal_fov),
                       variance_m2=variance)


def distance_sensor_from_sample(s: RangeSample) -> Any:
    """RangeSample → DISTANCE_SENSOR (ULTRASOUND, PITCH_270); ±inf → just outside [min, max]."""
    lo_cm = _clip_int(s.min_range_m * M_TO_CM, 0, UINT16_MAX - 1)
    hi_cm = _clip_int(s.max_range_m * M_TO_CM, lo_cm, UINT16_MAX - 2)
    if math.isnan(s.range_m):
        d_cm = UINT16_MAX
    elif s.range_m > s.max_range_m:
        d_cm = hi_cm + 1
    elif s.range_m < s.min_range_m:
        d_cm = max(lo_cm - 1, 0)
    else:
        d_cm = _clip_int(s.range_m * M_TO_CM, lo_cm, hi_cm)
    if math.isfinite(s.variance_m2):
        cov = _clip_int(s.variance_m2 * M_TO_CM * M_TO_CM, 0, UINT8_MAX - 1)
    else:
        cov = UINT8_MAX
    return m.MAVLink_distance_sensor_message(
        s.stamp_ns // NS_PER_MS, lo_cm, hi_cm, d_cm, m.MAV_DISTANCE_SENSOR_ULTRASOUND, 0,
        m.MAV_SENSOR_ROTATION_PITCH_270, cov, s.field_of_view_rad, s.field_of_view_rad,
        (0.0, 0.0, 0.0, 0.0), 0)


# -- battery (BATTERY_STATUS #147) -----------------------------------------------------------------------
def battery_from_battery_status(msg: Any, stamp_ns: int) -> BatteryStateSample:
    """BATTERY_STATUS → BatteryStateSample (mV → V, cA → A, mAh → Ah, % → 0..1, cdegC → °C)."""
    cells_mv = [v for v in msg.voltages if v != UINT16_MAX]
    cells_mv += [v for v in getattr(msg, "voltages_ext", ()) if v != 0]
    cells = tuple(v / M_TO_MM for v in cells_mv)
    current = math.nan if msg.current_battery == -1 else msg.current_battery / M_TO_CM
    consumed = math.nan if msg.current_consumed == -1 else msg.current_consumed / M_TO_MM
    remaining = math.nan if msg.battery_remaining == -1 else msg.battery_remaining / 100.0
    temp = math.nan if msg.temperature == INT16_MAX else msg.temperature / 100.0
    return BatteryStateSample(stamp_ns=stamp_ns, voltage_V=sum(cells), current_A=current,
                              charge_consumed_Ah=consumed, percentage=remaining, temperature_C=temp,
                              cell_voltage_V=cells if len(cells) > 1 else ())


def battery_status_from_sample(s: BatteryStateSample) -> Any:
    """BatteryStateSample → BATTERY_STATUS (LiPo; unknowns as the message's sentinel values)."""
    voltages = [UINT16_MAX] * 10
    cells = s.cell_voltage_V or (s.voltage_V,)
    if len(cells) > 10:
        raise ValueError(f"battery_status_from_sample: at most 10 cells, got {len(cells)}")
    for i, v in enumerate(cells):
        voltages[i] = _clip_int(v * M_TO_MM, 0, UINT16_MAX - 1)
    current = -1 if not math.isfinite(s.current_A) else _clip_int(
        s.current_A * M_TO_CM, -INT16_MAX, INT16_MAX)
    consumed = -1 if not math.isfinite(s.charge_consumed_Ah) else _clip_int(
        s.charge_consumed_Ah * M_TO_MM, 0, 2**31 - 1)
    remaining = -1 if not math.isfinite(s.percentage) else _clip_int(s.percentage * 100.0, 0, 100)
    temp = INT16_MAX if not math.isfinite(s.temperature_C) else _clip_int(
        s.temperature_C * 100.0, -INT16_MAX, INT16_MAX - 1)
    return m.MAVLink_battery_status_message(
        0, m.MAV_BATTERY_FUNCTION_ALL, m.MAV_BATTERY_TYPE_LIPO, temp, voltages, current, consumed, -1,
        remaining, 0, 0, (0, 0, 0, 0), 0, 0)


# -- ESC telemetry (ESC_TELEMETRY_1_TO_4 #11030, ardupilotmega) --------------------------------------------
def esc_from_esc_telemetry(msg: Any, stamp_ns: int) -> EscSample:
    """ESC_TELEMETRY_1_TO_4 → EscSample (cV → V, cA → A; rpm is the mechanical rotor rpm)."""
    return EscSample(
        stamp_ns=stamp_ns,
        rpm=np.array(msg.rpm, dtype=float),
        voltage_V=np.array(msg.voltage, dtype=float) / M_TO_CM,
        current_A=np.array(msg.current, dtype=float) / M_TO_CM,
        temperature_C=np.array(msg.temperature, dtype=float),
        count=int(msg.count[0]),
    )


def esc_telemetry_from_sample(s: EscSample, total_mAh: ArrayLike = (0, 0, 0, 0)) -> Any:
    """EscSample → ESC_TELEMETRY_1_TO_4 (values clipped to the message's integer ranges)."""
    def ints(a: ArrayLike, scale: float, hi: int) -> list[int]:
        arr = np.asarray(a, dtype=float)
        if arr.shape != (4,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"esc_telemetry_from_sample: expected 4 finite values, got {arr!r}")
        return [_clip_int(x * scale, 0, hi) for x in arr]
    count = int(s.count) % (UINT16_MAX + 1)
    return m.MAVLink_esc_telemetry_1_to_4_message(
        ints(s.temperature_C, 1.0, UINT8_MAX), ints(s.voltage_V, M_TO_CM, UINT16_MAX),
        ints(s.current_A, M_TO_CM, UINT16_MAX), ints(total_mAh, 1.0, UINT16_MAX), ints(s.rpm, 1.0, RPM_MAX),
        [count] * 4)


# -- rotor commands (SET_ACTUATOR_CONTROL_TARGET #139, group 0) ----------------------------------------------
def actuator_target_from_rotor(cmd: RotorCommand, target: NodeId) -> Any:
    """RotorCommand → #139: controls[k-1] = normalised command of Borea rotor k (0..1), controls[4:8] = 0."""
    u = np.asarray(cmd.normalized, dtype=float)
    if u.shape != (4,) or not np.all(np.isfinite(u)):
        raise ValueError(f"RotorCommand.normalized: expected 4 finite values, got {u!r}")
    u = np.clip(u, 0.0, 1.0)
    return m.MAVLink_set_actuator_control_target_message(
        cmd.stamp_ns // NS_PER_US, 0, target.system_id, target.component_id,
        [float(x) for x in u] + [0.0, 0.0, 0.0, 0.0])


def rotor_normalized_from_actuator_target(msg: Any) -> np.ndarray:
    """#139 → (4,) normalised rotor commands, clipped to [0, 1].

    Raises
    ------
    ValueError
        ``group_mlx`` is not 0, or a command is not finite.
    """
    if int(msg.group_mlx) != 0:
        raise ValueError(f"SET_ACTUATOR_CONTROL_TARGET: group_mlx {msg.group_mlx} is not 0")
    u = np.array(msg.controls[:4], dtype=float)
    if not np.all(np.isfinite(u)):
        raise ValueError(f"SET_ACTUATOR_CONTROL_TARGET: non-finite controls {u!r}")
    return np.clip(u, 0.0, 1.0)


# -- applied outputs (ACTUATOR_OUTPUT_STATUS #375) --------------------------------------------------------
_ROTOR_OUTPUTS = 0b1111  # `active` bits 0..3: actuator[0..3] = Borea rotors 1..4


def actuator_output_status_from_board(stamp_ns: int, normalized: ArrayLike, fallback: bool) -> Any:
    """What the board applies → #375: ``actuator[k-1]`` = V_k / V_max of rotor k (0..1), ``active`` bits
    0..3, bit 31 (``BOARD_OUTPUTS_FALLBACK``) while the board flies its own fallback."""
    u = np.clip(np.asarray(normalized, dtype=float), 0.0, 1.0)
    active = _ROTOR_OUTPUTS | (BOARD_OUTPUTS_FALLBACK if fallback else 0)
    return m.MAVLink_actuator_output_status_message(stamp_ns // NS_PER_US, active,
                                                    [float(x) for x in u] + [0.0] * 28)


def board_outputs_from_actuator_output_status(msg: Any, stamp_ns: int) -> BoardOutputSample:
    """#375 → BoardOutputSample (rotors 1..4 from ``actuator[0..3]``, fallback from ``active`` bit 31).

    Raises
    ------
    ValueError
        Rotor outputs not all marked active, or not finite.
    """
    active = int(msg.active)
    if active & _ROTOR_OUTPUTS != _ROTOR_OUTPUTS:
        raise ValueError(f"ACTUATOR_OUTPUT_STATUS: rotor outputs 0..3 not active (active 0x{active:08x})")
    u = np.array(msg.actuator[:4], dtype=float)
    if not np.all(np.isfinite(u)):
        raise ValueError(f"ACTUATOR_OUTPUT_STATUS: non-finite outputs {u!r}")
    return BoardOutputSample(stamp_ns, np.clip(u, 0.0, 1.0), bool(active & BOARD_OUTPUTS_FALLBACK))


# -- applied outputs of a stock ArduPilot board (SERVO_OUTPUT_RAW #36) -------------------------------------
def board_outputs_from_servo_output_raw(msg: Any, stamp_ns: int, p: ServoOutputParams,
                                        fallback: bool) -> BoardOutputSample | None:
    """SERVO_OUTPUT_RAW → BoardOutputSample: Borea rotor k on ``servo(first_channel + k - 1)_raw``,
    ``u = (pwm − pwm_min) / (pwm_max − pwm_min)`` clipped to [0, 1] (config/mavlink.yaml
    ``servo_outputs``). ``fallback`` comes from the heartbeat (ArduPilot's own LAND), which this message
    cannot tell. None for another output port (``port`` ≠ 0: outputs 9–16 of a 16-channel board).

    Raises
    ------
    ValueError
        A rotor channel reads 0 (output not enabled) or beyond the configured PWM range by more than
        the range itself (not a motor output).
    """
    if int(getattr(msg, "port", 0)) != 0:
        return None
    span = float(p.pwm_max_us - p.pwm_min_us)
    names = [f"servo{p.first_channel + k}_raw" for k in range(4)]
    pwm = np.array([float(getattr(msg, n, 0)) for n in names])
    if np.any(pwm == 0) or np.any(np.abs(pwm - (p.pwm_min_us + p.pwm_max_us) / 2) > 1.5 * span):
        raise ValueError(f"SERVO_OUTPUT_RAW: rotor channels {names[0]}..{names[-1]} = "
                         f"{pwm.astype(int).tolist()} are not motor outputs "
                         f"in [{p.pwm_min_us}, {p.pwm_max_us}] us")
    return BoardOutputSample(stamp_ns, np.clip((pwm - p.pwm_min_us) / span, 0.0, 1.0), bool(fallback))
