# Borea quadrotor: primitives of the nonlinear plant (borea_sim/plant/vehicle.py derives c_f, c_m, J_r, q, b, c_w).
# Body frame B = FLU, "+" layout (eq. 9): rotor 1 front (+x), 2 left (+y), 3 rear (-x), 4 right (-y).

mass_kg: 1.49                       # Table 1, row 0
inertia_kg_m2: [0.017, 0.018, 0.027]  # Table 1, rows 1-3 (principal, body x/y/z; rotors excluded, eq. 7)
frame_diameter_m: 0.5               # Table 1, row 4: rotor-hub to rotor-hub distance d (arm d/2)
# Moment sign s_k of eq. (9), B_mz = [-1 1 -1 1]: reaction torque of rotor k on the body is
# s_k c_m omega_k^2 b3; rotor k spins about sigma_k b3 with sigma_k = -s_k.
spin_sign: [-1, 1, -1, 1]
# Thrust-axis misalignment (phi_k, theta_k) of eq. (2), rad, v_k = X(phi_k) Y(theta_k) b3.
# Assumed motor-mount tolerance of about +/-0.2 deg (one fixed draw, not identified on the vehicle).
rotor_misalignment_rad:
  - [0.0035, -0.0017]
  - [-0.0026, 0.0009]
  - [0.0017, 0.0035]
  - [-0.0009, -0.0026]
# Include the reaction torque -J_r sigma_k omega_k' b3 of accelerating rotors (physics; absent in eq. 7).
rotor_reaction_torque: true

aerodynamics:
  # Whole-vehicle linear drag rate k at hover (a = -k v_air in the rotor plane), 1/s. Assumed typical of
  # identified 0.5-2 kg quadrotors (order 0.2-0.5 1/s; Martin & Salaun 2010 form d_k = -c_w omega_k w_perp).
  rotor_drag_rate_per_s: 0.35
  # Parasitic C_d A per body axis, m^2: bluff-body C_d ~ 1.0 (Hoerner, Fluid-Dynamic Drag, 1965) times
  # frontal areas estimated from the frame: hub+battery+arms ~0.015 m^2 side-on, ~0.04 m^2 from above.
  parasitic_drag_area_m2: [0.015, 0.015, 0.04]

propeller:
  # Table 1 rows 5-6: 0.25 m x 0.18 m pitch, i.e. the APC 10x7E (Thin Electric, 10 in x 7 in).
  diameter_m: 0.25
  pitch_m: 0.18
  blades: 2
  # Static coefficients of the APC Thin Electric 10x7, UIUC Propeller Database vol. 1 (Brandt & Selig),
  # static run apce_10x7_static_pg0811, 4000-6000 RPM band, rounded (C_T = T/(rho n^2 D^4),
  # C_P = P/(rho n^3 D^5), n in rev/s). Figure of merit C_T^1.5 sqrt(2/pi)/C_P = 0.58 (plausible).
  thrust_coefficient: 0.110
  power_coefficient: 0.050
  mass_kg: 0.020                    # APC catalogue weight of the 10x7E, about 0.7 oz

motor:
  # SunnySky X2212-13 KV980 outrunner (manufacturer spec table: KV 980, internal resistance 133 mOhm,
  # idle current 0.3 A at 10 V, 56 g), a 2212-class motor usual with 10 in props on 3S.
  kv_rpm_per_V: 980.0
  winding_resistance_ohm: 0.133
  no_load_current_A: 0.3
  # Rotating bell (can, magnets, shaft) of a 2212 outrunner: ~25 g at the 27.5 mm can's radius.
  bell_mass_kg: 0.025
  bell_radius_m: 0.0135
  # 3S LiPo nominal 3 x 3.7 V; the ESC command is V_k in [0, V_max] (eq. 6).
  supply_voltage_V: 11.1
