"""Lossless conversions between ``borea_sim.signals`` dataclasses and the ROS message mirrors.

Every float of the signals is float64 and every stamp an integer nanosecond count, so each
``to_msg`` / ``from_msg`` pair is an exact round trip (``tests/test_convert.py``). The only float32
message, ``sensor_msgs/Range``, carries values the ultrasound model has already quantised to float32.
The one-way helpers (``truth_odometry``, ``nav_odometry``, ``reference_odometry``, ``model_error``)
build the standard viewer topics; frames follow ``borea_msgs_schema.topics`` (REP-103/105).

Every field is addressed by name. The messages whose fields *are* a signals dataclass
(PlantTruth ↔ Truth, NavState ↔ NavEstimate, GuidanceState, RotorCommand, EmcCommand) are mapped by
:class:`~borea_msgs_schema.recordcdr.RecordCodec` (same field names; :data:`TRUTH_NAMES` where they
differ), so a field added to the ``.msg`` and to the dataclass needs no edit here. The standard
messages are translated by hand, through :meth:`FlatCodec.span`/``index`` of named fields.

The ``*_cdr`` functions are the graph's hot paths: signals ↔ XCDR1 bytes directly
(``borea_msgs_schema.flatcdr``), byte-identical to ``cdr.serialize`` of the mirror path.
"""

from __future__ import annotations

import math
import struct

import numpy as np

from borea_msgs_schema.cdr import header, stamp_ns
from borea_msgs_schema.flatcdr import FlatCodec, FlatSeqCodec
from borea_msgs_schema.idl import borea_msgs as bm
from borea_msgs_schema.idl.geometry_msgs import (
    Point,
    PointStamped,
    Quaternion,
    Twist,
    TwistWithCovariance,
    TwistWithCovarianceStamped,
    Vector3,
    Vector3Stamped,
)
from borea_msgs_schema.idl.nav_msgs import Odometry
from borea_msgs_schema.idl.rosgraph_msgs import Clock
from borea_msgs_schema.idl.sensor_msgs import Imu, MagneticField, NavSatFix, NavSatStatus, Range
from borea_msgs_schema.recordcdr import RecordCodec
from borea_msgs_schema.topics import FRAME_BODY, FRAME_LOCAL, FRAME_RANGE
from borea_sim import signals as sig
from borea_sim.maths.frames import quat_to_matrix
from borea_sim.signals import (
    GpsSample,
    GpsVelocitySample,
    ImuSample,
    MagSample,
    RangeSample,
    SensorSample,
    Truth,
)

__all__ = [
    "TRUTH_NAMES",
    "clock_cdr",
    "clock_msg",
    "emc_from_cdr",
    "emc_from_msg",
    "emc_to_cdr",
    "emc_to_msg",
    "gps_from_cdr",
    "gps_from_msg",
    "gps_to_cdr",
    "gps_to_msg",
    "gps_velocity_from_cdr",
    "gps_velocity_from_msg",
    "gps_velocity_to_cdr",
    "gps_velocity_to_msg",
    "guidance_from_cdr",
    "guidance_from_msg",
    "guidance_to_cdr",
    "guidance_to_msg",
    "imu_from_cdr",
    "imu_from_msg",
    "imu_to_cdr",
    "imu_to_msg",
    "mag_from_cdr",
    "mag_from_msg",
    "mag_to_cdr",
    "mag_to_msg",
    "model_error_cdr",
    "model_error_msg",
    "nav_from_cdr",
    "nav_from_msg",
    "nav_odometry",
    "nav_odometry_cdr",
    "nav_to_cdr",
    "nav_to_msg",
    "range_from_cdr",
    "range_from_msg",
    "range_to_cdr",
    "range_to_msg",
    "reference_odometry",
    "reference_odometry_cdr",
    "rotor_from_cdr",
    "rotor_from_msg",
    "rotor_to_cdr",
    "rotor_to_msg",
    "sample_to_cdr",
    "sample_to_msg",
    "setpoint_msg",
    "stamp_from_cdr",
    "sync_from_cdr",
    "sync_to_cdr",
    "truth_batch_from_cdr",
    "truth_batch_from_msg",
    "truth_batch_to_cdr",
    "truth_batch_to_msg",
    "truth_from_cdr",
    "truth_from_msg",
    "truth_odometry",
    "truth_odometry_cdr",
    "truth_to_cdr",
    "truth_to_msg",
]


