# PX4's fused IMU output (uORB sensor_combined, DDS /fmu/out/sensor_combined): calibrated accelerometer and
# gyro in the body FRD frame, SI units. Written here from PX4-Autopilot's msg/SensorCombined.msg.

uint64 timestamp                                # time since PX4's boot, microseconds (= gyro sample time)

int32 RELATIVE_TIMESTAMP_INVALID = 2147483647   # an accelerometer_timestamp_relative of this: accel invalid

float32[3] gyro_rad                             # rad/s, body FRD, mean over gyro_integral_dt
uint32 gyro_integral_dt                         # microseconds

int32 accelerometer_timestamp_relative          # accel sample time = timestamp + this, microseconds
float32[3] accelerometer_m_s2                   # specific force, m/s^2, body FRD, mean over the interval
uint32 accelerometer_integral_dt                # microseconds

uint8 CLIPPING_X = 1
uint8 CLIPPING_Y = 2
uint8 CLIPPING_Z = 4

uint8 accelerometer_clipping                    # CLIPPING_* bits during the interval
uint8 gyro_clipping

uint8 accel_calibration_count                   # increments when a calibration changes
uint8 gyro_calibration_count
