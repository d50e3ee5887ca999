"""PX4 as the Borea board over uXRCE-DDS offboard (issue 19 item 6): the px4_msgs types, the offboard
gate, and the px4_bridge node against a stand-in PX4 peer (a raw Cyclone DDS participant on PX4's
topic names and QoS).

The types are checked against PX4's own field lists (names, types and order transcribed below from
PX4-Autopilot's ``msg/*.msg``, the wire layout) and their CDR bytes against rosbags' independent
serializer; the node is checked on what PX4 would see: motors and the offboard heartbeat only with fresh
commands, nothing once the commands stop.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
import pytest

from borea_msgs_schema.idl.px4_msgs import (
    ActuatorMotors,
    OffboardControlMode,
    SensorCombined,
    VehicleCommand,
    VehicleStatus,
)
from borea_ros.px4.config import load_px4_config
from borea_ros.px4.offboard import (
    OffboardGate,
    arm_command,
    imu_from_sensor_combined,
    motors_from_rotors,
    set_offboard_command,
)
from borea_sim.signals import RotorCommand

CFG = load_px4_config()

#: PX4-Autopilot msg/*.msg field lists (name, ROS type), in order: what PX4's uXRCE-DDS client puts on
#: the wire (VehicleStatus: its msg/ at commit 061dd185)
PX4_FIELDS = {
    "OffboardControlMode": [("timestamp", "uint64"), ("position", "bool"), ("velocity", "bool"),
                            ("acceleration", "bool"), ("attitude", "bool"), ("body_rate", "bool"),
                            ("thrust_and_torque", "bool"), ("direct_actuator", "bool")],
    "ActuatorMotors": [("timestamp", "uint64"), ("timestamp_sample", "uint64"),
                       ("reversible_flags", "uint16"), ("control", "float32[12]")],
    "SensorCombined": [("timestamp", "uint64"), ("gyro_rad", "float32[3]"), ("gyro_integral_dt", "uint32"),
                       ("accelerometer_timestamp_relative", "int32"), ("accelerometer_m_s2", "float32[3]"),
                       ("accelerometer_integral_dt", "uint32"), ("accelerometer_clipping", "uint8"),
                       ("gyro_clipping", "uint8"), ("accel_calibration_count", "uint8"),
                       ("gyro_calibration_count", "uint8")],
    "VehicleCommand": [("timestamp", "uint64"), ("param1", "float32"), ("param2", "float32"),
                       ("param3", "float32"), ("param4", "float32"), ("param5", "float64"),
                       ("param6", "float64"), ("param7", "float32"), ("command", "uint32"),
                       ("target_system", "uint8"), ("target_component", "uint8"), ("source_system", "uint8"),
                       ("source_component", "uint16"), ("confirmation", "uint8"), ("from_external", "bool")],
    "VehicleStatus": [("timestamp", "uint64"), ("armed_time", "uint64"), ("takeoff_time", "uint64"),
                      ("arming_state", "uint8"), ("latest_arming_reason", "uint8"),
                      ("latest_disarming_reason", "uint8"), ("nav_state_timestamp", "uint64"),
                      ("nav_state_user_intention", "uint8"), ("nav_state", "uint8"),
                      ("executor_in_charge", "uint8"), ("valid_nav_states_mask", "uint32"),
                      ("can_set_nav_states_mask", "uint32"), ("failure_detector_status", "uint16"),
                      ("hil_state", "uint8"), ("vehicle_type", "uint8"), ("failsafe", "bool"),
                      ("failsafe_and_user_took_over", "bool"), ("failsafe_defer_state", "uint8"),
                      ("emergency_declared", "bool"), ("gcs_connection_lost", "bool"),
                      ("gcs_connection_lost_counter", "uint8"), ("high_latency_data_link_lost", "bool"),
                      ("is_vtol", "bool"), ("is_vtol_tailsitter", "bool"), ("in_transition_mode", "bool"),
                      ("in_transition_to_fw", "bool"), ("system_type", "uint8"), ("system_id", "uint8"),
                      ("component_id", "uint8"), ("safety_button_available", "bool"), ("safety_off", "bool"),
                      ("power_input_valid", "bool"), ("usb_connected", "bool"),
                      ("open_drone_id_system_present", "bool"), ("open_drone_id_system_healthy", "bool"),
                      ("parachute_system_present", "bool"), ("parachute_system_healthy", "bool"),
                      ("avoidance_system_required", "bool"), ("avoidance_system_valid", "bool"),
                      ("rc_calibration_in_progress", "bool"), ("calibration_enabled", "bool"),
                      ("pre_flight_checks_pass", "bool")],
}
CLASSES = {c.__name__: c for c in (OffboardControlMode, ActuatorMotors, SensorCombined, VehicleCommand,
                                   VehicleStatus)}


def _ros_type(desc) -> str:
    from rosbags.interfaces import Nodetype

    kind, rest = desc
    if kind == Nodetype.BASE:
        return rest[0]
    if kind == Nodetype.ARRAY:
        return f"{_ros_type(rest[0])}[{rest[1]}]"
    raise AssertionError(f"unexpected field kind {desc}")


@pytest.mark.parametrize("name", sorted(PX4_FIELDS))
def test_px4_types_have_px4s_names_fields_and_order(name):
    from borea_msgs_schema.typestore import jazzy_typestore

    store = jazzy_typestore()
    _, fields = store.fielddefs[f"px4_msgs/msg/{name}"]
    assert [(n, _ros_type(d)) for n, d in fields] == PX4_FIELDS[name]
    cls = CLASSES[name]
    assert cls.__idl_typename__ == f"px4_msgs::msg::dds_::{name}_"        # ROS 2's DDS type name
    assert [f.name for f in dataclasses.fields(cls)] == [n for n, _ in PX4_FIELDS[name]]


def test_px4_cdr_bytes_match_rosbags():
    """Cyclone's CDR of the mirrors = rosbags' CDR of the same .msg (two independent serializers)."""
    from borea_msgs_schema.typestore import jazzy_typestore

    store = jazzy_typestore()
    motors = motors_from_rotors(RotorCommand(2_000_000, np.zeros(4), np.array([0.1, 0.2, 0.3, 0.4]), True),
                                CFG, 123)
    mine = motors.serialize()
    ref_cls = store.types["px4_msgs/msg/ActuatorMotors"]
    ref = store.serialize_cdr(ref_cls(timestamp=123, timestamp_sample=2000, reversible_flags=0,
                                      control=np.array(motors.control, dtype=np.float32)),
                              "px4_msgs/msg/ActuatorMotors")
    assert bytes(mine) == bytes(ref)
    cmd = arm_command(CFG, True, 77)
    back = store.deserialize_cdr(bytes(cmd.serialize()), "px4_msgs/msg/VehicleCommand")
    assert (back.command, back.param1, back.target_system, back.source_component, back.from_external) == \
        (400, 1.0, 1, 191, True)


def _cmd(stamp_ns: int, u=(0.1, 0.2, 0.3, 0.4), armed: bool = True) -> RotorCommand:
    return RotorCommand(stamp_ns, np.zeros(4), np.array(u, dtype=float), armed)


def test_gate_forwards_only_fresh_armed_finite_commands():
    gate = OffboardGate(CFG)
    t = 10_000_000_000
    mode, motors = gate.on_command(_cmd(t), t + 5_000_000)
    assert mode.direct_actuator and not (mode.position or mode.velocity or mode.attitude or mode.body_rate)
    assert mode.timestamp == motors.timestamp == (t + 5_000_000) // 1000
    # Borea rotors 1..4 (front, left, back, right) -> PX4 quad+ motors 3, 2, 4, 1; the rest stopped (NaN)
    assert motors.control[2] == pytest.approx(0.1) and motors.control[1] == pytest.approx(0.2)
    assert motors.control[3] == pytest.approx(0.3) and motors.control[0] == pytest.approx(0.4)
    assert all(math.isnan(x) for x in motors.control[4:])
    assert gate.on_command(_cmd(t), t + 6_000_000) is None                       # same stamp again
    assert gate.on_command(_cmd(t - 1), t + 6_000_000) is None                   # older
    late = t + 20_000_000
    assert gate.on_command(_cmd(late), late + int(0.16e9)) is None               # older than 0.15 s
    assert gate.on_command(_cmd(late + 1, armed=False), late) is None            # disarmed
    assert gate.on_command(_cmd(late + 2, u=(np.nan, 0, 0, 0)), late) is None    # NaN
    assert gate.on_command(_cmd(late + 3), late + 3) is not None
    assert (gate.forwarded, gate.stale, gate.refused) == (2, 3, 2)


def test_commands_and_imu_conversion():
    cmd = set_offboard_command(CFG, 5)
    assert (cmd.command, cmd.param1, cmd.param2) == (176, 1.0, 6.0)
    force = arm_command(CFG, False, 5, force=True)
    assert (force.param1, force.param2) == (0.0, 21196.0)
    sc = SensorCombined(timestamp=1, gyro_rad=[0.1, 0.2, 0.3], accelerometer_m_s2=[1.0, 2.0, -9.8])
    s = imu_from_sensor_combined(sc, 42)
    np.testing.assert_allclose(s.accel_B, [1.0, -2.0, 9.8], rtol=1e-6)              # FRD -> FLU
    np.testing.assert_allclose(s.gyro_B, [0.1, -0.2, -0.3], rtol=1e-6)
    assert s.stamp_ns == 42
    bad = dataclasses.replace(sc, accelerometer_timestamp_relative=SensorCombined.RELATIVE_TIMESTAMP_INVALID)
    assert imu_from_sensor_combined(bad, 0) is None
    assert imu_from_sensor_combined(dataclasses.replace(sc, gyro_rad=[math.nan, 0, 0]), 0) is None


class Px4Peer:
    """A stand-in PX4: a Cyclone participant on PX4's DDS names and QoS (readers of /fmu/in/*, writers of
    /fmu/out/*), as PX4's uXRCE-DDS agent would create them."""

    def __init__(self, domain: int) -> None:
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.pub import DataWriter
        from cyclonedds.qos import Policy, Qos
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self.dp = DomainParticipant(domain)
        best_effort = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile,
                          Policy.History.KeepLast(100))
        px4_out = Qos(Policy.Reliability.BestEffort, Policy.Durability.TransientLocal,
                      Policy.History.KeepLast(1))
        ins = (("offboard_control_mode", OffboardControlMode), ("actuator_motors", ActuatorMotors),
               ("vehicle_command", VehicleCommand))
        outs = (("sensor_combined", SensorCombined), ("vehicle_status", VehicleStatus))
        self.readers = {n: DataReader(self.dp, Topic(self.dp, f"rt/fmu/in/{n}", cls), qos=best_effort)
                        for n, cls in ins}
        self.writers = {n: DataWriter(self.dp, Topic(self.dp, f"rt/fmu/out/{n}", cls), qos=px4_out)
                        for n, cls in outs}
        self.got: dict[str, list] = {n: [] for n in self.readers}
        self.arrivals: dict[str, list[float]] = {n: [] for n in self.readers}

    def drain(self) -> None:
        for n, r in self.readers.items():
            for s in r.take(N=1000):
                self.got[n].append(s)
                self.arrivals[n].append(time.monotonic())

    def close(self) -> None:
        self.dp = None


@pytest.mark.slow
def test_px4_bridge_node_against_a_stand_in_px4():
    from borea_msgs_schema.cdr import header
    from borea_msgs_schema.idl.borea_msgs import ArmCommand
    from borea_msgs_schema.topics import topic
    from borea_ros import convert
    from borea_ros.middleware.base import make_backend
    from borea_ros.nodes.px4_bridge import Px4BridgeNode
    from borea_ros.params import NodeParams, load_node_params

    domain = 168
    node_be = make_backend("px4_bridge", domain, "dds")
    node = Px4BridgeNode("px4_bridge", node_be, load_node_params("px4_bridge", params_type=NodeParams))
    gnc = make_backend("test_px4_gnc", domain, "dds")
    p_rot = gnc.create_publisher(topic("/borea/cmd/rotors"))
    p_arm = gnc.create_publisher(topic("/borea/cmd/arm"))
    imu: list = []
    gnc.create_subscription(topic("/borea/imu"), imu.append)
    peer = Px4Peer(domain)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            node_be.spin_once(0.01)
            gnc.spin_once(0.01)
            peer.drain()

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    try:
        time.sleep(2.0)                                             # discovery
        peer.writers["vehicle_status"].write(VehicleStatus(arming_state=VehicleStatus.ARMING_STATE_ARMED,
                                                           nav_state=4))
        for k in range(50):
            peer.writers["sensor_combined"].write(
                SensorCombined(timestamp=1_000_000 + 5000 * k, gyro_rad=[0.0, 0.0, 0.1],
                               accelerometer_m_s2=[0.0, 0.0, -9.81]))
            time.sleep(0.005)
        p_arm.publish(ArmCommand(header=header(time.time_ns(), ""), arm=True, request_id=1))
        sent = []
        for k in range(100):                                        # 2 s of 50 Hz commands
            u = (0.3 + 0.001 * k, 0.31, 0.32, 0.33)
            p_rot.publish(convert.rotor_to_msg(_cmd(time.time_ns(), u)))
            sent.append(u)
            time.sleep(0.02)
        t_stop = time.monotonic()
        time.sleep(1.5)                                             # the GNC is gone
        p_rot.publish(convert.rotor_to_msg(_cmd(time.time_ns() - 500_000_000)))   # a stale one: not sent
        time.sleep(0.5)
    finally:
        stop.set()
        th.join(5)
        node.close()
        node_be.shutdown()
        gnc.shutdown()
        peer.close()
    motors, modes = peer.got["actuator_motors"], peer.got["offboard_control_mode"]
    assert len(motors) >= 90 and len(modes) == len(motors)        # best effort on loopback: ~all 100
    assert all(m.direct_actuator and not m.position for m in modes)
    first = {round(float(m.control[2]), 4) for m in motors}         # Borea rotor 1 -> PX4 motor 3
    assert first <= {round(u[0], 4) for u in sent} and len(first) >= 90
    assert all(math.isnan(x) for m in motors for x in m.control[4:])
    after = [t for n in ("actuator_motors", "offboard_control_mode") for t in peer.arrivals[n]
             if t > t_stop + 0.1]
    assert after == []                                              # the heartbeat stopped with the commands
    cmds = peer.got["vehicle_command"]
    assert [c.command for c in cmds][:1] == [400] and cmds[0].param1 == 1.0
    assert 176 in [c.command for c in cmds]                         # armed, not offboard: asked for offboard
    assert len(imu) >= 45 and abs(imu[-1].linear_acceleration.z - 9.81) < 1e-3     # FRD -> FLU
    values = node.status_values()
    assert node.gate.stale >= 1 and values["px4.armed"] == "true"
    assert (values["arm_request_id"], values["arm_result"]) == ("1", "acked")   # `borea arm` reads these