def _l(v) -> list[float]:
    return [float(x) for x in v]


def _a(v) -> np.ndarray:
    return np.array(v, dtype=np.float64)


# --- records: message fields == dataclass fields (by name) -----------------------------------------
#: PlantTruth field → borea_sim.signals.Truth attribute, where the names differ (the .msg adds units)
TRUTH_NAMES = {
    "position_m": "position_L", "velocity_m_s": "velocity_L", "quaternion_wxyz": "quat_LB",
    "omega_rad_s": "omega_B", "rotor_speed_rad_s": "rotor_speed", "rotor_thrust_n": "rotor_thrust",
    "specific_force_m_s2": "specific_force_B", "wind_m_s": "wind_L",
}
_TRUTH = RecordCodec(bm.PlantTruth, Truth, FRAME_LOCAL, TRUTH_NAMES)
_NAV = RecordCodec(bm.NavState, sig.NavEstimate, FRAME_LOCAL)
_GUIDANCE = RecordCodec(bm.GuidanceState, sig.GuidanceState, FRAME_LOCAL)
_ROTOR = RecordCodec(bm.RotorCommand, sig.RotorCommand, FRAME_BODY)
_EMC = RecordCodec(bm.EmcCommand, sig.EmcCommand, FRAME_LOCAL)

# the mirror path (cyclonedds objects) and the fast path (bytes) of each record message
truth_to_msg, truth_from_msg, truth_to_cdr, truth_from_cdr = (
    _TRUTH.to_msg, _TRUTH.from_msg, _TRUTH.encode, _TRUTH.decode)
nav_to_msg, nav_from_msg, nav_to_cdr, nav_from_cdr = _NAV.to_msg, _NAV.from_msg, _NAV.encode, _NAV.decode
guidance_to_msg, guidance_from_msg, guidance_to_cdr, guidance_from_cdr = (
    _GUIDANCE.to_msg, _GUIDANCE.from_msg, _GUIDANCE.encode, _GUIDANCE.decode)
rotor_to_msg, rotor_from_msg, rotor_to_cdr, rotor_from_cdr = (
    _ROTOR.to_msg, _ROTOR.from_msg, _ROTOR.encode, _ROTOR.decode)
emc_to_msg, emc_from_msg, emc_to_cdr, emc_from_cdr = _EMC.to_msg, _EMC.from_msg, _EMC.encode, _EMC.decode


# --- plant truth -----------------------------------------------------------------------------------
def _batch_stamp(truths) -> int:
    """The stamp of a PlantTruthBatch: its last truth's (the tick it completes).

    Raises
    ------
    ValueError
        Empty ``truths``.
    """
    if not truths:
        raise ValueError("PlantTruthBatch needs at least one truth")
    return truths[-1].stamp_ns


def truth_batch_to_msg(truths) -> bm.PlantTruthBatch:
    """The PlantTruthBatch of one control tick (see :func:`_batch_stamp`; ValueError if empty)."""
    return bm.PlantTruthBatch(header=header(_batch_stamp(truths), FRAME_LOCAL),
                              truths=[truth_to_msg(t) for t in truths])


def truth_batch_from_msg(m: bm.PlantTruthBatch) -> list[Truth]:
    return [truth_from_msg(x) for x in m.truths]


def clock_msg(stamp: int) -> Clock:
    return Clock(clock=header(stamp, "").stamp)


