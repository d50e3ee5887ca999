# Full EMC state-predictor output (navigation -> control), topic /borea/nav/state.
# [3] vectors are components in L = ENU (r_x, r_y, r_z); [2] pairs are the paper's horizontal
# coordinates (eq. 11): index 0 is x = -r_y, index 1 is y = r_x.
# header.stamp: time of validity of the prediction; frame_id "map" (L).
std_msgs/Header header

# Position r and velocity v in L, m and m/s (eq. 24, 26: z-hat, v_z-hat, x-hat, v_x-hat).
float64[3] position_m
float64[3] velocity_m_s

# Estimated acceleration disturbance in L, m/s^2 (x_d, z_d of eq. 24, 26).
float64[3] accel_disturbance_m_s2

# Tilt (q_x, q_y) = (sin(phi) cos(theta), sin(theta)) (eq. 10), dimensionless.
float64[2] tilt

# Tilt rates (Omega_x, Omega_y), 1/s (eq. 14, 25).
float64[2] tilt_rate_1_s

# Estimated tilt disturbance d_q, 1/s^2 (eq. 25).
float64[2] tilt_disturbance_1_s2

# Spin: yaw psi (rad), its rate (rad/s) and its estimated disturbance (rad/s^2).
float64 yaw_rad
float64 yaw_rate_rad_s
float64 yaw_disturbance_rad_s2

# Attitude as a body-to-L unit quaternion (w, x, y, z) (scalar FIRST, unlike geometry_msgs).
float64[4] orientation_wxyz [1.0, 0.0, 0.0, 0.0]

# Body angular rate in B = FLU, rad/s.
float64[3] angular_velocity_rad_s

# Position model error e = y - r-hat in L, m (eq. 23).
float64[3] model_error_m

# False until the predictors have been initialised from measurements.
bool valid

# True once the pre-flight alignment at rest is complete (gyro bias, level and heading estimated; docs/gnc.md
# "Pre-flight alignment"): arming and take-off wait for it.
bool aligned
