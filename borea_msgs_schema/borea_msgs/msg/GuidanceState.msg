# Reference state (guidance -> control), topic /borea/guidance/state.
# All [3] vectors are components in L = ENU; header.stamp is the time of validity; frame_id "map".
std_msgs/Header header

# Reference position and its derivatives (eq. 18-22 horizontally; minimum-time profile vertically).
float64[3] position_m
float64[3] velocity_m_s
float64[3] acceleration_m_s2
float64[3] jerk_m_s3
float64[3] snap_m_s4

# Reference yaw, rad.
float64 yaw_rad

# The target of the current manoeuvre, m.
float64[3] target_m

# Two-phase state machine (section 4) of the horizontal and vertical guidance.
uint8 PHASE_HOLD=0
uint8 PHASE_MANOEUVRE=1
# PHASE_IDLE: landed, motors idle (before the first setpoint and after touchdown).
uint8 PHASE_IDLE=2
uint8 phase_horizontal
uint8 phase_vertical

# Time since the start of the current manoeuvre, s.
float64 manoeuvre_time_s

# Wind-envelope monitor (docs/gnc.md §8): inside the envelope; the tilt limit binds; beyond it (guidance
# descends where it is and lands, drifting with the wind).
uint8 ENVELOPE_OK=0
uint8 ENVELOPE_TILT_LIMITED=1
uint8 ENVELOPE_EXCEEDED=2
uint8 envelope