def _quat_msg(wxyz) -> Quaternion:
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def _odometry(stamp: int, child: str, pos, quat_wxyz, lin, ang) -> Odometry:
    o = Odometry(header=header(stamp, FRAME_LOCAL), child_frame_id=child)
    o.pose.pose.position = Point(*_l(pos))
    o.pose.pose.orientation = _quat_msg(quat_wxyz)
    o.twist.twist.linear = Vector3(*_l(lin))
    o.twist.twist.angular = Vector3(*_l(ang))
    return o


def truth_odometry(t: Truth) -> Odometry:
    """True pose in ``map`` (L), twist in ``base_link`` (body velocity ``R^T v``, body rate)."""
    v_B = quat_to_matrix(np.asarray(t.quat_LB)).T @ np.asarray(t.velocity_L)
    return _odometry(t.stamp_ns, FRAME_BODY, t.position_L, t.quat_LB, v_B, t.omega_B)


# --- sensors ---------------------------------------------------------------------------------------
def imu_to_msg(s: ImuSample, accel_cov: np.ndarray | None = None, gyro_cov: np.ndarray | None = None) -> Imu:
    """``sensor_msgs/Imu`` without orientation (``orientation_covariance[0] = -1``); 3×3 covariances."""
    m = Imu(header=header(s.stamp_ns, FRAME_BODY))
    m.orientation_covariance[0] = -1.0
    m.linear_acceleration = Vector3(*_l(s.accel_B))
    m.angular_velocity = Vector3(*_l(s.gyro_B))
    if accel_cov is not None:
        m.linear_acceleration_covariance = _l(np.asarray(accel_cov).ravel())
    if gyro_cov is not None:
        m.angular_velocity_covariance = _l(np.asarray(gyro_cov).ravel())
    return m


def imu_from_msg(m: Imu) -> ImuSample:
    a, w = m.linear_acceleration, m.angular_velocity
    return ImuSample(stamp_ns(m.header.stamp), _a((a.x, a.y, a.z)), _a((w.x, w.y, w.z)))


def gps_to_msg(s: GpsSample) -> NavSatFix:
    """Fix stamped at its time of validity; covariance ``diag(h², h², v²)`` (DIAGONAL_KNOWN)."""
    h2, v2 = s.h_std_m * s.h_std_m, s.v_std_m * s.v_std_m
    return NavSatFix(header=header(s.stamp_ns, FRAME_BODY),
                     status=NavSatStatus(status=int(s.status), service=NavSatStatus.SERVICE_GPS),
                     latitude=float(s.latitude_deg), longitude=float(s.longitude_deg),
                     altitude=float(s.altitude_m),
                     position_covariance=[h2, 0.0, 0.0, 0.0, h2, 0.0, 0.0, 0.0, v2],
                     position_covariance_type=NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN)


def gps_from_msg(m: NavSatFix) -> GpsSample:
    # sqrt(fl(x·x)) == |x| exactly in IEEE-754 round-to-nearest, so the accuracies survive.
    return GpsSample(stamp_ns(m.header.stamp), m.latitude, m.longitude, m.altitude, int(m.status.status),
                     math.sqrt(m.position_covariance[0]), math.sqrt(m.position_covariance[8]))


#: variance of the twist's angular part, which a GNSS velocity does not measure (REP-145 style "large")
UNMEASURED_VARIANCE = 1.0e6


def _twist_covariance(h2: float, v2: float) -> list[float]:
    c = [0.0] * 36
    c[0], c[7], c[14] = h2, h2, v2
    c[21] = c[28] = c[35] = UNMEASURED_VARIANCE
    return c


def gps_velocity_to_msg(s: GpsVelocitySample) -> TwistWithCovarianceStamped:
    """Doppler velocity in ``map`` (L, ENU), stamped at its time of validity; covariance ``diag(h², h², v²)``
    for the linear part (``v = inf``: no vertical velocity), the angular part unmeasured."""
    vx, vy, vz = _l(s.velocity_L_m_s)
    cov = _twist_covariance(s.h_std_m_s * s.h_std_m_s, s.v_std_m_s * s.v_std_m_s)
    return TwistWithCovarianceStamped(
        header=header(s.stamp_ns, FRAME_LOCAL),
        twist=TwistWithCovariance(twist=Twist(linear=Vector3(vx, vy, vz), angular=Vector3(0.0, 0.0, 0.0)),
                                  covariance=cov))


