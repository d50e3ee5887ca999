# Per-motor commands (uORB actuator_motors, DDS /fmu/in/actuator_motors), flown when OffboardControlMode
# has direct_actuator set. Written here from PX4-Autopilot's msg/ActuatorMotors.msg (names, types, order).

uint64 timestamp          # time since PX4's boot, microseconds
uint64 timestamp_sample   # when the data this command is based on was sampled, microseconds

uint16 reversible_flags   # bit k: motor k+1 is reversible

uint8 ACTUATOR_FUNCTION_MOTOR1 = 101
uint16 ACTUATOR_FUNCTION_THRUSTER1 = 501

uint8 NUM_CONTROLS = 12
float32[12] control       # [-1, 1] (0..1 on a non-reversible motor); NaN = motor stopped (disarmed)
