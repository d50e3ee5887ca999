"""px4_bridge node: PX4 as the Borea board over its stock uXRCE-DDS offboard route (``direct_actuator``).

A thin shell around :mod:`borea_ros.px4.offboard` (the rules) and config/px4.yaml (the numbers):

* /borea/cmd/rotors → for each **fresh** command exactly one ``OffboardControlMode`` (direct_actuator)
  and one ``ActuatorMotors`` on PX4's ``/fmu/in/offboard_control_mode`` and ``/fmu/in/actuator_motors``;
  nothing is sent on a timer, so when the GNC stops both streams stop together and PX4's
  ``COM_OF_LOSS_T`` (0.15 s, hardware/px4/borea.params) starts PX4's failsafe;
* /borea/cmd/arm → ``VehicleCommand`` ARM_DISARM on ``/fmu/in/vehicle_command``, answered on
  /borea/status (``arm_request_id``, ``arm_result`` acked) once ``vehicle_status`` shows the state asked
  for (no timeout here: ``borea arm`` gives up after its own); while armed and the commands flow, one
  DO_SET_MODE offboard (PX4 accepts it only once the offboard stream flows);
* ``/fmu/out/sensor_combined`` → /borea/imu (FRD → FLU, PX4's boot-time stamps mapped onto our clock);
  ``/fmu/out/vehicle_status`` → armed / offboard / failsafe on /borea/status.

Not carried (PX4's default DDS topic set has no magnetometer, range or ESC topic, and SensorGps'
layout changed between releases; docs/mavlink.md section 15): /borea/mag, /borea/range, /borea/gps/fix.
"""

from __future__ import annotations

import sys
import threading
import time

from borea_msgs_schema.px4 import px4_topic
from borea_ros import convert
from borea_ros.mavlink.timesync import TimeSync
from borea_ros.node import BoreaNode, run_node
from borea_ros.params import NodeParams
from borea_ros.px4.config import load_px4_config
from borea_ros.px4.offboard import (
    OffboardGate,
    arm_command,
    imu_from_sensor_combined,
    px4_armed,
    px4_in_offboard,
    set_offboard_command,
)

NS_PER_US = 1_000
RESYNC_NS = 500_000_000      # a PX4 stamp 0.5 s off our receive time re-derives the offset (as on MAVLink)


class Px4BridgeNode(BoreaNode):
    params_type = NodeParams
    hardware_id = "px4"

    def __init__(self, name, backend, params) -> None:
        super().__init__(name, backend, params)
        self.cfg = load_px4_config(params.config_path() / "px4.yaml")
        self.gate = OffboardGate(self.cfg)
        self.lock = threading.Lock()
        ns = self.cfg.namespace
        self.p_mode = backend.create_publisher(px4_topic("offboard_control_mode", ns))
        self.p_motors = backend.create_publisher(px4_topic("actuator_motors", ns))
        self.p_command = backend.create_publisher(px4_topic("vehicle_command", ns))
        self.p_imu = self.pub("/borea/imu", 1)
        self.sync = TimeSync("first_sample_offset", RESYNC_NS)
        backend.create_subscription(px4_topic("sensor_combined", ns), self.on_sensor_combined)
        backend.create_subscription(px4_topic("vehicle_status", ns), self.on_vehicle_status)
        self.sub("/borea/cmd/rotors", self.on_rotors, need=0)
        self.sub("/borea/cmd/arm", self.on_arm, need=0)
        self.px4 = {"armed": "unknown", "offboard": "unknown", "failsafe": "unknown"}
        self.offboard_requested = False
        self.arm_pending: tuple[int, str] | None = None
        self.arm_ack: dict[str, str] = {}
        self.imu_count = 0
        self.message = "waiting for PX4 (/fmu/out/vehicle_status)"
        self.publish_status()

    def _now_us(self) -> int:
        return time.time_ns() // NS_PER_US

    def on_rotors(self, msg) -> None:
        cmd = convert.rotor_from_msg(msg)
        out = self.gate.on_command(cmd, time.time_ns())
        if out is None:
            return
        mode, motors = out
        self.p_mode.publish(mode)          # the heartbeat only with a fresh command, never on a timer
        self.p_motors.publish(motors)
        self.tick_served(cmd.stamp_ns)
        if self.px4["armed"] == "true" and self.px4["offboard"] == "false" and not self.offboard_requested:
            self.offboard_requested = True
            self.p_command.publish(set_offboard_command(self.cfg, self._now_us()))

    def on_arm(self, msg) -> None:
        self.offboard_requested = False
        with self.lock:   # answered in /borea/status once PX4's vehicle_status shows the state asked for
            self.arm_pending = (int(msg.request_id), "true" if msg.arm else "false")
            done = self._resolve_arm()
        self.p_command.publish(arm_command(self.cfg, bool(msg.arm), self._now_us(),
                                           bool(getattr(msg, "force", False))))
        if done:
            self.publish_status()

    def on_sensor_combined(self, msg) -> None:
        stamp = self.sync.stamp(int(msg.timestamp) * NS_PER_US, time.time_ns())
        s = imu_from_sensor_combined(msg, stamp)
        if s is not None:
            self.p_imu.publish(convert.imu_to_msg(s))
            self.imu_count += 1

    def on_vehicle_status(self, msg) -> None:
        new = {"armed": str(px4_armed(msg)).lower(), "offboard": str(px4_in_offboard(msg)).lower(),
               "failsafe": str(bool(msg.failsafe)).lower()}
        with self.lock:
            changed, self.px4 = new != self.px4, new
            changed = self._resolve_arm() or changed
        if changed:
            self.level = 1 if new["failsafe"] == "true" else 0
            self.message = (f"PX4 armed {new['armed']}, offboard {new['offboard']}, "
                            f"failsafe {new['failsafe']}")
            self.publish_status()

    def _resolve_arm(self) -> bool:
        """(under the lock) An arm request PX4's state now shows is answered ``acked``; True if so."""
        if self.arm_pending is None or self.arm_pending[1] != self.px4["armed"]:
            return False
        self.arm_ack = {"arm_request_id": str(self.arm_pending[0]), "arm_result": "acked"}
        self.arm_pending = None
        return True

    def status_values(self) -> dict[str, str]:
        with self.lock:
            px4, ack = dict(self.px4), dict(self.arm_ack)
        return {**{f"px4.{k}": v for k, v in px4.items()}, **ack, "armed": px4["armed"],
                "forwarded": str(self.gate.forwarded),
                "stale": str(self.gate.stale), "refused": str(self.gate.refused), "imu": str(self.imu_count),
                "timesync_resyncs": str(self.sync.resyncs)}


def main(argv=None) -> int:
    return run_node(Px4BridgeNode, "px4_bridge", argv)


if __name__ == "__main__":
    sys.exit(main())
