# Sensor models of the Borea quadrotor (borea_sim.sensors.imu / gps / ultrasound / magnetometer).
# SI units throughout; each value names its source: a datasheet (DS), a derivation, or an
# ASSUMPTION with its reasoning. Unit conversions use g0 = 9.80665 m/s^2 (standard gravity).
# Datasheet figures are "typical" values; a "typ. ±x" offset/tolerance is read as a 1-sigma spread
# drawn once per seed. See docs/sensors.md for the derivations.

imu:
  part: "Bosch Sensortec BMI088"         # DS: BMI088 data sheet BST-BMI088-DS001 (Tables 1-2)
  rate_hz: 200                           # = plant rate (paper Table 2: time unit 5 ms); one sample per step
  accel:                                 # accelerometer; unit u = m/s^2 (specific force)
    range: 235.3596                       # [m/s^2] DS: ±24 g range setting (ACC_RANGE = 0x03) × g0; chosen to avoid clipping under propeller vibration
    bits: 16                              # DS: 16-bit output (±24 g → 1365 LSB/g)
    noise_density: 1.71616e-3             # [m/s^2/sqrt(Hz)] DS: output noise density 175 µg/√Hz (typ.) × g0
    bias_instability: 3.92266e-4          # [m/s^2] DERIVED: 40 µg = DS zero-g offset temp. drift TCO 0.2 mg/K × ASSUMED 0.2 K in-flight temperature wander (DS gives no accel bias stability)
    bias_instability_tau_s: 100.0         # ASSUMPTION: thermal time constant of a small IMU board ~100 s
    bias_random_walk: 1.13237e-5          # [m/s^3/sqrt(Hz)] DERIVED: K = floor·√(3/3600 s) — RRW line meets the floor at τ = 1 h (no DS value)
    turn_on_bias_std: 0.196133            # [m/s^2] DS: zero-g offset ±20 mg (typ.) × g0, as 1-σ
    scale_factor_std: 0.005               # ASSUMPTION: 0.5 %, same order as the DS cross-axis figure
    cross_axis_std: 0.005                 # ASSUMPTION: 0.5 % cross-axis sensitivity (order of the DS value)
  gyro:                                  # gyroscope; unit u = rad/s (angular rate)
    range: 34.906585                      # [rad/s] DS: ±2000 °/s range (16.384 LSB/°/s), the default setting
    bits: 16                              # DS: 16-bit output
    noise_density: 2.443461e-4            # [rad/s/sqrt(Hz)] DS: rate noise density 0.014 °/s/√Hz (typ.)
    bias_instability: 9.69627e-6          # [rad/s] DS: bias stability 2 °/h (typ.), read as the Allan-deviation floor
    bias_instability_tau_s: 300.0         # ASSUMPTION: puts the GM Allan peak at ~570 s, where the DS white noise (0.014 °/s/√Hz) falls to ~2 °/h
    bias_random_walk: 2.79907e-7          # [rad/s^2/sqrt(Hz)] DERIVED: K = floor·√(3/3600 s) (no DS value)
    turn_on_bias_std: 0.01745329          # [rad/s] DS: zero-rate offset ±1 °/s (typ.), as 1-σ
    scale_factor_std: 0.01                # DS: sensitivity tolerance ±1 % (typ.), as 1-σ
    cross_axis_std: 0.005                 # ASSUMPTION: 0.5 % cross-axis sensitivity (order of the DS value)

gps:
  part: "u-blox ZED-F9P (RTK fixed)"     # DS: ZED-F9P data sheet UBX-17051259
  rate_hz: 10                            # DS allows up to 20 Hz in RTK; 10 Hz is the usual RTK setting and divides 200 Hz
  latency_s: 0.05                        # ASSUMPTION: time-of-validity → UART delivery; NAV-PVT + NAV-HPPOSLLH (~144 B) at 115200 Bd take ~12.5 ms plus the receiver's solution time; 50 ms bounds both and is 10 plant steps
  horizontal_cep_m: 0.010                # DS: RTK horizontal accuracy 0.01 m + 1 ppm CEP
  horizontal_cep_ppm: 1.0                # DS: the + 1 ppm term (of the baseline to the base station)
  baseline_m: 1000.0                     # ASSUMPTION: RTK base within 1 km of the flying field
  vertical_to_horizontal: 2.0            # ASSUMPTION: vertical σ ≈ 2 × horizontal (GNSS VDOP/HDOP ~ 2; DS quotes horizontal only)
  white_std_m: 0.002                     # ASSUMPTION: carrier-phase tracking noise, mm level, epoch to epoch; the rest of σ is correlated
  correlation_time_s: 60.0               # ASSUMPTION: RTK errors are dominated by multipath and residual atmosphere, correlated over ~1 min for a slowly moving antenna
  status: 2                              # sensor_msgs/NavSatStatus STATUS_GBAS_FIX (RTK)
  velocity_accuracy_m_s: 0.05            # DS: velocity accuracy 0.05 m/s (50 % @ 30 m/s); Doppler, per-axis sigma 0.05/1.1774 = 0.042 m/s, vertical x vertical_to_horizontal

ultrasound:
  part: "MaxBotix MB1242 I2CXL-MaxSonar-EZ4"   # DS: I2CXL-MaxSonar-EZ series data sheet
  rate_hz: 10                            # ASSUMPTION: 100 ms per range command, so late echoes of the previous ping die out (the DS allows faster); divides 200 Hz
  min_range_m: 0.20                      # DS: minimum reported distance 20 cm
  max_range_m: 7.65                      # DS: maximum range 765 cm
  resolution_m: 0.01                     # DS: 1 cm resolution
  beam_half_angle_rad: 0.1745            # ASSUMPTION: ~10°, read off the EZ4 (narrowest) beam-pattern chart of the DS
  noise_std_m: 0.005                     # ASSUMPTION: 5 mm — ~0.2 % speed-of-sound residual at 2 m plus echo-timing jitter
  dropout_probability: 0.02              # ASSUMPTION: 2 % missed echoes (grass, propeller wash), reported as no return (+inf)

magnetometer:
  part: "Bosch Sensortec BMM150"         # DS: BMM150 data sheet BST-BMM150-DS001
  rate_hz: 20                            # DS: "high accuracy" preset, ODR 20 Hz (multi-rate w.r.t. the 50 Hz control)
  range_xy_T: 1.3e-3                     # DS: ±1300 µT (x, y)
  range_z_T: 2.5e-3                      # DS: ±2500 µT (z)
  resolution_T: 3.0e-7                   # DS: resolution ~0.3 µT
  noise_std_T: 3.0e-7                    # DS: RMS noise 0.3 µT in the high-accuracy preset
  hard_iron_std_T: 1.0e-6                # ASSUMPTION: 1 µT residual hard iron after a sphere-fit compass calibration (~2.5° heading per µT: 22.9 µT horizontal field here)
  soft_iron_scale_std: 0.01              # ASSUMPTION: 1 % residual soft-iron scale per axis
  soft_iron_cross_std: 0.005             # ASSUMPTION: 0.5 % residual soft-iron coupling
  hard_iron_T: null                      # null: draw once per seed from hard_iron_std_T; or [x, y, z] in tesla
  soft_iron_matrix: null                 # null: draw once per seed; or 9 values, row-major 3x3 (symmetric)
