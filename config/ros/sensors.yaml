# ROS 2 params-file of the sensors node (borea_ros/nodes/sensors.py): only what differs from config/ros/common.yaml,
# which is read first (fields: borea_ros/params.py NodeParams).
/**/sensors:  # in any namespace (rcl wildcard; a bare 'sensors:' is the root namespace's only)
  ros__parameters: {}
