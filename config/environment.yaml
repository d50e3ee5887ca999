# Environment of the Borea plant simulator: gravity, air, wind (borea_sim/plant/wind.py).
# Frames: wind vectors are in L = ENU (x east, y north, z up), the velocity of the air w.r.t. ground.

# Standard gravity g_n (CGPM 1901, ISO 80000-3). The paper's g in eq. (3) is "local gravity"; replace
# with a local value (e.g. WGS-84 normal gravity at the test site) if wanted -- vehicle hover point follows.
gravity_m_s2: 9.80665

# ISA sea-level density (ICAO Doc 7488, 15 degC, 101325 Pa). Used for C_T/C_P -> c_f/c_m and body drag.
air_density_kg_m3: 1.225

wind:
  # Master switch: false = still air (mean, turbulence and gusts all off).
  enabled: true
  # Mean wind in L, m/s: a light breeze (Beaufort 1-2) from the south-west, assumed for the test site.
  mean_L_m_s: [1.0, 0.5, 0.0]
  turbulence:
    enabled: true
    # MIL-F-8785C sec. 3.7.2 low-altitude model: "light" turbulence has W20 = 15 kt = 7.717 m/s
    # (wind speed at 20 ft); sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    # L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft). Computed in wind.dryden_low_altitude().
    w20_m_s: 7.717
    # Reference altitude for the scale lengths: the paper's mission altitude (Fig. 2, 15-30 m).
    altitude_m: 30.0
    # Frozen-turbulence airspeed V for tau = L / V: a few m/s (mean wind plus the paper's manoeuvres).
    reference_speed_m_s: 5.0
  # Discrete "1 - cos" gusts (MIL-F-8785C sec. 3.7.3 shape, full rise-and-return), times from t = 0.
  # One moderate gust during the mission's second horizontal displacement (assumed scenario value).
  gusts:
    - start_s: 70.0
      duration_s: 3.0
      amplitude_L_m_s: [2.0, 0.0, 0.0]
