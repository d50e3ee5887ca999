# Navigation, guidance and control of the Borea EMC stack (borea_sim/gnc_params.py).
# Eigenvalues are those of the discrete closed loops (z-plane). A continuous pole -w (rad/s) at the
# sampling period Ts maps to exp(-w Ts); the equivalent w of every value is written beside it.
# Derivations of every loop and of the gain formulas: docs/gnc.md.

timing:
  plant_dt_s: 0.005        # Table 2, "Time unit" 5 ms
  control_dt_s: 0.02       # Table 2, "Control time unit" 20 ms

navigation:
  # Position predictors (24) and (26), corrected at the GNSS rate (lifted design over one measurement
  # period of 0.1 s). exp(-w*0.1) for w = 2.0, 3.0, 4.0, 5.0 rad/s: bandwidth ~0.5 Hz, well below the
  # 5 Hz Nyquist of the 10 Hz fixes and above the 0.25 Hz content of the guidance profiles.
  vertical_eigenvalues: [0.8187, 0.7408, 0.6703, 0.6065]
  horizontal_eigenvalues: [0.8187, 0.7408, 0.6703, 0.6065]
  # Attitude predictor (25) at the control rate (0.02 s): exp(-w*0.02), w = 4, 5, 6 rad/s. Linear analysis
  # of the tilt loop on the continuous plant (ZOH, rotor lag behind the deadbeat inverse, step-mean gyro;
  # docs/gnc.md section 5.1, eqs. R1-R4): at the earlier 10, 12, 15 rad/s the loop had a 4 Hz mode on the
  # unit circle at the NOMINAL plant (|lambda| = 1.0008) and diverged for a +13 % attitude-gain error
  # (thrust coefficient or inertia), which flipped 4 of 24 dispersed gnss-grade runs; at 4, 5, 6 rad/s the
  # nominal loop has |lambda| = 0.958 (the 3 rad/s position pole) and stays stable for gain ratios
  # 0.75-1.25 at rotor time constants x0.7-1.6 (0.75-1.5 at x1.0-1.6), the dispersions' range
  # (borea_sim/design/tilt_robustness.py). Faster predictor poles (15-22 rad/s) are worse still.
  # rtk paper mission: RMS within 1 mm of before (seeds 1-3, docs/gnc.md).
  attitude_eigenvalues: [0.9231, 0.9048, 0.8869]
  # Spin predictor, same structure: w = 8, 10, 12 rad/s.
  spin_eigenvalues: [0.8521, 0.8187, 0.7866]
  position_measurement_period_s: 0.1   # the GNSS rate of config/sensors.yaml (10 Hz)
  max_latency_s: 0.1                   # wait at most this long for a late fix (GNSS latency + 1 step)
  ultrasound_max_altitude_m: 6.0       # below the 7.65 m MB1242 maximum, where returns are reliable
  ultrasound_max_tilt_deg: 20.0        # beyond this the beam geometry correction is not trusted
  # Accelerometer disturbance channel: the measured-minus-model acceleration, high-passed with this
  # time constant, is added to the predictors' disturbance estimate (complementary split; docs/gnc.md).
  # 1.5 s: below the predictors' disturbance bandwidth the GNSS-driven estimate rules, above it the
  # accelerometer (sweep in docs/gnc.md: 0.2 s / 0.5 s / 1.5 s / 3 s -> 1.5 s best).
  accel_disturbance_crossover_s: 1.5
  # Height reference (docs/gnc.md, "Start and height reference"): while the ultrasound sees the ground,
  # the GNSS height's offset from it (GNSS minus ultrasound) is averaged over 2 s (20 fixes: the 0.6 m
  # white part of a standalone fix averages to 0.13 m) and subtracted from every GNSS height; above the
  # ultrasound's range it decays with the correlation time of the GNSS error (ASSUMPTION: 300 s, the
  # Gauss-Markov time of the standalone grade, config/sensor_grades.yaml; its expected value decays so),
  # so leaving the ultrasound's range is no step in the height measurement.
  gnss_height_offset_average_s: 2.0
  gnss_height_offset_correlation_s: 300.0
  # Predictor bandwidth from the fix accuracy the receiver reports (docs/gnc.md section 3.5, eqs. B1-B2): the
  # steady-state velocity-error sigma of the lifted predictors, fed by the reported per-axis sigma taken as
  # white noise (the worst case: a receiver reports its accuracy, not its spectrum), stays at or below this;
  # the configured eigenvalues above keep their shape and are slowed (w -> s w) until it does. RTK
  # (9.3 mm / 18.7 mm reported): 0.045 / 0.091 m/s at s = 1, the eigenvalues above unchanged. NEO-M8N
  # standalone (2.12 m / 4.25 m): s = 0.166 / 0.104 (horizontal w 0.33-0.83 rad/s, vertical 0.21-0.52).
  # 0.7 m/s by the sweep in docs/gnc.md (gnss grade, paper mission, seeds 1-3): 0.3 -> navigation error up
  # to 22 m (too slow to correct the tilt-estimate drift), 0.5 -> up to 13 m, 0.7 -> up to 9.7 m, max tilt
  # 17.5 deg; 1.0 -> 17 % of ticks saturated in the first 20 s.
  max_velocity_error_std_m_s: 0.7
  # Pre-flight alignment (docs/gnc.md "Pre-flight alignment"), every grade: after the first fix the vehicle
  # must rest still (rotors idle, gyro below ahrs.rest_gyro_max_rad_s, |f| within 1 m/s^2 of g) for 3 s
  # before the estimate is aligned and valid: 6 time constants of the at-rest gyro-offset learning
  # (ahrs.rest_bias_gain_rad_s = 2: the BMI088's 2.5 deg/s turn-on offset of seed 3 -> 0.006 deg/s), level and
  # heading by TRIAD of the 3 s means (magnetometer noise 0.75 deg/sample -> 0.1 deg), and 30 fixes for the
  # height-offset average above (2 s). Any motion restarts the window. 1 m/s^2: 5 sigma of the BMI088 20 mg
  # zero-g offset, far below the 9.8 m/s^2 a pick-up or a spin-up adds.
  alignment_s: 3.0
  alignment_accel_tolerance_m_s2: 1.0
  # Velocity-aided attitude (INS-style; docs/gnc.md "Velocity-aided attitude"): the GNSS Doppler velocity
  # change between fixes against the specific force integrated in L over the same interval (ArduPilot's
  # DCM drift correction does the same with GPS velocity). 0.5 s: 5 fix periods, a lost fix or two only
  # lengthens the interval; the tilt error of one comparison serves 0.5 s, after which (no GNSS velocity:
  # a board that sends none, an outage) the hover-gated correction below takes over.
  velocity_aiding_max_interval_s: 0.5
  velocity_aiding_timeout_s: 0.5
  # Velocity-aided position predictors (docs/gnc.md sec. 3.9, D1-D6): a step with a GNSS Doppler velocity
  # corrects v and the disturbance d from the velocity model error and the position from its own error
  # only (the fix's error is correlated over minutes, the Doppler's is white). [v, d] chain: exp(-w*0.1),
  # w = 3, 5 rad/s (inside the position design's 2-5 rad/s; by the sweep on the rtk paper mission, seeds 1-3,
  # RMS x: 2,3 rad/s 0.036-0.041 m, 3,5 0.022-0.024, 5,8 0.026-0.028). The position eigenvalue follows from the reported fix and Doppler sigmas
  # (steady-state Kalman gain of a random walk in white noise, D5), no slower than 0.5 rad/s (D6: a 2 s
  # time constant; the standalone fix's 0.3 m white part then enters the estimate at 0.05 m). Used where it
  # estimates the velocity better than the position-only design (B1): every grade with Doppler, horizontally.
  velocity_aided_eigenvalues: [0.7408, 0.6065]
  velocity_aided_min_position_rad_s: 0.5
  # The vertical channel takes it only where rule B2 slowed its position-only design (gnss, paper grades):
  # at full bandwidth (rtk, 18.7 mm reported, 2-4 mm real white part) the fix gives the vertical velocity
  # better than the 0.085 m/s vertical Doppler -- measured, paper mission rtk seeds 1-3: z RMS
  # 0.030-0.035 m aided, 0.017-0.023 m without (x unchanged 0.022-0.024); the horizontal gains from the
  # faster disturbance estimate (x 0.049-0.054 -> 0.022-0.024 m), the vertical does not.
  velocity_aided_vertical_at_full_bandwidth: false
  # Ground-contact constraint (docs/gnc.md sec. 3.9): commanded thrust below half of g (the rotors cannot carry
  # the vehicle: PX4's land detector uses the same ~0.5 of hover, supervisor.land_detector.low_thrust_ratio)
  # while the mean specific force is g within alignment_accel_tolerance_m_s2 (in flight it would be the thrust,
  # < g/2): the ground carries the weight, the velocity is 0 -- a velocity measurement of every position
  # predictor once per fix period, so the embedded model does not integrate the low-thrust command into a
  # fall on the ground (no ultrasound, no Doppler). 0.02 m/s: ASSUMPTION, a vehicle on its legs with the
  # rotors idling moves less than 2 cm/s.
  ground_contact_thrust_ratio: 0.5
  ground_contact_velocity_std_m_s: 0.02
  # GNSS-aided heading (docs/gnc.md "GNSS-aided heading"): tilted into a wind, a magnetometer heading error
  # leans the tilt estimate by tilt x heading error (the accelerometer cannot see it). The magnetometer's
  # heading bias (its 1 uT hard-iron residual, config/sensors.yaml, seen at the flown attitude) is fitted by
  # least squares to the heading error that GNSS shows wherever the vehicle accelerates horizontally: the
  # horizontal velocity change over 0.5 s (the aiding interval above: 0.06 m/s Doppler noise per axis on a
  # 0.5-1 m/s change in a manoeuvre or gust) against the integrated specific force. Memory 30 s (the
  # bias changes with the tilt, i.e. with the wind; the paper mission's manoeuvres are 20-25 s apart); prior
  # 0.9 m^2/s^2 = 10 windows of 0.3 m/s change: a hover without manoeuvres keeps the bias near 0.
  heading_aiding_interval_s: 0.5
  heading_aiding_memory_s: 30.0
  heading_aiding_prior_m2_s2: 0.9
  # ... and only from windows whose tilt error (the same comparison with gravity) is below 2 deg: read
  # through a wrong tilt the magnetometer is off by the leak of the 41.7 uT vertical field (1.8 deg of heading
  # per deg of tilt here), which is not a bias (tests/test_gps_velocity.py: a start 11.5 deg wrong); 2 deg is
  # above the wind grid's typical tilt-estimate error (p50 1-2 deg) and 3x the window's 0.7 deg noise.
  heading_aiding_max_tilt_error_deg: 2.0
  ahrs:
    # Complementary filter (Mahony 2008): crossover of the accelerometer correction 0.5 rad/s (2 s), of
    # the magnetometer 0.3 rad/s; the bias integral k_I = 0.03 rad/s^2 gives a bias time constant
    # k_P/k_I ~ 17 s, fast enough for the BMI088's +-1 deg/s turn-on gyro offset in a 100 s flight.
    accel_gain_rad_s: 0.5
    mag_gain_rad_s: 0.3
    bias_gain_rad_s2: 0.03
    accel_reject_m_s2: 2.0             # skip accel correction when |f - a| differs from g by > 2 m/s^2
    # ... and outside near-hover (section 5.1: "when hovering"). 0.6 m/s^2: at 0.3 the gate closed on
    # the acceleration a 2 deg tilt error itself causes and the gyro bias then ran away (seed 2 of the
    # paper mission diverged); 0.6 still keeps manoeuvre accelerations (1.3-1.7 m/s^2) out.
    accel_gate_m_s2: 0.6
    # At rest on the ground (rotors idle) the gyro reading is the bias: learn it with a 0.5 s time
    # constant (stationary calibration, as PX4/ArduPilot do before take-off). 0.1 rad/s = 5.7 deg/s, above
    # 3 sigma of the BMI088's +-1 deg/s turn-on offset, below any real rotation of a landed vehicle.
    rest_bias_gain_rad_s: 2.0
    rest_gyro_max_rad_s: 0.1

