"""DDS mirrors of the custom interface package ``borea_msgs`` (``borea_msgs_schema/borea_msgs/msg``).

The ``.msg`` files are the definition; these classes mirror them field for field and a test
(``tests/test_msg_files.py``) parses the ``.msg`` files and checks names, types, order, constants and
bytes. See the ``.msg`` files for units, frames and the paper equations behind each field.
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from borea_msgs_schema.idl._defaults import zeros
from borea_msgs_schema.idl.std_msgs import Header

__all__ = ["ArmCommand", "EmcCommand", "EscTelemetry", "Failsafe", "GuidanceState", "LockstepSync",
           "NavState", "PlantTruth", "PlantTruthBatch", "RotorCommand"]


@dataclass
class RotorCommand(IdlStruct, typename="borea_msgs::msg::dds_::RotorCommand_"):
    """``borea_msgs/msg/RotorCommand``: rotor speeds (rad/s) and ESC commands in [0, 1] (eq. 6)."""

    header: Header = field(default_factory=Header)
    speed_rad_s: t.array[t.float64, 4] = field(default_factory=zeros(4))
    normalized: t.array[t.float64, 4] = field(default_factory=zeros(4))
    armed: bool = False


@dataclass
class EmcCommand(IdlStruct, typename="borea_msgs::msg::dds_::EmcCommand_"):
    """``borea_msgs/msg/EmcCommand``: a (eq. 12), u_z (eq. 15), tilt (eq. 16) and yaw commands."""

    header: Header = field(default_factory=Header)
    thrust_accel_m_s2: t.float64 = 0.0
    u_z_m_s2: t.float64 = 0.0
    u_tilt_1_s2: t.array[t.float64, 2] = field(default_factory=zeros(2))
    u_yaw_rad_s2: t.float64 = 0.0


@dataclass
class NavState(IdlStruct, typename="borea_msgs::msg::dds_::NavState_"):
    """``borea_msgs/msg/NavState``: the EMC state predictors' output (eq. 23-26)."""

    header: Header = field(default_factory=Header)
    position_m: t.array[t.float64, 3] = field(default_factory=zeros(3))
    velocity_m_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    accel_disturbance_m_s2: t.array[t.float64, 3] = field(default_factory=zeros(3))
    tilt: t.array[t.float64, 2] = field(default_factory=zeros(2))
    tilt_rate_1_s: t.array[t.float64, 2] = field(default_factory=zeros(2))
    tilt_disturbance_1_s2: t.array[t.float64, 2] = field(default_factory=zeros(2))
    yaw_rad: t.float64 = 0.0
    yaw_rate_rad_s: t.float64 = 0.0
    yaw_disturbance_rad_s2: t.float64 = 0.0
    orientation_wxyz: t.array[t.float64, 4] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    angular_velocity_rad_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    model_error_m: t.array[t.float64, 3] = field(default_factory=zeros(3))
    valid: bool = False


@dataclass
class GuidanceState(IdlStruct, typename="borea_msgs::msg::dds_::GuidanceState_"):
    """``borea_msgs/msg/GuidanceState``: reference state and derivatives up to snap (eq. 18-22)."""

    PHASE_HOLD = 0
    PHASE_MANOEUVRE = 1
    PHASE_IDLE = 2

    header: Header = field(default_factory=Header)
    position_m: t.array[t.float64, 3] = field(default_factory=zeros(3))
    velocity_m_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    acceleration_m_s2: t.array[t.float64, 3] = field(default_factory=zeros(3))
    jerk_m_s3: t.array[t.float64, 3] = field(default_factory=zeros(3))
    snap_m_s4: t.array[t.float64, 3] = field(default_factory=zeros(3))
    yaw_rad: t.float64 = 0.0
    target_m: t.array[t.float64, 3] = field(default_factory=zeros(3))
    phase_horizontal: t.uint8 = 0
    phase_vertical: t.uint8 = 0
    manoeuvre_time_s: t.float64 = 0.0


@dataclass
class EscTelemetry(IdlStruct, typename="borea_msgs::msg::dds_::EscTelemetry_"):
    """``borea_msgs/msg/EscTelemetry``: per-rotor rpm, V, A, °C and the ESC telemetry counter."""

    header: Header = field(default_factory=Header)
    rpm: t.array[t.float64, 4] = field(default_factory=zeros(4))
    voltage_v: t.array[t.float64, 4] = field(default_factory=zeros(4))
    current_a: t.array[t.float64, 4] = field(default_factory=zeros(4))
    temperature_c: t.array[t.float64, 4] = field(default_factory=zeros(4))
    count: t.uint32 = 0


@dataclass
class ArmCommand(IdlStruct, typename="borea_msgs::msg::dds_::ArmCommand_"):
    """``borea_msgs/msg/ArmCommand``: arm (True) / disarm request with the requester's id."""

    header: Header = field(default_factory=Header)
    arm: bool = False
    request_id: t.uint32 = 0
    force: bool = False


@dataclass
class Failsafe(IdlStruct, typename="borea_msgs::msg::dds_::Failsafe_"):
    """``borea_msgs/msg/Failsafe``: the bridge's link failsafe (NONE, CUT, DESCEND) and why."""

    MODE_NONE = 0
    MODE_CUT = 1
    MODE_DESCEND = 2

    header: Header = field(default_factory=Header)
    mode: t.uint8 = 0
    reason: str = ""


@dataclass
class LockstepSync(IdlStruct, typename="borea_msgs::msg::dds_::LockstepSync_"):
    """``borea_msgs/msg/LockstepSync``: end-of-step barrier with cumulative per-topic counts."""

    header: Header = field(default_factory=Header)
    step: t.uint64 = 0
    imu_count: t.uint32 = 0
    gps_count: t.uint32 = 0
    range_count: t.uint32 = 0
    mag_count: t.uint32 = 0


@dataclass
class PlantTruth(IdlStruct, typename="borea_msgs::msg::dds_::PlantTruth_"):
    """``borea_msgs/msg/PlantTruth``: every field of ``borea_sim.signals.Truth`` (simulator only)."""

    header: Header = field(default_factory=Header)
    position_m: t.array[t.float64, 3] = field(default_factory=zeros(3))
    velocity_m_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    quaternion_wxyz: t.array[t.float64, 4] = field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])
    omega_rad_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    rotor_speed_rad_s: t.array[t.float64, 4] = field(default_factory=zeros(4))
    rotor_thrust_n: t.array[t.float64, 4] = field(default_factory=zeros(4))
    specific_force_m_s2: t.array[t.float64, 3] = field(default_factory=zeros(3))
    wind_m_s: t.array[t.float64, 3] = field(default_factory=zeros(3))
    on_ground: bool = False


@dataclass
class PlantTruthBatch(IdlStruct, typename="borea_msgs::msg::dds_::PlantTruthBatch_"):
    """``borea_msgs/msg/PlantTruthBatch``: the PlantTruths of one lockstep control tick (simulator only)."""

    header: Header = field(default_factory=Header)
    truths: t.sequence[PlantTruth] = field(default_factory=list)
