# PX4 as the Borea board (borea_ros/px4, node px4_bridge): PX4's stock per-motor route, ROS 2 / uXRCE-DDS
# offboard with OffboardControlMode.direct_actuator + ActuatorMotors (docs/mavlink.md section 15).
# Loaded strictly by borea_ros.px4.config.load_px4_config (unknown keys rejected, ranges checked).

command_timeout_s: 0.15     # a rotor command older than this (or not newer than the last) is not forwarded,
                            # and neither is the offboard heartbeat: the Borea board's command timeout
                            # (config/board.yaml; 0.25 s flipped the vehicle on a flapping uplink). PX4 itself
                            # must judge loss as fast: COM_OF_LOSS_T 0.15 (hardware/px4/borea.params; PX4's
                            # default 1 s lets a held motor command flip this vehicle in ~0.25 s)
namespace: ""               # PX4's UXRCE_DDS_NS (multi-vehicle): "" = /fmu/in/..., "px4_1" = /px4_1/fmu/in/...
target_system: 1            # PX4's MAV_SYS_ID (VehicleCommand target)
source_system: 1            # the Borea GNC: same system as the vehicle (config/mavlink.yaml gnc)
source_component: 191       # MAV_COMP_ID_ONBOARD_COMPUTER, as on the MAVLink path
motor_of_rotor: [3, 2, 4, 1]  # PX4 motor index (1-based, ActuatorMotors.control[i-1]) of Borea rotors 1..4
                            # (front, left, back, right): PX4's "Quadrotor +" airframe numbering (motor 1
                            # right, 2 left, 3 front, 4 back; PX4 airframe reference). With direct_actuator
                            # PX4's mixer is bypassed: only this order matters; its CA_ROTORx_* geometry
                            # (for PX4's own fallback) must be Borea's, spins included (front/back CCW)
