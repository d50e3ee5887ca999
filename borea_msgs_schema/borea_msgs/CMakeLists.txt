cmake_minimum_required(VERSION 3.8)
project(borea_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ArmCommand.msg"
  "msg/BoardOutputs.msg"
  "msg/EmcCommand.msg"
  "msg/EscTelemetry.msg"
  "msg/Failsafe.msg"
  "msg/GuidanceState.msg"
  "msg/LockstepSync.msg"
  "msg/NavState.msg"
  "msg/PlantTruth.msg"
  "msg/PlantTruthBatch.msg"
  "msg/RotorCommand.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
