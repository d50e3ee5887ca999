"""Parameters of the MAVLink layer, loaded strictly from ``config/mavlink.yaml``.

One frozen dataclass per component (ids, link supervision, stream intervals, signing, time sync,
emulator), SI units in the field names; unknown keys, missing keys and out-of-range values raise
:class:`borea_sim.config.ConfigError` with a one-line message (see :mod:`borea_sim.config`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from borea_sim.config import config_dir, load_config, spec

__all__ = [
    "BatteryFailsafeParams",
    "EmulatorParams",
    "HwParams",
    "InputParams",
    "LinkParams",
    "MavlinkConfig",
    "NodeId",
    "PlausibilityLimits",
    "ServoOutputParams",
    "SigningParams",
    "StreamIntervals",
    "TimeSyncParams",
    "default_config_path",
    "load_mavlink_config",
]

@dataclass(frozen=True)
class NodeId:
    """A MAVLink (system id, component id) pair; component 0 means "any component" for a target."""

    system_id: int = spec(ge=1, le=255)
    component_id: int = spec(ge=0, le=255)


@dataclass(frozen=True)
class LinkParams:
    """GNC-side link supervision (see docs/mavlink.md, "Timeouts")."""

    heartbeat_period_s: float = spec(gt=0.0, le=10.0)
    heartbeat_timeout_s: float = spec(gt=0.0, le=60.0)
    imu_stale_timeout_s: float = spec(gt=0.0, le=10.0)
    own_stall_s: float = spec(gt=0.0, le=10.0)
    ack_timeout_s: float = spec(gt=0.0, le=10.0)
    ack_retries: int = spec(ge=0, le=10)
    control_rate_hz: float = spec(gt=0.0, le=1000.0)
    blind_descent_max_s: float = spec(gt=0.0, le=60.0)
    reacquire_gap_s: float = spec(gt=0.0, le=60.0)
    reacquire_settle_s: float = spec(ge=0.0, le=60.0)
    reconnect_period_s: float = spec(gt=0.0, le=60.0)
    open_timeout_s: float = spec(gt=0.0, le=60.0)
    max_messages_per_recv: int = spec(ge=1, le=100_000)
    max_rx_bytes_per_poll: int = spec(ge=280, le=16_777_216)
    max_datagram_bytes: int = spec(ge=280, le=65_535)
    max_frames_per_datagram: int = spec(ge=1, le=10_000)
    max_input_age_s: float = spec(gt=0.0, le=10.0)
    serial_default_baud: int = spec(ge=50, le=4_000_000)
    arm_link_wait_s: float = spec(ge=0.0, le=60.0)
    stream_retry_s: float = spec(gt=0.0, le=60.0)
    stream_retries: int = spec(ge=0, le=100)

    def __post_init__(self) -> None:
        if self.heartbeat_timeout_s <= self.heartbeat_period_s:
            raise ValueError(
                f"heartbeat_timeout_s ({self.heartbeat_timeout_s}) must exceed heartbeat_period_s "
                f"({self.heartbeat_period_s})")


#: The IMU messages the GNC flies on (docs/mavlink.md section 1, conversions in convert.py): HIGHRES_IMU
#: (SI floats, the Borea board's) and the int16 SCALED_IMU/2/3 (mG, mrad/s, mgauss) a stock ArduPilot streams.
ImuMessage = Literal["HIGHRES_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3"]


@dataclass(frozen=True)
class StreamIntervals:
    """Intervals requested from the vehicle with MAV_CMD_SET_MESSAGE_INTERVAL (511), seconds.

    ``imu_messages`` is the IMU stream in order of preference: the first is requested; one the vehicle
    denies (DENIED/UNSUPPORTED/FAILED) is replaced by the next (a stock ArduPilot of 2024 cannot stream
    HIGHRES_IMU and streams SCALED_IMU)."""

    imu_s: float = spec(gt=0.0, le=10.0)
    imu_messages: tuple[ImuMessage, ...] = spec()
    gps_raw_int_s: float = spec(gt=0.0, le=10.0)
    distance_sensor_s: float = spec(gt=0.0, le=10.0)
    battery_status_s: float = spec(gt=0.0, le=60.0)
    esc_telemetry_s: float = spec(gt=0.0, le=60.0)

    def __post_init__(self) -> None:
        if not self.imu_messages or len(set(self.imu_messages)) != len(self.imu_messages):
            raise ValueError("imu_messages: need one or more distinct IMU messages, got "
                             f"{list(self.imu_messages)}")

    def by_message_name(self) -> dict[str, float]:
        """``{MAVLink message name: interval_s}`` in the order the requests are sent (the first IMU)."""
        return {
            self.imu_messages[0]: self.imu_s,
            "GPS_RAW_INT": self.gps_raw_int_s,
            "DISTANCE_SENSOR": self.distance_sensor_s,
            "BATTERY_STATUS": self.battery_status_s,
            "ESC_TELEMETRY_1_TO_4": self.esc_telemetry_s,
        }

    def alternative(self, name: str) -> str | None:
        """The stream to ask for when the vehicle denies ``name`` (the next IMU message), or None."""
        if name in self.imu_messages:
            k = self.imu_messages.index(name)
            return self.imu_messages[k + 1] if k + 1 < len(self.imu_messages) else None
        return None


@dataclass(frozen=True)
class PlausibilityLimits:
    """Largest values a real sensor of the vehicle can report; a frame beyond them is rejected."""

    accel_max_m_s2: float = spec(gt=0.0, le=10_000.0)
    gyro_max_rad_s: float = spec(gt=0.0, le=1_000.0)
    mag_max_gauss: float = spec(gt=0.0, le=1_000.0)
    altitude_min_m: float = spec(ge=-10_000.0, le=0.0)
    altitude_max_m: float = spec(gt=0.0, le=100_000.0)
    battery_voltage_max_V: float = spec(gt=0.0, le=1_000.0)
    gnss_speed_max_m_s: float = spec(gt=0.0, le=10_000.0)
    dead_stream_warn_s: float = spec(gt=0.0, le=60.0)
    dead_stream_error_s: float = spec(gt=0.0, le=60.0)

    def __post_init__(self) -> None:
        if self.dead_stream_error_s <= self.dead_stream_warn_s:
            raise ValueError(f"dead_stream_error_s ({self.dead_stream_error_s}) must exceed "
                             f"dead_stream_warn_s ({self.dead_stream_warn_s})")


@dataclass(frozen=True)
class InputParams:
    """Which sensor instances the GNC flies on, and the GNSS accuracy fallback."""

    imu_id: int = spec(ge=0, le=255)
    distance_sensor_id: int = spec(ge=0, le=255)
    battery_id: int = spec(ge=0, le=255)
    gps_uere_m: float = spec(gt=0.0, le=100.0)


@dataclass(frozen=True)
class BatteryFailsafeParams:
    """BATTERY_STATUS thresholds of the battery failsafe (land = ``descend``)."""

    land_cell_voltage_V: float = spec(gt=0.0, le=5.0)
    land_remaining: float = spec(ge=0.0, le=1.0)
    debounce_s: float = spec(ge=0.0, le=60.0)


@dataclass(frozen=True)
class SigningParams:
    """MAVLink 2 signing (the key itself comes from a 32-byte file given on the command line)."""

    gnc_link_id: int = spec(ge=0, le=255)
    vehicle_link_id: int = spec(ge=0, le=255)
    timestamp_policy: Literal["wall_clock", "increment"]
    new_stream_window_s: float = spec(gt=0.0, le=3600.0)


@dataclass(frozen=True)
class TimeSyncParams:
    """Vehicle ``time_usec`` (boot time) → our ``stamp_ns`` (see :mod:`.timesync`)."""

    policy: Literal["first_sample_offset", "passthrough"]
    resync_threshold_s: float = spec(gt=0.0, le=3600.0)
    timesync_period_s: float = spec(gt=0.0, le=60.0)
    timesync_max_rtt_s: float = spec(gt=0.0, le=10.0)
    timesync_window: int = spec(ge=2, le=1000)
    max_drift_ppm: float = spec(ge=0.0, le=10_000.0)
    epoch_min_s: float = spec(gt=0.0)


@dataclass(frozen=True)
class ServoOutputParams:
    """SERVO_OUTPUT_RAW (#36) read as the board's applied outputs (a stock ArduPilot board,
    hardware/ardupilot/): Borea rotor k on servo ``first_channel + k - 1``, ``u = (pwm - min)/(max - min)``;
    the board flies its own fallback while an ArduPilot heartbeat reports ``ardupilot_fallback_mode``."""

    pwm_min_us: int = spec(ge=500, le=2500)
    pwm_max_us: int = spec(ge=500, le=2500)
    first_channel: int = spec(ge=1, le=13)
    ardupilot_fallback_mode: int = spec(ge=0, le=255)

    def __post_init__(self) -> None:
        if self.pwm_max_us <= self.pwm_min_us:
            raise ValueError(f"pwm_max_us ({self.pwm_max_us}) must exceed pwm_min_us ({self.pwm_min_us})")


@dataclass(frozen=True)
class EmulatorParams:
    """The vehicle side (Borea flight board emulator)."""

    heartbeat_period_s: float = spec(gt=0.0, le=10.0)
    battery_period_s: float = spec(gt=0.0, le=60.0)
    esc_period_s: float = spec(gt=0.0, le=60.0)
    actuator_output_period_s: float = spec(gt=0.0, le=60.0)
    battery_cells: int = spec(ge=1, le=10)
    esc_temperature_C: float = spec(ge=-40.0, le=150.0)
    gnc_heartbeat_timeout_s: float = spec(gt=0.0, le=60.0)
    realtime_max_lag_s: float = spec(gt=0.0, le=10.0)


@dataclass(frozen=True)
class HwParams:
    """``borea run hw``: ``home`` = ``first_fix`` (O at the first good GNSS fix, as PX4) or ``site``
    (O pinned to config/site.yaml)."""

    home: Literal["first_fix", "site"]


@dataclass(frozen=True)
class MavlinkConfig:
    """Everything in ``config/mavlink.yaml``."""

    gnc: NodeId
    vehicle: NodeId
    link: LinkParams
    streams: StreamIntervals
    plausibility: PlausibilityLimits
    inputs: InputParams
    battery: BatteryFailsafeParams
    signing: SigningParams
    time_sync: TimeSyncParams
    servo_outputs: ServoOutputParams
    emulator: EmulatorParams
    hw: HwParams

    def __post_init__(self) -> None:
        if self.gnc.component_id == 0:
            raise ValueError("gnc.component_id must be non-zero (it is our own id)")
        if self.vehicle.component_id == 0:
            raise ValueError("vehicle.component_id must be non-zero (the emulator sends with it)")
        if (self.gnc.system_id, self.gnc.component_id) == (self.vehicle.system_id, self.vehicle.component_id):
            raise ValueError("gnc and vehicle must have different (system_id, component_id)")


def default_config_path() -> Path:
    """``config/mavlink.yaml`` of the repository."""
    return config_dir() / "mavlink.yaml"


def load_mavlink_config(path: str | Path | None = None) -> MavlinkConfig:
    """Load :class:`MavlinkConfig` from ``path`` (default ``config/mavlink.yaml``).

    Raises
    ------
    ConfigError
        One line naming the file and key (unknown key, missing key, wrong type, out of range).
    """
    return load_config(MavlinkConfig, "mavlink.yaml", path)
