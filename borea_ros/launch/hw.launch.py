"""ROS 2 launch file of the hardware graph: ``ros2 launch borea_ros hw.launch.py mavlink_url:=... ...``.

The MAVLink bridge to the vehicle's board in place of plant_sim and sensors, then navigation, guidance
and control (the registry's ``hw`` graph, ``borea_msgs_schema.graph``): the same node names,
params-files and settings as ``borea run hw`` (``borea_ros.launch_graph``, tested without launch), on
the wall clock. The bridge refuses an unsigned link off loopback unless ``insecure:=true``. Started by
``ros2 launch`` every node is an rclpy node (``middleware:=dds`` for the embedded Cyclone DDS).
Arguments: ``--show-args``.
A node added to the registry is launched from there; its launch arguments are
``borea_ros.launch_graph.ARGUMENTS`` / ``NODE_ARGUMENTS``.
"""

from borea_ros.launch_graph import launch_description


def generate_launch_description():  # -> launch.LaunchDescription
    return launch_description("hw")
