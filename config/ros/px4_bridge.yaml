# ROS 2 params-file of the px4_bridge node (borea_ros/nodes/px4_bridge.py): only what differs from
# config/ros/common.yaml. PX4's numbers (loss timeout, motor order, ids, namespace) are config/px4.yaml.
/**/px4_bridge:
  ros__parameters:
    realtime: true          # hardware is wall-clock by nature