def gps_velocity_from_msg(m: TwistWithCovarianceStamped) -> GpsVelocitySample:
    v, c = m.twist.twist.linear, m.twist.covariance
    return GpsVelocitySample(stamp_ns(m.header.stamp), (float(v.x), float(v.y), float(v.z)),
                             math.sqrt(c[0]), math.sqrt(c[14]))


def range_to_msg(s: RangeSample) -> Range:
    return Range(header=header(s.stamp_ns, FRAME_RANGE), radiation_type=Range.ULTRASOUND,
                 field_of_view=s.field_of_view_rad, min_range=s.min_range_m, max_range=s.max_range_m,
                 range=s.range_m, variance=s.variance_m2)


def range_from_msg(m: Range) -> RangeSample:
    return RangeSample(stamp_ns(m.header.stamp), float(m.range), float(m.min_range), float(m.max_range),
                       float(m.field_of_view), float(m.variance))


def mag_to_msg(s: MagSample) -> MagneticField:
    return MagneticField(header=header(s.stamp_ns, FRAME_BODY), magnetic_field=Vector3(*_l(s.field_B)))


def mag_from_msg(m: MagneticField) -> MagSample:
    b = m.magnetic_field
    return MagSample(stamp_ns(m.header.stamp), _a((b.x, b.y, b.z)))


def sample_to_msg(s: SensorSample):
    """The message of any sensor sample (Imu, NavSatFix, Range or MagneticField)."""
    if isinstance(s, ImuSample):
        return imu_to_msg(s)
    if isinstance(s, GpsSample):
        return gps_to_msg(s)
    if isinstance(s, GpsVelocitySample):
        return gps_velocity_to_msg(s)
    if isinstance(s, RangeSample):
        return range_to_msg(s)
    if isinstance(s, MagSample):
        return mag_to_msg(s)
    raise ValueError(f"not a sensor sample: {type(s).__name__}")


# --- GNC -------------------------------------------------------------------------------------------
def nav_odometry(e: sig.NavEstimate, cov=None) -> Odometry:
    """Estimate in the truth odometry convention: pose in ``map``, twist in ``base_link``; covariances
    from ``cov`` (:class:`borea_sim.design.covariance.OdometryCovariance`), zeros when None."""
    r = quat_to_matrix(np.asarray(e.orientation_wxyz))
    m = _odometry(e.stamp_ns, FRAME_BODY, e.position_m, e.orientation_wxyz, r.T @ np.asarray(e.velocity_m_s),
                  e.angular_velocity_rad_s)
    if cov is not None:
        m.pose.covariance = list(cov.pose_row_major())
        m.twist.covariance = list(cov.twist_row_major(r))
    return m


def model_error_msg(e: sig.NavEstimate) -> Vector3Stamped:
    return Vector3Stamped(header=header(e.stamp_ns, FRAME_LOCAL), vector=Vector3(*_l(e.model_error_m)))


def reference_odometry(g: sig.GuidanceState) -> Odometry:
    """Reference for viewers: pose in ``map`` with yaw-only orientation, twist in ``map``."""
    h = 0.5 * g.yaw_rad
    return _odometry(g.stamp_ns, FRAME_LOCAL, g.position_m, (math.cos(h), 0.0, 0.0, math.sin(h)),
                     g.velocity_m_s, (0.0, 0.0, 0.0))


def setpoint_msg(stamp: int, target) -> PointStamped:
    """A ``/borea/setpoint`` message (target in ``map``, m)."""
    return PointStamped(header=header(stamp, FRAME_LOCAL), point=Point(*_l(target)))


