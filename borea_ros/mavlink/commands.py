"""HEARTBEAT, COMMAND_LONG and COMMAND_ACK builders for both ends of the Borea contract.

* GNC heartbeat: ``MAV_TYPE_ONBOARD_CONTROLLER`` / ``MAV_AUTOPILOT_INVALID`` — the Borea GNC is an
  onboard controller of the same system (component 191), not a ground station: a GCS heartbeat would
  make routers and ground stations treat it as an operator console, and it is not an autopilot itself.
* Vehicle heartbeat: ``MAV_TYPE_QUADROTOR`` / ``MAV_AUTOPILOT_GENERIC``, ``base_mode`` bit 128
  (``MAV_MODE_FLAG_SAFETY_ARMED``) when armed, ``custom_mode`` bit 0 (``CUSTOM_MODE_FALLBACK``) while
  the board flies its own fallback.
"""

from __future__ import annotations

from typing import Any

from .config import NodeId
from .dialect import (
    ARM_DISARM_FORCE,
    CUSTOM_MODE_FALLBACK,
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_MODE_FLAG_SAFETY_ARMED,
)
from .dialect import mavlink2 as m

__all__ = [
    "arm_disarm_command", "command_ack", "gnc_heartbeat", "heartbeat_armed", "heartbeat_fallback",
    "message_interval_command",
    "vehicle_heartbeat",
]

US_PER_S = 1_000_000


def gnc_heartbeat() -> Any:
    """The GNC's 1 Hz heartbeat."""
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0,
                                       m.MAV_STATE_ACTIVE, 3)


def vehicle_heartbeat(armed: bool, fallback: bool = False) -> Any:
    """The vehicle's 1 Hz heartbeat, armed flag in ``base_mode`` bit 128; while the board flies its own
    fallback (command loss) ``custom_mode`` bit 0 and ``system_status`` CRITICAL, else ACTIVE (armed) /
    STANDBY."""
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    state = m.MAV_STATE_ACTIVE if armed else m.MAV_STATE_STANDBY
    custom = 0
    if armed and fallback:
        state = m.MAV_STATE_CRITICAL
        custom = CUSTOM_MODE_FALLBACK
    return m.MAVLink_heartbeat_message(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_GENERIC, base, custom, state, 3)


def heartbeat_armed(msg: Any) -> bool:
    """Armed flag of a HEARTBEAT (``base_mode & MAV_MODE_FLAG_SAFETY_ARMED``)."""
    return bool(int(msg.base_mode) & MAV_MODE_FLAG_SAFETY_ARMED)


def heartbeat_fallback(msg: Any) -> bool:
    """The board flies its own fallback: ``custom_mode`` bit 0 of a HEARTBEAT with
    ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`` (docs/mavlink.md section 1b)."""
    return bool(int(msg.base_mode) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                and int(msg.custom_mode) & CUSTOM_MODE_FALLBACK)


def arm_disarm_command(arm: bool, target: NodeId, confirmation: int, force: bool = False) -> Any:
    """COMMAND_LONG MAV_CMD_COMPONENT_ARM_DISARM (400): param1 = 1 arm, 0 disarm; param2 = 21196 forces
    it (the board then disarms even in flight)."""
    return m.MAVLink_command_long_message(target.system_id, target.component_id, MAV_CMD_COMPONENT_ARM_DISARM,
                                          confirmation % 256, 1.0 if arm else 0.0,
                                          ARM_DISARM_FORCE if force else 0.0, 0, 0, 0, 0, 0)


def message_interval_command(message_id: int, interval_s: float, target: NodeId,
                             confirmation: int = 0) -> Any:
    """COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL (511): param1 message id, param2 interval µs."""
    return m.MAVLink_command_long_message(target.system_id, target.component_id, MAV_CMD_SET_MESSAGE_INTERVAL,
                                          confirmation % 256, float(message_id),
                                          float(round(interval_s * US_PER_S)), 0, 0, 0, 0, 0)


def command_ack(command: int, result: int, requester: NodeId) -> Any:
    """COMMAND_ACK addressed to the requester."""
    return m.MAVLink_command_ack_message(command, result, 0, 0, requester.system_id, requester.component_id)
