# ROS 2 params-file of the control node (borea_ros/nodes/control.py): only what differs from config/ros/common.yaml,
# which is read first (fields: borea_ros/nodes/control.py ControlNodeParams).
/**/control:  # in any namespace (rcl wildcard; a bare 'control:' is the root namespace's only)
  ros__parameters:
    controller: ""          # control law: emc | pid; "" = config/gnc.yaml control.law
