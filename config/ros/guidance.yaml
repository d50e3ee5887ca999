# ROS 2 params-file of the guidance node (borea_ros/nodes/guidance.py): only what differs from config/ros/common.yaml,
# which is read first (fields: borea_ros/params.py NodeParams).
/**/guidance:  # in any namespace (rcl wildcard; a bare 'guidance:' is the root namespace's only)
  ros__parameters: {}