guidance:
  vertical:
    max_accel_m_s2: 1.0      # Fig. 2 profiles: gentle for a 1.49 kg vehicle (10 % of g)
    max_speed_m_s: 2.5       # climb/descent speed limit (assumed; below the descent-in-own-wash regime)
  horizontal:
    max_tilt_deg: 10.0       # the reference acceleration's own budget: "moderate tilt" of the paper (calm air)
    max_tilt_rate_deg_s: 20.0
    max_speed_m_s: 5.0
    min_manoeuvre_s: 2.0
    max_manoeuvre_s: 120.0
    retarget_threshold_m: 0.05  # smaller horizontal changes are applied as a new hold point
    # The manoeuvre's TOTAL tilt (reference + wind share W5 from the disturbance estimate + own-motion drag
    # k v; docs/gnc.md sec. 8, B1-B2) is planned within control.max_tilt_deg minus this, stretching T_m
    # instead of clipping (the paper's Fig. 3 rule applied to the wind). 4 deg: the drag increment of the
    # 2 m/s design gust of config/environment.yaml at 10 m/s mean (0.97 m/s^2) is 4.3 deg of tilt at the
    # 23 deg hover tilt; rtk, 10 m/s x 8 headings x seeds 1-8: 6 deg 63/64 (a stretch past the next
    # setpoint), 4 deg 64/64, 3 deg 64/64. Inactive in calm air (the paper mission needs <= 20 deg).
    feedback_margin_deg: 4.0
  geofence_radius_m: 100.0   # horizontal distance from home
  min_altitude_m: 0.0
  max_altitude_m: 50.0
  landing_altitude_m: 0.05   # a target at or below this is a landing: the supervisor's descent to detected touchdown
  # Wind-envelope monitor (borea_sim/guidance/wind_monitor.py, docs/gnc.md section 7, eqs. W5-W7): the wind's
  # share of the horizontal disturbance estimate, a_w = d + k v, against the tilt authority g tan(tilt_max),
  # tilt_max = control.max_tilt_deg (the demand limit: the tilt control can use; passed in, not repeated here).
  wind_envelope:
    enabled: true
    drag_rate_per_s: 0.35    # nominal hover rotor-drag rate k of config/vehicle.yaml (GNC's model)
    limited_ratio: 0.8       # >= 80 % of the authority: no margin left for manoeuvres/gusts -> TILT_LIMITED
    exceeded_ratio: 1.0      # the wind alone needs the whole tilt limit ...
    drift_m: 3.0             # ... while it is not holding: horizontal tracking error >= 3 m (30x the RTK-hold error)
    hold_s: 3.0              # ... both for 3 s (longer than a 1-cos gust of MIL-F-8785C length) -> EXCEEDED: land
    filter_s: 1.0            # low-pass of the utilisation (turbulence at the 1.5 s accel crossover)

