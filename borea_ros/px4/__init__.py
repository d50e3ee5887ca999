"""PX4 as the Borea board over its stock ROS 2 / uXRCE-DDS offboard route (``direct_actuator``).

``config.py`` (config/px4.yaml), ``offboard.py`` (pure: the command gate and the conversions, both
directions), the node ``borea_ros.nodes.px4_bridge`` (thin shell). docs/mavlink.md section 15.
"""
