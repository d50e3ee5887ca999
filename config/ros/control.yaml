# ROS 2 params-file of the control node (borea_ros/nodes/control.py): only what differs from config/ros/common.yaml,
# which is read first (fields: borea_ros/params.py NodeParams).
control:
  ros__parameters: {}
