# Sensor grades (borea_sim.sensors.grades): each grade overrides keys of config/sensors.yaml, section by
# section. Loaded strictly: an unknown grade, section or key is a ConfigError. `borea sim --sensors GRADE`,
# `load_sim_config(..., sensor_grade=GRADE)`, `borea campaign --sensors rtk|gnss|paper|all`.
# Derivations: docs/sensors.md, section "Sensor grades". CEP -> per-axis sigma: for a circular normal,
# CEP50 = sigma * sqrt(2 ln 2) = 1.1774 sigma (borea_sim.sensors.gps.CEP_PER_SIGMA).

# Today's profile: config/sensors.yaml unchanged (u-blox ZED-F9P RTK fixed, BMI088 at datasheet values).
rtk: {}

# A standard single-frequency (L1) receiver, standalone fix, at its datasheet accuracy and rate.
gnss:
  gps:
    part: "u-blox NEO-M8N (standalone GPS+GLONASS)"   # DS: NEO-M8 data sheet UBX-15031086
    rate_hz: 10                  # DS: max navigation update rate 10 Hz (concurrent GNSS); divides 200 Hz and = gnc.yaml navigation.position_measurement_period_s
    latency_s: 0.05              # ASSUMPTION: as rtk; NAV-PVT (100 B) at 115200 Bd ~9 ms plus the solution time
    horizontal_cep_m: 2.5        # DS: horizontal position accuracy 2.5 m CEP (GPS & GLONASS, autonomous; 2.0 m with SBAS) -> sigma_h = 2.5/1.1774 = 2.123 m per axis
    horizontal_cep_ppm: 0.0      # no base station
    baseline_m: 0.0              # no base station
    vertical_to_horizontal: 2.0  # ASSUMPTION: the DS quotes horizontal only; VDOP/HDOP ~ 2 for open sky -> sigma_v = 4.247 m
    white_std_m: 0.3             # ASSUMPTION: epoch-to-epoch code-tracking noise of a carrier-smoothed L1 C/A fix (~0.3 m); the rest of sigma is correlated
    correlation_time_s: 300.0    # ASSUMPTION: standalone errors are dominated by ionosphere, troposphere, ephemeris/clock residuals and multipath, correlated over minutes (GM models use 100-1000 s)
    status: 0                    # sensor_msgs/NavSatStatus STATUS_FIX (unaugmented)
    velocity_accuracy_m_s: 0.05  # DS: velocity accuracy 0.05 m/s (50 % @ 30 m/s), Doppler: as good as RTK's

# What the paper's section 7 simulation assumes: "just accelerometer integration (no fusion with GPS).
# Accelerometer errors were simulated according to data sheet values ... Also the attitude was obtained by
# gyro integration." Our navigation cannot run without position fixes (its predictors are corrected only by
# GNSS/ultrasound), so `paper` = the datasheet IMU *noise* with no uncalibrated offsets, plus a position
# "fix" whose error is what pure accelerometer integration of that noise gives over the mission.
paper:
  imu:
    part: "Bosch Sensortec BMI088 (paper: datasheet noise only)"
    # Pure integration over 100 s cannot have contained the DS turn-on offsets: 20 mg gives
    # 0.5*0.196*100^2 ~ 1 km of position drift, 1 deg/s gives 100 deg of attitude drift; the paper's vehicle
    # tracks its references (Fig. 5), so its simulated errors were the DS noise figures only.
    # Not datasheet values (derived in sensors.yaml): bias_instability (accel) and bias_random_walk, left
    # out as "according to data sheet values".
    accel:
      turn_on_bias_std: 0.0
      scale_factor_std: 0.0
      cross_axis_std: 0.0
      bias_instability: 0.0
      bias_random_walk: 0.0
    gyro:
      turn_on_bias_std: 0.0
      scale_factor_std: 0.0
      cross_axis_std: 0.0
      bias_random_walk: 0.0
    # Kept from sensors.yaml (DS): accel 175 ug/sqrt(Hz), gyro 0.014 deg/s/sqrt(Hz), gyro bias stability 2 deg/h,
    # ranges and 16-bit quantisation.
  gps:
    part: "paper: accelerometer-integration position (no GNSS receiver)"
    rate_hz: 10                  # = gnc.yaml navigation.position_measurement_period_s (0.1 s), the rate the predictors are designed for
    latency_s: 0.0               # integrated on board: no receiver latency
    # DERIVED: double integration of accelerometer white noise N = 175 ug/sqrt(Hz) * g0 = 1.71616e-3 m/s^2/sqrt(Hz)
    # gives a position error of variance N^2 t^3 / 3 at time t; its RMS over a T = 100 s mission (Table 2) is
    # N sqrt(T^3/12) = 0.4954 m per axis -> CEP = 1.1774 * 0.4954 = 0.5833 m.
    horizontal_cep_m: 0.5833
    horizontal_cep_ppm: 0.0
    baseline_m: 0.0
    vertical_to_horizontal: 1.0  # DERIVED: the same accelerometer noise on every axis
    white_std_m: 0.001           # DERIVED: the integrated error is smooth (epoch-to-epoch change ~ N sqrt(t) * 0.1 s ~ 2 mm at t = 100 s)
    correlation_time_s: 100.0    # DERIVED: a double-integrated random walk is correlated over the whole mission (T = 100 s)
    status: 0                    # a plain fix (STATUS_FIX)
    # DERIVED: the single integral of the same noise, RMS over T = 100 s: N sqrt(T/2) = 0.0121 m/s per axis
    # (x 1.1774 as an accuracy figure); what accelerometer-integrated velocity would give
    velocity_accuracy_m_s: 0.0143
