"""ROS 2 launch file: the simulation graph, one process per node (``ros2 launch borea_ros sim.launch.py``).

Same processes, node names and params-files as ``borea run sim``, all from the node registry
(``borea_msgs_schema.graph``): each node gets ``config/ros/common.yaml`` and its own params-file
(installed to ``share/borea_ros/config/ros`` by ``colcon build``, see setup.cfg), then the launch
arguments on top (a later params file wins; ``borea_ros.node.main`` reads the ``--ros-args
--params-file ... -r __node:=<name>`` that launch passes). The clock-starting node (plant_sim,
``start="last"``) waits for every other node before it starts the clock. ``launch``/``launch_ros`` are
not on PyPI: this file is untested here; ``borea run sim`` is the tested equivalent.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from borea_msgs_schema.graph import NODES, graph_nodes
from borea_ros.params import COMMON_PARAMS_FILE, load_node_params


def generate_launch_description() -> LaunchDescription:
    share = os.path.join(get_package_share_directory("borea_ros"), "config")
    actions = [DeclareLaunchArgument("scenario", default_value="", description="scenario YAML ('' = none)"),
               DeclareLaunchArgument("seed", default_value="1", description="noise seed"),
               DeclareLaunchArgument("duration_s", default_value="0.0", description="0 = until stopped"),
               DeclareLaunchArgument("realtime", default_value="false", description="wall-clock plant"),
               DeclareLaunchArgument("sensor_grade", default_value="rtk", description="rtk | gnss | paper"),
               DeclareLaunchArgument("controller", default_value="", description="emc | pid ('' = gnc.yaml)"),
               DeclareLaunchArgument("config", default_value=share, description="config folder"),
               # the authenticated ground-station link (borea run sim --gcs-link): gcs_bridge listening on
               # gcs_listen (tls/ADDR:PORT) with the certificates of gcs_certs
               DeclareLaunchArgument("gcs_link", default_value="false", description="start gcs_bridge"),
               DeclareLaunchArgument("gcs_listen", default_value="", description="tls/ADDR:PORT"),
               DeclareLaunchArgument("gcs_certs", default_value="certs", description="link certificates")]
    run = {"scenario": LaunchConfiguration("scenario"),
           "seed": ParameterValue(LaunchConfiguration("seed"), value_type=int),
           "duration_s": ParameterValue(LaunchConfiguration("duration_s"), value_type=float),
           "realtime": ParameterValue(LaunchConfiguration("realtime"), value_type=bool),
           "sensor_grade": LaunchConfiguration("sensor_grade")}
    nodes = graph_nodes("sim")
    for n in nodes:
        extra = {"wait_for": [m.name for m in nodes if m is not n]} if n.start == "last" else {}
        if "controller" in load_node_params(n.name, params_type=None):  # as borea run sim: params-files
            extra["controller"] = LaunchConfiguration("controller")
        files = [[LaunchConfiguration("config"), f"/{COMMON_PARAMS_FILE}"],
                 [LaunchConfiguration("config"), f"/{n.params_file}"]]
        actions.append(Node(package="borea_ros", executable=n.name, name=n.name, output="screen",
                            parameters=[*files, {**run, **extra}]))
    for n in (n for n in NODES if n.optional and "sim" in n.graphs):  # gcs_bridge, only when asked for
        files = [[LaunchConfiguration("config"), f"/{COMMON_PARAMS_FILE}"],
                 [LaunchConfiguration("config"), f"/{n.params_file}"]]
        link = {"listen": LaunchConfiguration("gcs_listen"), "certs_dir": LaunchConfiguration("gcs_certs")}
        actions.append(Node(package="borea_ros", executable=n.name, name=n.name, output="screen",
                            parameters=[*files, {**run, **link}],
                            condition=IfCondition(LaunchConfiguration("gcs_link"))))
    return LaunchDescription(actions)
