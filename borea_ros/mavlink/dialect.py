"""The one MAVLink dialect module used by Borea, and the protocol constants we rely on.

We use pymavlink's generated **MAVLink 2.0 ``ardupilotmega``** dialect. It contains ``common`` (every
message of the contract except one) and adds ``ESC_TELEMETRY_1_TO_4`` (#11030), the per-ESC telemetry the
Borea motor controllers report. It is also the dialect MAVProxy loads by default, so a router in between
parses every frame we send. The module is imported directly (not through ``mavutil.set_dialect``), so
the wire version does not depend on the ``MAVLINK20`` environment variable.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

__all__ = [
    "ARM_DISARM_FORCE",
    "BOARD_OUTPUTS_FALLBACK",
    "CUSTOM_MODE_FALLBACK",
    "MAV_CMD_COMPONENT_ARM_DISARM",
    "MAV_CMD_SET_MESSAGE_INTERVAL",
    "MAV_MODE_FLAG_SAFETY_ARMED",
    "MAX_FRAME_LEN",
    "MSG_ID",
    "MAVError",
    "MAVLinkMessage",
    "mavlink2",
]

MAVError = mavlink2.MAVError
MAVLinkMessage = mavlink2.MAVLink_message

MAV_CMD_COMPONENT_ARM_DISARM = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM  # 400
MAV_CMD_SET_MESSAGE_INTERVAL = mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
MAV_MODE_FLAG_SAFETY_ARMED = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED  # 128
#: MAV_CMD_COMPONENT_ARM_DISARM param2 that forces the request (common.xml: "21196: force
#: arming/disarming, e.g. allow arming to override preflight checks and disarming in flight").
ARM_DISARM_FORCE = 21196.0
#: Borea board mode (private, docs/mavlink.md section 1b): HEARTBEAT ``custom_mode`` bit 0 and
#: ACTUATOR_OUTPUT_STATUS ``active`` bit 31 set while the board flies its own fallback (command loss),
#: i.e. while the outputs it applies are not the GNC's.
CUSTOM_MODE_FALLBACK = 1
BOARD_OUTPUTS_FALLBACK = 1 << 31

#: Start-of-frame markers and frame geometry (MAVLink 2 wire format).
STX_V1 = 0xFE
STX_V2 = 0xFD
HEADER_LEN_V1 = 6
HEADER_LEN_V2 = 10
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME_LEN = HEADER_LEN_V2 + 255 + CRC_LEN + SIGNATURE_LEN  # 280

#: Message ids of the contract (all exist in pymavlink 2.4.50's v20 ardupilotmega).
MSG_ID: dict[str, int] = {
    name: getattr(mavlink2, f"MAVLINK_MSG_ID_{name}")
    for name in ("HEARTBEAT", "GPS_RAW_INT", "SCALED_IMU", "COMMAND_LONG", "COMMAND_ACK",  # 0, 24, 26, 76, 77
                 "SCALED_IMU2", "SCALED_IMU3",                                         # 116, 129
                 "HIGHRES_IMU", "HIL_SENSOR", "HIL_GPS", "DISTANCE_SENSOR",           # 105, 107, 113, 132
                 "SET_ACTUATOR_CONTROL_TARGET", "BATTERY_STATUS",                      # 139, 147
                 "ACTUATOR_OUTPUT_STATUS", "ESC_TELEMETRY_1_TO_4")                     # 375, 11030
}