# --- wire fast paths (bytes <-> signals, no mirror objects) ------------------------------------------
# The lockstep graph exchanges ~20 messages per control step; building the nested mirrors and running
# cyclonedds' Python serializer cost ~30 µs a message on each side. These functions go straight from
# the signals dataclasses to the XCDR1 bytes (borea_msgs_schema.flatcdr) and back, byte-identical to
# ``cdr.serialize(<x>_to_msg(...))`` and value-identical to ``<x>_from_msg(cdr.deserialize(...))``
# (tests/test_convert.py). Each encoder fills a copy of the leaves of the mirror path's own message
# (so constants and defaults come from one place) at the named fields; each decoder reads named fields.
_NS = 1_000_000_000
_TRUTH_BATCH = FlatSeqCodec(bm.PlantTruthBatch)
_CLOCK = FlatCodec(Clock)
_ODOM = FlatCodec(Odometry)
_IMU = FlatCodec(Imu)
_GPS = FlatCodec(NavSatFix)
_GVEL = FlatCodec(TwistWithCovarianceStamped)
_RANGE = FlatCodec(Range)
_MAG = FlatCodec(MagneticField)
_SYNC = FlatCodec(bm.LockstepSync)
_V3S = FlatCodec(Vector3Stamped)
_HEADER_STAMP = slice(0, 2)  # every message here starts with std_msgs/Header: stamp sec, nanosec
assert all(c.span("header.stamp") == _HEADER_STAMP for c in (_ODOM, _IMU, _GPS, _RANGE, _MAG, _SYNC, _V3S))
_STAMP = struct.Struct("<iI")  # header.stamp right after the 4-byte encapsulation header


def _stamp(v: list) -> int:
    return v[0] * _NS + v[1]


def _seq(x):
    """A vector's values for the leaf list: ``tolist()`` of an array (fast), else the sequence itself."""
    return x.tolist() if x.__class__ is np.ndarray else x


def truth_batch_to_cdr(truths) -> bytes:
    """``cdr.serialize(truth_batch_to_msg(truths))``, fast (ValueError if empty)."""
    return _TRUTH_BATCH.encode([*divmod(_batch_stamp(truths), _NS), FRAME_LOCAL],
                               [_TRUTH.to_leaves(t) for t in truths])


def truth_batch_from_cdr(data: bytes) -> list[Truth]:
    """``truth_batch_from_msg`` of PlantTruthBatch bytes, fast (each truth's arrays view one buffer)."""
    _, items = _TRUTH_BATCH.decode(data)
    return [_TRUTH.from_leaves(v) for v in items]


