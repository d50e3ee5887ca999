# A MAVLink-style command to PX4's commander (uORB vehicle_command, DDS /fmu/in/vehicle_command): arm,
# disarm, mode changes. Written here from PX4-Autopilot's msg/VehicleCommand.msg (the constants this
# project uses; the fields with PX4's names, types and order).

uint64 timestamp                         # time since PX4's boot, microseconds

uint16 VEHICLE_CMD_DO_SET_MODE = 176     # param1 1 = custom mode, param2 = PX4 main mode (6 = offboard)
uint16 VEHICLE_CMD_COMPONENT_ARM_DISARM = 400   # param1 1 arm / 0 disarm, param2 21196 = force

int8 ARMING_ACTION_DISARM = 0
int8 ARMING_ACTION_ARM = 1

float32 param1
float32 param2
float32 param3
float32 param4
float64 param5
float64 param6
float32 param7
uint32 command                           # the command id (MAV_CMD)
uint8 target_system
uint8 target_component                   # 0: every component
uint8 source_system
uint16 source_component
uint8 confirmation                       # 0 first transmission, then +1 per resend
bool from_external                       # true for commands from outside PX4 (a companion computer)
