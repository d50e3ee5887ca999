"""ROS 2 launch file of the simulation graph: ``ros2 launch borea_ros sim.launch.py [scenario:=paper] ...``.

One process per registry node (``borea_msgs_schema.graph``), the same node names, params-files and run
settings as ``borea run sim`` (``borea_ros.launch_graph``, tested without launch). Each node gets
``config/ros/common.yaml``, its own params-file and then the launch arguments (launch_ros writes them
to a temporary file with ``yaml.dump``; the nodes read it as rcl does). The clock-starting node
(plant_sim) waits for every other node before it starts the clock. Started by ``ros2 launch`` every node
is an rclpy node (``middleware:=dds`` for the embedded Cyclone DDS). Arguments: ``--show-args``.
A node added to the registry is launched from there; its launch arguments are
``borea_ros.launch_graph.ARGUMENTS`` / ``NODE_ARGUMENTS``.
"""

from borea_ros.launch_graph import launch_description


def generate_launch_description():  # -> launch.LaunchDescription
    return launch_description("sim")