control:
  # Vertical law (27) at 0.02 s: exp(-w*0.02) for w = 1.5, 2.5 rad/s.
  vertical_eigenvalues: [0.9704, 0.9512]
  # Horizontal law (variable gains): w = 3, 5 rad/s (position), 15, 20 rad/s (attitude). Chosen by the
  # sweep in docs/gnc.md (ideal-sensor tracking of the paper mission); faster attitude poles saturate.
  horizontal_eigenvalues: [0.9418, 0.9048, 0.7408, 0.6703]
  # Spin law: w = 3, 4 rad/s.
  spin_eigenvalues: [0.9418, 0.9231]
  # Tilt: a SAFETY limit the true tilt must never exceed, and a DEMAND limit below it (PX4 separates them
  # the same way: MPC_TILTMAX_AIR for the position controller, the failure detector's FD_FAIL_R/P).
  # The safety limit is what campaigns test (success: true tilt <= safety_tilt_deg, docs/campaign.md).
  # Safety = demand + 3.0 deg: overshoot + RSS of two independent tilt-estimate errors, all measured
  # (docs/gnc.md sec. 8 "Demand and safety limits"; the criterion tests the true tilt, control acts on the
  # estimate): 0.2 + sqrt((1.7 sigma of the BMI088 zero-g offset = 1.95)^2 + (rotor drag read as tilt in
  # gusts, 2.1)^2) = 3.07 -> 3.0 deg.
  safety_tilt_deg: 37.0
  # Demand limit from the thrust headroom (borea_sim/control/authority.py, docs/gnc.md sec. 8 A1-A4): the
  # largest tilt at which the rotors, capped at max_thrust_ratio with the W9 attitude reserve (2.27 N per
  # rotor) on the most loaded one, still give 1 g of vertical acceleration above hover (the vertical
  # thrust-to-weight 2 asked of a controllable multirotor): acos(2 g / 23.69 m/s^2) = 34.1 -> 34 deg.
  # Bounds the horizontal laws' tilt demand (W8, EMC and PID); the envelope's usable tilt: the GNC's own
  # drag model holds a mean wind of W_h = 14.8 m/s at 34 deg (W1-W4, design/wind_envelope.py).
  max_tilt_deg: 34.0
  # Bound the whole tilt demand of the horizontal law (reference + position/velocity feedback), as a
  # vector, to max_tilt_deg: beyond the wind envelope the vehicle holds the limit and drifts instead of
  # tilting on into saturation and a flip (docs/gnc.md section 7, eq. W8). Inactive in calm air.
  limit_total_tilt: true
  # ... and the tilt error it acts on (eq. W9): k_q sin(8 deg) / T^2 = 63 rad/s^2, ~60 % of the ~100 rad/s^2
  # the rotors give (d f_hover / J_y), so a take-off into a strong wind (q_d steps by the drag tilt) does
  # not saturate the attitude loop (at 8 m/s, seed 6 still flipped without it). Inactive in calm air.
  max_tilt_error_deg: 8.0
  min_thrust_ratio: 0.05     # of the 4-rotor maximum thrust: keep the rotors spinning in flight
  max_thrust_ratio: 0.9      # leave 10 % for attitude control
  failsafe: descend          # cut | descend (on link loss in hardware mode; descend: the supervisor lands)
  # The control law: emc (paper section 6) | pid (the cascaded-PID baseline structured as PX4's
  # multicopter stack). `borea sim --controller` and the control node's `controller` parameter override it.
  law: emc
  pid:
    # Proportional gains are not set here: they are the unique cascade gains whose linear closed loop
    # (design model of (15)/(16) at hover) has exactly the eigenvalues above plus one eigenvalue per
    # integrator (docs/gnc.md section 7: rule, derivation and the resulting numbers).
    # Integrator eigenvalues exp(-w*0.02). A cascaded PI cannot keep EMC's eigenvalues with a faster
    # integrator (no real solution above w ~ 0.45 rad/s vertically, docs/gnc.md), so:
    velocity_integrator_eigenvalue: 0.9940   # w = 0.3 rad/s, horizontal and vertical velocity loops
    rate_integrator_eigenvalue: 0.9802       # w = 1.0 rad/s, roll/pitch rate loops
    yaw_rate_integrator_eigenvalue: 0.9940   # w = 0.3 rad/s, yaw rate loop
    # Rate-loop D on the measured rate (PX4 MC_ROLLRATE_D form: torque -= k_d * d(omega)/dt, i.e.
    # dimensionless here). 0 by the rule: on the design model (pure inertia behind the shared rotor
    # inverse) a D on the measurement only rescales the rate gain by 1/(1 + k_d); it is kept for plants
    # with residual actuator lag. Its derivative passes a first-order low-pass (PX4 MC_DTERM_CUTOFF
    # role), at 10 Hz: below the 25 Hz Nyquist of the 50 Hz control rate.
    rate_d: 0.0
    rate_d_cutoff_hz: 10.0
    # Roll/pitch rate-loop gain = the placed K_w (38.4 1/s) x this. The design model (pure inertia behind
    # the rotor inverse) leaves out the actuator's delay (ZOH + rotor ramp behind the deadbeat inverse of
    # (6), ~1.5 control steps); with it the rate loop at 38.4 1/s is unstable for an attitude-gain error of
    # +13 % (thrust coefficient x1.13 or inertia x0.89) and for rotors 30 % faster than the model (linear
    # analysis, docs/gnc.md section 5.1, eq. R6; borea_sim/design/tilt_robustness.py). 0.6 is the largest of
    # 1.0, 0.9, ..., 0.5 that keeps the loop stable over the dispersed range (gain ratio 0.75-1.4, rotor
    # time constant x0.7-1.6); gnss-grade campaigns: rotor saturation 88-93 % -> < 1 % in the worst runs.
    rate_gain_scale: 0.6
    # Body-rate setpoint limits: PX4 defaults MC_ROLLRATE_MAX = MC_PITCHRATE_MAX = 220 deg/s,
    # MC_YAWRATE_MAX = 200 deg/s.
    max_rate_rad_s: [3.84, 3.84, 3.49]
    # Integrator clamps. Velocity: the integrator is the PID's only disturbance estimate, so it must hold
    # the wind's whole share up to the envelope: g tan(control.max_tilt_deg = 34) = 6.61 -> 6.7 m/s^2
    # (the mean wind W_h = 14.8 m/s of the GNC's drag model; was 2.0, below the 2.75 of 7 m/s).
    # Rate: 20 rad/s^2 x J_x = 0.34 N m, ~20 % of the roll authority at hover (d/2 x 2 x m g/4 = 1.8 N m).
    velocity_integrator_limit_m_s2: 6.7
    rate_integrator_limit_rad_s2: 20.0
    # EMC's jerk/snap feed-forward (the reference's tilt rate and tilt acceleration, P1-P2 of docs/gnc.md
    # sec. 7) on the rate loop: the same feed-forward as EMC, so the comparison is of the feedback laws.
    jerk_snap_feedforward: true

