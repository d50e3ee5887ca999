# What the flight board applies to the ESCs (MAVLink ACTUATOR_OUTPUT_STATUS #375), topic /borea/board/rotors,
# from the mavlink_bridge (and plant_sim in realtime). Index 0 is rotor 1 (eq. 8-9 order).
# header.stamp: time of validity (the board's output step); frame_id "base_link".
uint8 MODE_COMMANDED=0
uint8 MODE_FALLBACK=1

std_msgs/Header header

# Applied ESC command in [0, 1]: voltage V_k over the maximum voltage (eq. 6).
float64[4] normalized

# MODE_COMMANDED: the board applies the GNC's rotor commands. MODE_FALLBACK: it lost them and flies its
# own last-resort fallback (docs/mavlink.md section 1b); control then drives the embedded models with
# `normalized` instead of its own command.
uint8 mode
