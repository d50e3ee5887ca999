# ROS 2 params-file of the navigation node (borea_ros/nodes/navigation.py): only what differs from config/ros/common.yaml,
# which is read first (fields: borea_ros/params.py NodeParams).
/**/navigation:  # in any namespace (rcl wildcard; a bare 'navigation:' is the root namespace's only)
  ros__parameters: {}
