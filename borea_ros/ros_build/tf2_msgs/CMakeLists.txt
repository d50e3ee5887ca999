# tf2_msgs (TFMessage only) for the PyPI ROS 2 Jazzy wheels, which do not ship tf2_msgs.
# Built by `python -m borea_ros.ros_build` (`make ros`); a real ROS installation has the full package.
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
