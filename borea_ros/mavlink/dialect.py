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
MSG_ID = {
    "HEARTBEAT": mavlink2.MAVLINK_MSG_ID_HEARTBEAT,                                # 0
    "GPS_RAW_INT": mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT,                            # 24
    "COMMAND_LONG": mavlink2.MAVLINK_MSG_ID_COMMAND_LONG,                          # 76
    "COMMAND_ACK": mavlink2.MAVLINK_MSG_ID_COMMAND_ACK,                            # 77
    "HIGHRES_IMU": mavlink2.MAVLINK_MSG_ID_HIGHRES_IMU,                            # 105
    "HIL_SENSOR": mavlink2.MAVLINK_MSG_ID_HIL_SENSOR,                              # 107
    "HIL_GPS": mavlink2.MAVLINK_MSG_ID_HIL_GPS,                                    # 113
    "DISTANCE_SENSOR": mavlink2.MAVLINK_MSG_ID_DISTANCE_SENSOR,                    # 132
    "SET_ACTUATOR_CONTROL_TARGET": mavlink2.MAVLINK_MSG_ID_SET_ACTUATOR_CONTROL_TARGET,  # 139
    "BATTERY_STATUS": mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS,                      # 147
    "ACTUATOR_OUTPUT_STATUS": mavlink2.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,      # 375
    "ESC_TELEMETRY_1_TO_4": mavlink2.MAVLINK_MSG_ID_ESC_TELEMETRY_1_TO_4,          # 11030
}
