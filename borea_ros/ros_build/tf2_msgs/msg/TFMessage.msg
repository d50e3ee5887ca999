# tf2_msgs/TFMessage (ROS 2 Jazzy geometry2/tf2_msgs): the message of /tf and /tf_static.
# Not among the PyPI wheels; built here with rosidl so that rclpy nodes can publish tf. Same name, field
# and type hash inputs as the upstream definition, so it is wire-compatible with a stock tf2 listener.
geometry_msgs/TransformStamped[] transforms
