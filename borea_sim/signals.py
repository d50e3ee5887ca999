"""The signals exchanged between plant, sensors, navigation, guidance and control.

These frozen dataclasses are exactly what the ROS nodes carry in their messages: the batch simulator
passes them by reference, the node graph serialises them to the matching ROS message and back. Time
is an integer nanosecond stamp (``stamp_ns``) so batch and graph compare bit for bit; the simulation
clock is ``step * plant_dt_ns``.

Frames: L = ENU (origin O), B = FLU; quaternions ``(w, x, y, z)`` body-to-L (see :mod:`frames`).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from typing import Any, TypeVar

from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec

__all__ = [
    "ENVELOPE_EXCEEDED",
    "ENVELOPE_OK",
    "ENVELOPE_TILT_LIMITED",
    "NS_PER_S",
    "PHASE_HOLD",
    "PHASE_IDLE",
    "PHASE_MANOEUVRE",
    "TRUTH_ROW",
    "EmcCommand",
    "GpsSample",
    "GpsVelocitySample",
    "GuidanceState",
    "ImuSample",
    "MagSample",
    "NavEstimate",
    "RangeSample",
    "RotorCommand",
    "SensorSample",
    "Truth",
    "ns_to_s",
    "s_to_ns",
]

NS_PER_S = 1_000_000_000
_C = TypeVar("_C", bound=type)


def _direct_init(cls: _C) -> _C:
    """Give the frozen slots dataclass ``cls`` an ``__init__`` that stores each field through its slot.

    The dataclass ``__init__`` of a frozen class stores each field with ``object.__setattr__`` (its own
    ``__setattr__`` raises); calling the slots' descriptors directly stores the same values in half the
    time, and signals are built several times per control step. Same parameters and defaults; the class
    is otherwise unchanged (immutable, ``==``, ``hash``, ``repr``, pickling, ``dataclasses.replace``).
    """
    ns: dict[str, Any] = {}
    params, body = [], []
    for f in fields(cls):
        if f.default_factory is not MISSING or not f.init:
            raise TypeError(f"{cls.__name__}.{f.name}: _direct_init takes plain fields and defaults only")
        ns[f"_set_{f.name}"] = getattr(cls, f.name).__set__
        if f.default is MISSING:
            params.append(f.name)
        else:
            ns[f"_default_{f.name}"] = f.default
            params.append(f"{f.name}=_default_{f.name}")
        body.append(f"    _set_{f.name}(self, {f.name})")
    exec(f"def __init__(self, {', '.join(params)}):\n" + "\n".join(body), ns)  # as dataclasses does
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__doc__ = cls.__init__.__doc__
    cls.__init__ = init  # type: ignore[misc]
    return cls


def s_to_ns(t_s: float) -> int:
    """Seconds → integer nanoseconds (rounded)."""
    return round(t_s * NS_PER_S)


def ns_to_s(t_ns: int) -> float:
    """Integer nanoseconds → seconds."""
    return t_ns / NS_PER_S


@_direct_init
@dataclass(frozen=True, slots=True)
class Truth:
    """The plant's true state at ``stamp_ns``, with the quantities sensors need.

    Attributes
    ----------
    position_L, velocity_L : (3,) m, m/s in L.
    quat_LB : (4,) body-to-L unit quaternion (w, x, y, z).
    omega_B : (3,) body angular rate, rad/s.
    rotor_speed : (4,) rotor speeds, rad/s (non-negative magnitudes).
    rotor_thrust : (4,) rotor thrusts f_k = c ω_k², N.
    specific_force_B : (3,) non-gravitational acceleration in B, m/s² (what an ideal accelerometer
        reads: +g up when resting on the ground).
    wind_L : (3,) wind velocity in L, m/s.
    on_ground : bool, the ground contact is active.
    """

    stamp_ns: int
    position_L: Vec
    velocity_L: Vec
    quat_LB: Vec
    omega_B: Vec
    rotor_speed: Vec
    rotor_thrust: Vec
    specific_force_B: Vec
    wind_L: Vec
    on_ground: bool

#: :class:`Truth` packed in one float64 row, its fields in the same order (the plant's kernels write it; the
#: batch loop, the sensors and the flight log read it; ``on_ground`` as 1.0 / 0.0)
TRUTH_ROW = Layout("TruthRow", position_L=3, velocity_L=3, quat_LB=4, omega_B=3, rotor_speed=4,
                   rotor_thrust=4, specific_force_B=3, wind_L=3, on_ground=1)


@_direct_init
@dataclass(frozen=True, slots=True)
class ImuSample:
    """Accelerometer (specific force, m/s², B) and gyro (rad/s, B) at ``stamp_ns``."""

    stamp_ns: int
    accel_B: Vec
    gyro_B: Vec


@_direct_init
@dataclass(frozen=True, slots=True)
class GpsSample:
    """A GNSS fix, valid at ``stamp_ns`` (the receiver's time of validity; it is delivered later).

    ``status`` follows sensor_msgs/NavSatStatus: -1 no fix, 0 fix, 1 SBAS, 2 GBAS/RTK.
    ``h_std_m`` / ``v_std_m`` are the 1-σ horizontal/vertical accuracies reported by the receiver.
    """

    stamp_ns: int
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    status: int
    h_std_m: float
    v_std_m: float


@_direct_init
@dataclass(frozen=True, slots=True)
class RangeSample:
    """Down-looking ultrasound range (m) along the beam axis at ``stamp_ns``.

    ``range_m`` is +inf above ``max_range_m`` and -inf below ``min_range_m`` (REP-117 convention);
    it is already quantised to float32 as sensor_msgs/Range carries it.
    """

    stamp_ns: int
    range_m: float
    min_range_m: float
    max_range_m: float
    field_of_view_rad: float
    variance_m2: float

    @property
    def valid(self) -> bool:
        return self.min_range_m <= self.range_m <= self.max_range_m


@_direct_init
@dataclass(frozen=True, slots=True)
class MagSample:
    """Magnetometer reading in B, tesla, at ``stamp_ns``."""

    stamp_ns: int
    field_B: Vec


@_direct_init
@dataclass(frozen=True, slots=True)
class GpsVelocitySample:
    """A GNSS (Doppler) velocity, valid at ``stamp_ns`` like the fix of the same epoch (delivered with it).

    ``velocity_L_m_s`` is ENU (frame L, m/s); ``h_std_m_s`` / ``v_std_m_s`` the 1-σ per-axis accuracies of
    the horizontal and vertical components. A receiver that reports no vertical velocity (MAVLink
    GPS_RAW_INT: ground speed and course only) gives ``velocity_L_m_s[2] = 0`` with ``v_std_m_s = inf``.
    """

    stamp_ns: int
    velocity_L_m_s: tuple[float, float, float]
    h_std_m_s: float
    v_std_m_s: float


SensorSample = ImuSample | GpsSample | GpsVelocitySample | RangeSample | MagSample


@_direct_init
@dataclass(frozen=True, slots=True)
class RotorCommand:
    """What control sends to the motor controllers (custom message borea_msgs/RotorCommand).

    ``speed_rad_s`` is the rotor speed the command aims at; ``normalized`` is the ESC command in
    [0, 1] (command voltage over the maximum voltage, eq. 6); rotors turn only when ``armed``.
    """

    stamp_ns: int
    speed_rad_s: Vec
    normalized: Vec
    armed: bool


@_direct_init
@dataclass(frozen=True, slots=True)
class EmcCommand:
    """The commands that drive the embedded models (control → navigation; borea_msgs/EmcCommand).

    ``thrust_accel_m_s2`` is ``a(i)`` of (12)/(17) (α = a T²), exactly 0 when the rotors are idle on the
    ground (the vehicle rests; navigation then calibrates the gyro bias); ``u_z_m_s2`` the net vertical
    acceleration command of (15) (gravity excluded; 0 at rest, the ground carries the weight);
    ``u_tilt_1_s2`` the tilt accelerations ``q̈`` of the paper's x, y axes (16); ``u_yaw_rad_s2`` the spin
    acceleration.
    """

    stamp_ns: int
    thrust_accel_m_s2: float
    u_z_m_s2: float
    u_tilt_1_s2: tuple[float, float]
    u_yaw_rad_s2: float


@_direct_init
@dataclass(frozen=True, slots=True)
class NavEstimate:
    """Navigation output at ``stamp_ns`` (borea_msgs/NavState), physical units, frame L unless noted.

    Tilt, tilt rate and tilt disturbance are the paper's horizontal axes (eq. 10/11: ``x = −r_y``,
    ``y = r_x``); ``accel_disturbance_m_s2`` is in L; ``model_error_m`` is eq. (23) per L axis.
    """

    stamp_ns: int
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]
    accel_disturbance_m_s2: tuple[float, float, float]
    tilt: tuple[float, float]
    tilt_rate_1_s: tuple[float, float]
    tilt_disturbance_1_s2: tuple[float, float]
    yaw_rad: float
    yaw_rate_rad_s: float
    yaw_disturbance_rad_s2: float
    orientation_wxyz: tuple[float, float, float, float]
    angular_velocity_rad_s: tuple[float, float, float]
    model_error_m: tuple[float, float, float]
    valid: bool
    #: the pre-flight alignment at rest is complete (gyro bias, level and heading estimated; docs/gnc.md
    #: "Pre-flight alignment"): take-off is allowed only once this is true
    aligned: bool = False


PHASE_HOLD = 0
PHASE_MANOEUVRE = 1
PHASE_IDLE = 2

#: wind-envelope status (``GuidanceState.envelope``; docs/gnc.md §7): inside the envelope;
ENVELOPE_OK = 0
#: the estimated wind uses most of the tilt authority: tracking degrades, the vehicle still holds;
ENVELOPE_TILT_LIMITED = 1
#: the wind exceeds what the tilt limit can balance: holding the tilt limit, drifting, landing.
ENVELOPE_EXCEEDED = 2


@_direct_init
@dataclass(frozen=True, slots=True)
class GuidanceState:
    """Guidance reference at ``stamp_ns`` (borea_msgs/GuidanceState), frame L.

    ``phase_*`` is :data:`PHASE_HOLD`, :data:`PHASE_MANOEUVRE` or :data:`PHASE_IDLE` (landed, motors
    idle: before the first setpoint and after landing). ``envelope`` is :data:`ENVELOPE_OK`,
    :data:`ENVELOPE_TILT_LIMITED` or :data:`ENVELOPE_EXCEEDED` (the wind-envelope monitor).
    """

    stamp_ns: int
    position_m: tuple[float, float, float]
    velocity_m_s: tuple[float, float, float]
    acceleration_m_s2: tuple[float, float, float]
    jerk_m_s3: tuple[float, float, float]
    snap_m_s4: tuple[float, float, float]
    yaw_rad: float
    target_m: tuple[float, float, float]
    phase_horizontal: int
    phase_vertical: int
    manoeuvre_time_s: float
    envelope: int = ENVELOPE_OK