def stamp_from_cdr(data: bytes) -> int:
    """The header stamp (ns) of any message with a leading ``std_msgs/Header`` (no full decode)."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * _NS + nanosec


def with_stamp(data: bytes, stamp: int) -> bytes:
    """``data`` (XCDR1 little-endian, leading ``std_msgs/Header``) with its header stamp set to ``stamp``."""
    return data[:4] + _STAMP.pack(*divmod(stamp, _NS)) + data[12:]


def clock_cdr(stamp: int) -> bytes:
    """``cdr.serialize(clock_msg(stamp))``, fast."""
    return _CLOCK.encode(list(divmod(stamp, _NS)))  # Clock is one builtin_interfaces/Time


_ODOM_T = _ODOM.template(Odometry(header=header(0, FRAME_LOCAL)))  # zero covariances ("unknown")
_ODOM_CHILD = _ODOM.index("child_frame_id")
_ODOM_POS, _ODOM_QUAT = _ODOM.span("pose.pose.position"), _ODOM.span("pose.pose.orientation")
_ODOM_LIN, _ODOM_ANG = _ODOM.span("twist.twist.linear"), _ODOM.span("twist.twist.angular")
_ODOM_PCOV, _ODOM_TCOV = _ODOM.span("pose.covariance"), _ODOM.span("twist.covariance")


def _odometry_cdr(stamp: int, child: str, pos, q, lin, ang, pose_cov=None, twist_cov=None) -> bytes:
    """Odometry bytes; ``q`` is (w, x, y, z), the wire order x, y, z, w. Inputs: arrays or tuples;
    covariances: 36 floats row-major (None: zeros, "unknown")."""
    v = _ODOM_T.copy()
    if pose_cov is not None:
        v[_ODOM_PCOV] = pose_cov
    if twist_cov is not None:
        v[_ODOM_TCOV] = twist_cov
    v[_HEADER_STAMP] = divmod(stamp, _NS)
    v[_ODOM_CHILD] = child
    v[_ODOM_POS] = float(pos[0]), float(pos[1]), float(pos[2])
    v[_ODOM_QUAT] = float(q[1]), float(q[2]), float(q[3]), float(q[0])
    v[_ODOM_LIN] = float(lin[0]), float(lin[1]), float(lin[2])
    v[_ODOM_ANG] = float(ang[0]), float(ang[1]), float(ang[2])
    return _ODOM.encode(v)


def truth_odometry_cdr(t: Truth) -> bytes:
    """``cdr.serialize(truth_odometry(t))``, fast."""
    v_B = quat_to_matrix(np.asarray(t.quat_LB)).T @ np.asarray(t.velocity_L)
    return _odometry_cdr(t.stamp_ns, FRAME_BODY, t.position_L, t.quat_LB, v_B, t.omega_B)


_Z3 = np.zeros(3)
_IMU_T = _IMU.template(imu_to_msg(ImuSample(0, _Z3, _Z3)))  # identity orientation, covariance[0] = -1
_IMU_GYRO, _IMU_ACC = _IMU.span("angular_velocity"), _IMU.span("linear_acceleration")
_IMU_GYRO_COV = _IMU.span("angular_velocity_covariance")
_IMU_ACC_COV = _IMU.span("linear_acceleration_covariance")


def imu_to_cdr(s: ImuSample, accel_cov: np.ndarray | None = None,
               gyro_cov: np.ndarray | None = None) -> bytes:
    """``cdr.serialize(imu_to_msg(s, accel_cov, gyro_cov))``, fast."""
    v = _IMU_T.copy()
    v[_HEADER_STAMP] = divmod(s.stamp_ns, _NS)
    v[_IMU_GYRO] = _seq(s.gyro_B)
    v[_IMU_ACC] = _seq(s.accel_B)
    if gyro_cov is not None:
        v[_IMU_GYRO_COV] = np.asarray(gyro_cov, dtype=np.float64).ravel().tolist()
    if accel_cov is not None:
        v[_IMU_ACC_COV] = np.asarray(accel_cov, dtype=np.float64).ravel().tolist()
    return _IMU.encode(v)


def imu_from_cdr(data: bytes) -> ImuSample:
    """``imu_from_msg`` of Imu bytes, fast."""
    v = _IMU.decode(data)
    return ImuSample(_stamp(v), np.array(v[_IMU_ACC], dtype=np.float64),
                     np.array(v[_IMU_GYRO], dtype=np.float64))


_GPS_T = _GPS.template(gps_to_msg(GpsSample(0, 0.0, 0.0, 0.0, 0, 0.0, 0.0)))  # SERVICE_GPS, DIAGONAL_KNOWN
_GPS_STATUS, _GPS_LAT, _GPS_LON, _GPS_ALT = (
    _GPS.index(n) for n in ("status.status", "latitude", "longitude", "altitude"))
_GPS_XX, _GPS_YY, _GPS_ZZ = (_GPS.index(f"position_covariance[{i}]") for i in (0, 4, 8))


def gps_to_cdr(s: GpsSample) -> bytes:
    """``cdr.serialize(gps_to_msg(s))``, fast."""
    h2, v2 = s.h_std_m * s.h_std_m, s.v_std_m * s.v_std_m
    v = _GPS_T.copy()
    v[_HEADER_STAMP] = divmod(s.stamp_ns, _NS)
    v[_GPS_STATUS] = int(s.status)
    v[_GPS_LAT], v[_GPS_LON], v[_GPS_ALT] = float(s.latitude_deg), float(s.longitude_deg), float(s.altitude_m)
    v[_GPS_XX], v[_GPS_YY], v[_GPS_ZZ] = h2, h2, v2
    return _GPS.encode(v)


def gps_from_cdr(data: bytes) -> GpsSample:
    """``gps_from_msg`` of NavSatFix bytes, fast."""
    v = _GPS.decode(data)
    return GpsSample(_stamp(v), v[_GPS_LAT], v[_GPS_LON], v[_GPS_ALT], int(v[_GPS_STATUS]),
                     math.sqrt(v[_GPS_XX]), math.sqrt(v[_GPS_ZZ]))


_GVEL_T = _GVEL.template(gps_velocity_to_msg(GpsVelocitySample(0, (0.0, 0.0, 0.0), 0.0, 0.0)))  # frame map
_GVEL_V = _GVEL.span("twist.twist.linear")
_GVEL_XX, _GVEL_YY, _GVEL_ZZ = (_GVEL.index(f"twist.covariance[{i}]") for i in (0, 7, 14))


def gps_velocity_to_cdr(s: GpsVelocitySample) -> bytes:
    """``cdr.serialize(gps_velocity_to_msg(s))``, fast."""
    h2, v2 = s.h_std_m_s * s.h_std_m_s, s.v_std_m_s * s.v_std_m_s
    v = _GVEL_T.copy()
    v[_HEADER_STAMP] = divmod(s.stamp_ns, _NS)
    v[_GVEL_V] = _seq(s.velocity_L_m_s)
    v[_GVEL_XX], v[_GVEL_YY], v[_GVEL_ZZ] = h2, h2, v2
    return _GVEL.encode(v)


def gps_velocity_from_cdr(data: bytes) -> GpsVelocitySample:
    """``gps_velocity_from_msg`` of TwistWithCovarianceStamped bytes, fast."""
    v = _GVEL.decode(data)
    x, y, z = v[_GVEL_V]
    return GpsVelocitySample(_stamp(v), (x, y, z), math.sqrt(v[_GVEL_XX]), math.sqrt(v[_GVEL_ZZ]))


_RANGE_T = _RANGE.template(range_to_msg(RangeSample(0, 0.0, 0.0, 0.0, 0.0, 0.0)))  # ULTRASOUND, range_link
_RANGE_R, _RANGE_MIN, _RANGE_MAX, _RANGE_FOV, _RANGE_VAR = (
    _RANGE.index(n) for n in ("range", "min_range", "max_range", "field_of_view", "variance"))


def range_to_cdr(s: RangeSample) -> bytes:
    """``cdr.serialize(range_to_msg(s))``, fast."""
    v = _RANGE_T.copy()
    v[_HEADER_STAMP] = divmod(s.stamp_ns, _NS)
    v[_RANGE_R], v[_RANGE_MIN], v[_RANGE_MAX] = s.range_m, s.min_range_m, s.max_range_m
    v[_RANGE_FOV], v[_RANGE_VAR] = s.field_of_view_rad, s.variance_m2
    return _RANGE.encode(v)


def range_from_cdr(data: bytes) -> RangeSample:
    """``range_from_msg`` of Range bytes, fast."""
    v = _RANGE.decode(data)
    return RangeSample(_stamp(v), v[_RANGE_R], v[_RANGE_MIN], v[_RANGE_MAX], v[_RANGE_FOV], v[_RANGE_VAR])


_MAG_T = _MAG.template(mag_to_msg(MagSample(0, _Z3)))
_MAG_FIELD = _MAG.span("magnetic_field")


def mag_to_cdr(s: MagSample) -> bytes:
    """``cdr.serialize(mag_to_msg(s))``, fast."""
    v = _MAG_T.copy()
    v[_HEADER_STAMP] = divmod(s.stamp_ns, _NS)
    v[_MAG_FIELD] = _seq(s.field_B)
    return _MAG.encode(v)


def mag_from_cdr(data: bytes) -> MagSample:
    """``mag_from_msg`` of MagneticField bytes, fast."""
    v = _MAG.decode(data)
    return MagSample(_stamp(v), np.array(v[_MAG_FIELD], dtype=np.float64))


def sample_to_cdr(s: SensorSample) -> bytes:
    """``cdr.serialize(sample_to_msg(s))`` of any sensor sample, fast."""
    kind = type(s)
    if kind is ImuSample:
        return imu_to_cdr(s)
    if kind is GpsSample:
        return gps_to_cdr(s)
    if kind is GpsVelocitySample:
        return gps_velocity_to_cdr(s)
    if kind is RangeSample:
        return range_to_cdr(s)
    if kind is MagSample:
        return mag_to_cdr(s)
    raise ValueError(f"not a sensor sample: {kind.__name__}")


_SYNC_T = _SYNC.template()  # frame_id ""
_SYNC_STEP = _SYNC.index("step")
_SYNC_COUNTS = slice(_SYNC.index("imu_count"), _SYNC.index("mag_count") + 1)
assert _SYNC.paths[_SYNC_COUNTS] == ["imu_count", "gps_count", "range_count", "mag_count"]


def sync_to_cdr(stamp: int, step: int, imu: int, gps: int, rng: int, mag: int) -> bytes:
    """``borea_msgs/LockstepSync`` bytes (end-of-step barrier with cumulative sample counts)."""
    v = _SYNC_T.copy()
    v[_HEADER_STAMP] = divmod(stamp, _NS)
    v[_SYNC_STEP] = step
    v[_SYNC_COUNTS] = imu, gps, rng, mag
    return _SYNC.encode(v)


def sync_from_cdr(data: bytes) -> tuple[int, tuple[int, int, int, int]]:
    """``(stamp_ns, (imu, gps, range, mag counts))`` of LockstepSync bytes."""
    v = _SYNC.decode(data)
    return _stamp(v), tuple(v[_SYNC_COUNTS])


def nav_odometry_cdr(e: sig.NavEstimate, cov=None) -> bytes:
    """``cdr.serialize(nav_odometry(e, cov))``, fast."""
    r = quat_to_matrix(np.asarray(e.orientation_wxyz))
    v_B = r.T @ np.asarray(e.velocity_m_s)
    if cov is None:
        return _odometry_cdr(e.stamp_ns, FRAME_BODY, e.position_m, e.orientation_wxyz, v_B,
                             e.angular_velocity_rad_s)
    return _odometry_cdr(e.stamp_ns, FRAME_BODY, e.position_m, e.orientation_wxyz, v_B,
                         e.angular_velocity_rad_s, cov.pose_row_major(), cov.twist_row_major(r))


_V3S_T = _V3S.template(Vector3Stamped(header=header(0, FRAME_LOCAL)))
_V3S_VECTOR = _V3S.span("vector")


def model_error_cdr(e: sig.NavEstimate) -> bytes:
    """``cdr.serialize(model_error_msg(e))``, fast."""
    v = _V3S_T.copy()
    v[_HEADER_STAMP] = divmod(e.stamp_ns, _NS)
    v[_V3S_VECTOR] = e.model_error_m
    return _V3S.encode(v)


def reference_odometry_cdr(g: sig.GuidanceState) -> bytes:
    """``cdr.serialize(reference_odometry(g))``, fast."""
    h = 0.5 * g.yaw_rad
    return _odometry_cdr(g.stamp_ns, FRAME_LOCAL, g.position_m, (math.cos(h), 0.0, 0.0, math.sin(h)),
                         g.velocity_m_s, (0.0, 0.0, 0.0))
