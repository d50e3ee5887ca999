# Arm/disarm request to the flight board (operator -> mavlink_bridge or plant_sim), topic /borea/cmd/arm.
# header.stamp: when the request was made (ROS time); frame_id unused ("").
# The board answers in its /borea/status values: arm_request_id (this id), arm_result
# (acked | denied | timeout | refused), armed (true | false).
std_msgs/Header header

# true = arm, false = disarm.
bool arm

# Request id chosen by the requester (e.g. `borea arm`), echoed back as arm_request_id.
uint32 request_id

# Force the request: a disarm is then executed even in flight (MAVLink MAV_CMD_COMPONENT_ARM_DISARM
# param2 = 21196, `borea disarm --force`); without it the board refuses to disarm while airborne.
bool force