# Flight supervisor (borea_sim/supervisor, docs/supervisor.md): phases, pre-arm checks, landing, land detector.
supervisor:
  # Landing descent (PX4 land mode / ArduPilot LAND): descend at descent_speed above slow_altitude (the
  # estimate, or the ultrasound where it sees the ground nearer), at land_speed below, until touchdown is
  # DETECTED -- never stop on an estimated ground. 1.0 m/s: the campaign's touchdown limit, so a height
  # estimate too high by more than slow_altitude still meets the ground within it (ArduPilot's upper stage,
  # WP_SPD_DN, defaults to 1.5 m/s; PX4's MPC_Z_V_AUTO_DN to 1.0 m/s).
  descent_speed_m_s: 1.0
  # ArduPilot LAND_SPEED default 50 cm/s (PX4 MPC_LAND_SPEED 0.7 m/s); the link-loss descent's old speed.
  land_speed_m_s: 0.5
  # PX4 MPC_LAND_ALT2 default 5 m (ArduPilot LAND_ALT_LOW 10 m); measured touchdowns 0.31-0.78 m/s with it
  # (gnss grade, 7-9 m/s, docs/supervisor.md).
  slow_altitude_m: 5.0
  # Backstop: the descent reference stops 12.6 m below home (3 sigma of the gnss grade's 4.2 m vertical fix
  # sigma, config/sensor_grades.yaml: an estimate that far off is not credible) with an ERROR event.
  overrun_m: 12.6
  # External failsafe (ground link lost, Supervisor.request_failsafe HOLD_THEN_LAND): hold this long, then
  # land. 5 s = ArduPilot's FS_GCS_TIMEOUT default: time for a flapping link to come back before landing.
  failsafe_hold_s: 5.0
  # A better wind-envelope status is reported once it held this long (a worse one at once): near its
  # thresholds the monitor flickers several times a second (measured in a realtime take-off at load 30).
  envelope_calm_s: 1.0
  # Pre-arm "height estimate settled" (PX4 COM_ARM_EKF_HGT): |vertical model error (23)| at rest below this.
  # 0.5 m: half the land detector's stranded_height_m, so an estimate still moving at take-off cannot read
  # a grounded vehicle as aloft; 1.7x the gnss grade's 0.3 m epoch noise, so a settled estimate passes.
  prearm_max_height_model_error_m: 0.5
  # The landing descent's reference leads the height estimate by at most this (PX4 land mode flies a velocity
  # setpoint): 1.5x land_detector.contact_error_m, so the "not following" contact test still fires; chasing
  # it adds at most k_z/k_v x 0.3 = 0.94 1/s x 0.3 m = 0.28 m/s to land_speed_m_s (control.vertical_eigenvalues).
  max_descent_lead_m: 0.3
  land_detector:
    # PX4 LNDMC_Z_VEL_MAX default 0.5 m/s (v1.12; 0.25 in later releases): vertical speed estimate bound.
    # 0.5 for the gnss grade's velocity-estimate noise.
    max_vertical_speed_m_s: 0.5
    max_horizontal_speed_m_s: 1.5   # PX4 LNDMC_XY_VEL_MAX default
    # Thrust acceleration below this fraction of g: the ground carries the weight. PX4: thrust below
    # MPC_THR_MIN + LNDMC_LOW_T_THR (0.3) x (hover - min) = 0.12 + 0.3 x 0.38 = 0.23 of full = ~0.46 of hover.
    low_thrust_ratio: 0.5
    # The descent reference has passed this far below the estimate: the vehicle no longer follows it
    # (PX4's "hit ground"). 0.2 m: 4x the RTK-grade vertical tracking error in a descent (docs/gnc.md).
    contact_error_m: 0.2
    # ... or the ultrasound reads the ground: an echo at or below 0.25 m (the MB1242 reports nothing closer
    # than its 0.20 m minimum, config/sensors.yaml: -inf), from the last 0.5 s (5 pings at 10 Hz; a +inf
    # dropout is no information and skipped).
    ground_range_m: 0.25
    range_fresh_s: 0.5
    dwell_s: 1.0                    # PX4 LNDMC_TRIG_TIME default: all conditions held 1 s
    # Outside a landing (take-off, mission): the ultrasound reads the ground for dwell_s while the estimate
    # is this far above the arming point -> on the ground, disarm (PX4 auto-disarms on a detected landing in
    # any mode, COM_DISARM_LAND). 1 m: 5x the rtk vertical tracking error, 5x the MB1242 minimum range;
    # seen with the gnss grade on weak propulsion (its estimate climbs with the model, the vehicle not).
    stranded_height_m: 1.0
