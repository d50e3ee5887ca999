"""PX4's direct-actuator offboard route, pure: which messages go to PX4 for a rotor command, and what PX4's
sensor and status topics mean for the GNC (docs/mavlink.md section 15).

PX4 flies offboard only while ``OffboardControlMode`` keeps arriving, and judges loss on that stream
alone (``COM_OF_LOSS_T``): a heartbeat sent on a timer would keep PX4 in offboard on a held motor
command after the GNC died. So here the heartbeat *is* the command stream: every **fresh** rotor command
gives exactly one ``OffboardControlMode`` (``direct_actuator``) and one ``ActuatorMotors``, and nothing
else ever does. A command is fresh when it is armed, finite, stamped newer than the last one forwarded
and not older than ``command_timeout_s`` on arrival (config/px4.yaml: the Borea board's 0.15 s). When
the GNC stops, both streams stop together and PX4's own loss timeout (set to the same 0.15 s) starts its
failsafe.

Frames: PX4's ``SensorCombined`` is body FRD (SI units), the GNC's ``ImuSample`` body FLU: converted by
:mod:`borea_ros.mavlink.frames_ned`, the project's one FRD↔FLU conversion. Times: PX4 stamps in µs
since its boot; the bridge maps them onto its clock with :class:`borea_ros.mavlink.timesync.TimeSync`
(the MAVLink path's minimum-offset filter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_msgs_schema.idl.px4_msgs import (
    ActuatorMotors,
    OffboardControlMode,
    SensorCombined,
    VehicleCommand,
    VehicleStatus,
)
from borea_ros.mavlink.frames_ned import frd_to_flu
from borea_sim.signals import ImuSample, RotorCommand

from .config import Px4Params

__all__ = ["NUM_CONTROLS", "OffboardGate", "arm_command", "imu_from_sensor_combined", "motors_from_rotors",
           "offboard_mode", "px4_armed", "px4_in_offboard", "set_offboard_command"]

NUM_CONTROLS = 12                  # ActuatorMotors.control length (PX4's NUM_CONTROLS)
NS_PER_US = 1_000
MAV_CMD_DO_SET_MODE = 176          # VehicleCommand.VEHICLE_CMD_DO_SET_MODE (MAVLink common.xml)
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6  # PX4's px4_custom_mode.h main mode numbers
FORCE_MAGIC = 21196                # MAV_CMD 400 param2: disarm in flight (common.xml)
AUTOPILOT_COMPONENT = 1            # MAV_COMP_ID_AUTOPILOT1


def offboard_mode(timestamp_us: int) -> OffboardControlMode:
    """The offboard heartbeat for per-motor commands: ``direct_actuator`` only."""
    return OffboardControlMode(timestamp=timestamp_us, direct_actuator=True)


def motors_from_rotors(cmd: RotorCommand, params: Px4Params, timestamp_us: int) -> ActuatorMotors:
    """Borea rotor k's command ``normalized[k-1]`` (0..1, eq. 6) → ``control[motor_of_rotor[k-1] - 1]``;
    the unused outputs NaN (PX4: "motor stopped")."""
    control = [math.nan] * NUM_CONTROLS
    for k, motor in enumerate(params.motor_of_rotor):
        control[motor - 1] = float(np.clip(cmd.normalized[k], 0.0, 1.0))
    stamp_us = max(0, int(cmd.stamp_ns) // NS_PER_US)
    return ActuatorMotors(timestamp=timestamp_us, timestamp_sample=stamp_us, reversible_flags=0,
                          control=control)


@dataclass
class OffboardGate:
    """Decides which rotor commands reach PX4 (see the module docstring). Counters for /borea/status."""

    params: Px4Params
    last_stamp_ns: int | None = None
    forwarded: int = 0
    stale: int = 0
    refused: int = 0

    def on_command(self, cmd: RotorCommand, now_ns: int) -> tuple[OffboardControlMode, ActuatorMotors] | None:
        """The pair to publish for ``cmd`` received at ``now_ns`` (our clock, as its stamp), or None."""
        if not cmd.armed or not np.all(np.isfinite(cmd.normalized)) or len(cmd.normalized) != 4:
            self.refused += 1
            return None
        timeout_ns = int(self.params.command_timeout_s * 1e9)
        if (self.last_stamp_ns is not None and cmd.stamp_ns <= self.last_stamp_ns) or \
                now_ns - cmd.stamp_ns > timeout_ns:
            self.stale += 1
            return None
        self.last_stamp_ns = int(cmd.stamp_ns)
        self.forwarded += 1
        ts = now_ns // NS_PER_US
        return offboard_mode(ts), motors_from_rotors(cmd, self.params, ts)


def _command(params: Px4Params, command: int, timestamp_us: int, param1: float, param2: float = 0.0,
             confirmation: int = 0) -> VehicleCommand:
    return VehicleCommand(timestamp=timestamp_us, param1=float(param1), param2=float(param2), command=command,
                          target_system=params.target_system, target_component=AUTOPILOT_COMPONENT,
                          source_system=params.source_system, source_component=params.source_component,
                          confirmation=confirmation, from_external=True)


def arm_command(params: Px4Params, arm: bool, timestamp_us: int, force: bool = False,
                confirmation: int = 0) -> VehicleCommand:
    """MAV_CMD_COMPONENT_ARM_DISARM as a ``VehicleCommand`` (``force``: disarm in flight)."""
    return _command(params, MAV_CMD_COMPONENT_ARM_DISARM, timestamp_us, 1.0 if arm else 0.0,
                    FORCE_MAGIC if force else 0.0, confirmation)


def set_offboard_command(params: Px4Params, timestamp_us: int) -> VehicleCommand:
    """MAV_CMD_DO_SET_MODE to PX4's offboard mode (PX4 accepts it only while the heartbeat flows)."""
    return _command(params, MAV_CMD_DO_SET_MODE, timestamp_us, MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                    PX4_CUSTOM_MAIN_MODE_OFFBOARD)


def imu_from_sensor_combined(msg: SensorCombined, stamp_ns: int) -> ImuSample | None:
    """PX4's ``SensorCombined`` (FRD, SI) → ``ImuSample`` (FLU); None if the accelerometer is marked
    invalid or a value is not finite."""
    if msg.accelerometer_timestamp_relative == SensorCombined.RELATIVE_TIMESTAMP_INVALID:
        return None
    acc = np.asarray(msg.accelerometer_m_s2, dtype=float)
    gyr = np.asarray(msg.gyro_rad, dtype=float)
    if acc.shape != (3,) or gyr.shape != (3,) or not (np.all(np.isfinite(acc)) and np.all(np.isfinite(gyr))):
        return None
    return ImuSample(stamp_ns=stamp_ns, accel_B=frd_to_flu(acc), gyro_B=frd_to_flu(gyr))


def px4_armed(status: VehicleStatus) -> bool:
    return int(status.arming_state) == VehicleStatus.ARMING_STATE_ARMED


def px4_in_offboard(status: VehicleStatus) -> bool:
    return int(status.nav_state) == VehicleStatus.NAVIGATION_STATE_OFFBOARD
