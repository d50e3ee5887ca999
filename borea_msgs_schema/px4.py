"""PX4's uXRCE-DDS topics the ``px4_bridge`` node uses: names, types and QoS as PX4 has them.

PX4's ``uxrce_dds_client`` (``src/modules/uxrce_dds_client/dds_topics.yaml``) maps uORB topics to ROS 2
names ``/fmu/in/<topic>`` (PX4 subscribes) and ``/fmu/out/<topic>`` (PX4 publishes), with an optional
namespace in front (``UXRCE_DDS_NS``), and ``px4_msgs/msg/<Type>`` types (here:
``borea_msgs_schema/px4_msgs``). QoS: PX4's own examples (px4_ros_com) use best effort, transient local,
depth 1 for both directions; PX4's writers are best effort, so a reader must be best effort too (a
reliable reader never matches). These topics are not in the Borea table (``topics.TOPICS``): they are
PX4's, not the graph's, and are not recorded.
"""

from __future__ import annotations

from borea_msgs_schema.topics import QosSpec, TopicSpec, idl_type_for

__all__ = ["PX4_IN", "PX4_OUT", "QOS_PX4", "px4_topic"]

#: PX4's QoS for offboard topics (px4_ros_com's offboard examples): best effort, transient local, depth 1
QOS_PX4 = QosSpec("best_effort", "transient_local", 1)

#: uORB topic → type, the ones the bridge writes (PX4 reads them)
PX4_IN = {
    "offboard_control_mode": "px4_msgs/msg/OffboardControlMode",
    "actuator_motors": "px4_msgs/msg/ActuatorMotors",
    "vehicle_command": "px4_msgs/msg/VehicleCommand",
}
#: ... and the ones it reads (PX4 writes them)
PX4_OUT = {
    "sensor_combined": "px4_msgs/msg/SensorCombined",
    "vehicle_status": "px4_msgs/msg/VehicleStatus",
}


def px4_topic(uorb: str, namespace: str = "") -> TopicSpec:
    """The TopicSpec of PX4's topic ``uorb`` (``"actuator_motors"`` → ``/fmu/in/actuator_motors``)."""
    if uorb in PX4_IN:
        direction, ros_type, publisher = "in", PX4_IN[uorb], "px4_bridge"
    elif uorb in PX4_OUT:
        direction, ros_type, publisher = "out", PX4_OUT[uorb], "user"
    else:
        raise ValueError(f"{uorb!r}: not a PX4 topic of the bridge ({sorted({**PX4_IN, **PX4_OUT})})")
    name = f"/{namespace}/fmu/{direction}/{uorb}" if namespace else f"/fmu/{direction}/{uorb}"
    return TopicSpec(name, ros_type, idl_type_for(ros_type), QOS_PX4, None, publisher,
                     f"PX4 uORB {uorb} over uXRCE-DDS ({ros_type})", recorded=False)
