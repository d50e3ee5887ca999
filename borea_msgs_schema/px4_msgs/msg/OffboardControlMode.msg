# PX4's offboard heartbeat (uORB offboard_control_mode, DDS /fmu/in/offboard_control_mode): which setpoint
# kind the companion computer flies. PX4 stays in offboard only while this keeps arriving (COM_OF_LOSS_T).
# Written here from PX4-Autopilot's msg/OffboardControlMode.msg: same field names, types and order (the wire).

uint64 timestamp       # time since PX4's boot, microseconds (0: PX4 stamps it on arrival)

bool position
bool velocity
bool acceleration
bool attitude
bool body_rate
bool thrust_and_torque
bool direct_actuator   # true: PX4 passes ActuatorMotors to the ESCs (Borea's per-rotor commands)
