# Mission success criterion (borea_sim/mission/metrics.py): summary.json "success" of `borea sim` and the
# `success` column of `borea campaign` (docs/campaign.md). Touchdowns are read from the plant's truth.
# Every checkpoint within this distance of its target (the project's criterion since issue 9; the rtk
# target of issue 17 is tighter, 0.5 m, and is read from the target errors, not from this flag).
checkpoint_radius_m: 1.0
# Vertical speed at every ground contact after being airborne. Issue 17; above PX4's default landing
# descent speed MPC_LAND_SPEED 0.7 m/s, below the 0.99 m/s a free fall from 5 cm reaches (sqrt(2 g 0.05)).
touchdown_vertical_speed_max_m_s: 1.0
# Ground (horizontal) speed at every ground contact. Issue 17; PX4's land detector accepts ground contact
# only below LNDMC_XY_VEL_MAX 1.5 m/s; faster, legs catch and a quadrotor tips over or slides.
touchdown_ground_speed_max_m_s: 2.0
# A touchdown is a free fall when the vehicle lost at least this height at a mean vertical acceleration
# below -g/2 just before contact (rotors cut or stalled; a controlled descent decelerates): ASSUMPTION,
# 0.3 m is above the legs' clearance and any hop at lift-off, so only a real drop counts.
free_fall_min_drop_m: 0.3
# ... "falling" = a mean vertical acceleration below minus this: half of standard gravity 9.80665 m/s^2
# (CGPM 1901): the rotors carry less than half the weight.
free_fall_acceleration_m_s2: 4.903325
# A contact the rotors lift off from again within one 20 ms log row leaves z > 0 in the log: it is seen
# as a jump of the vertical velocity near the ground (z < 0.05 m) above this acceleration. ASSUMPTION: the
# rotors give at most (T/W - 1) g = 2.4 g upwards (T/W 3.4), 2.9 g with the dispersed +15 % thrust.
contact_acceleration_min_m_s2: 39.2
# The gnss-grade checkpoint criterion (issue 17): every checkpoint's horizontal miss within this many of the
# receiver's reported per-axis sigma (sigma_h) and its vertical miss within as many sigma_v. 3: a circular
# normal stays inside 3 sigma_h with 98.9 % (1 - exp(-9/2)), a normal inside 3 sigma_v with 99.7 %.
fix_accuracy_sigmas: 3.0
