# True plant state of the simulator (plant_sim -> sensors, runner), topic /borea/truth/state.
# Every field of borea_sim.signals.Truth, float64, so the graph reproduces the batch simulator exactly.
# [3] vectors in L = ENU unless marked B (= FLU body frame). header.stamp: simulation time of the state.
std_msgs/Header header

# Position and velocity of the centre of mass in L, m and m/s.
float64[3] position_m
float64[3] velocity_m_s

# Body-to-L unit quaternion (w, x, y, z) (scalar FIRST, unlike geometry_msgs).
float64[4] quaternion_wxyz [1.0, 0.0, 0.0, 0.0]

# Body angular rate in B, rad/s.
float64[3] omega_rad_s

# Rotor speeds (rad/s, non-negative) and thrusts f_k = c w_k^2 (N), rotor order of eq. (8-9).
float64[4] rotor_speed_rad_s
float64[4] rotor_thrust_n

# Specific force (non-gravitational acceleration) in B, m/s^2: what an ideal accelerometer reads.
float64[3] specific_force_m_s2

# Wind velocity in L, m/s.
float64[3] wind_m_s

# Ground contact active.
bool on_ground
