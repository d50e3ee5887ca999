# Monte Carlo dispersions of the Borea plant (borea_sim/campaign/dispersions.py; `borea campaign`).
# Only the PLANT and the sensors are dispersed: navigation, guidance and control keep the nominal
# config/*.yaml (run_batch(cfg, ..., plant_cfg=dispersed)). Every entry names the source of its range.
# Distributions: uniform(low, high), normal(mean, std), truncnormal(mean, std, low, high),
# rayleigh(scale[, high]), randint(low, high) (inclusive), choice(values), constant(value).
# Nominal values for reference: m = 1.49 kg, J = (0.017, 0.018, 0.027) kg m^2 (paper Table 1);
# rotor time constant 1/q = 0.1125 s, c_f = 1.333e-5 N/(rad/s)^2 (derived in borea_sim/plant/vehicle.py);
# drag k = 0.35 1/s, C_d A = (0.015, 0.015, 0.04) m^2 (config/vehicle.yaml); 3S pack 11.1 V, ideal supply.

parameters:
  mass_kg:
    dist: uniform
    low: 1.34
    high: 1.64
    source: "+-10 % of Table 1's 1.49 kg: 3S packs of 2200-3300 mAh weigh 175-260 g, plus cabling/payload"
  inertia_scale:
    dist: uniform
    low: 0.85
    high: 1.15
    source: "+-15 % per axis: CAD inertia without wiring/battery strap vs bifilar-pendulum identification"
  rotor_time_constant_scale:
    dist: uniform
    low: 0.7
    high: 1.6
    source: "ESC firmware (damped light / regenerative braking) and battery sag change the 2212 motor's step response; issue 9 spot check +60 %"
  thrust_coefficient_scale:
    dist: truncnormal
    mean: 1.0
    std: 0.05
    low: 0.85
    high: 1.15
    source: "UIUC propeller DB: static C_T of the APC 10x7E varies ~5 % over 4000-6500 RPM; air density -10..35 degC is +-8 %"
  torque_coefficient_scale:
    dist: truncnormal
    mean: 1.0
    std: 0.07
    low: 0.8
    high: 1.2
    source: "UIUC propeller DB: C_P spread over the RPM band is larger than C_T's (~7 %)"
  weak_rotor:
    dist: randint
    low: 1
    high: 4
    source: "any one of the four rotors, equally likely"
  weak_rotor_thrust_scale:
    dist: uniform
    low: 0.85
    high: 1.0
    source: "ASSUMPTION: a chipped/bent propeller or worn bearing loses up to 15 % of thrust before a pilot notices"
  rotor_misalignment_rad:
    dist: truncnormal
    mean: 0.0
    std: 0.0087
    low: -0.026
    high: 0.026
    source: "ASSUMPTION: 0.5 deg 1-sigma (1.5 deg max) motor-mount tilt of a carbon-arm frame; config/vehicle.yaml assumes +-0.2 deg"
  com_offset_m:
    dist: uniform
    low: -0.01
    high: 0.01
    source: "ASSUMPTION: battery placed on its strap within +-1 cm of the frame centre (x, y, and z)"
  wind_speed_m_s:
    dist: uniform
    low: 0.0
    high: 15.0
    source: "calm to 15 m/s (issue 17: Beaufort 7 'near gale' begins at 13.9 m/s, WMO No. 8), uniform to cover the envelope and beyond it (not a site climatology). The envelope is not written here: each row's wind_envelope_m_s is computed from the GNC's own drag model at its tilt demand limit (campaign/wind_exposure.py, hover_wind_limit) and report.md states it and splits the runs inside / outside it"
  wind_from_deg:
    dist: uniform
    low: 0.0
    high: 360.0
    source: "any direction (meteorological: from, clockwise from north)"
  turbulence_w20_per_wind_speed:
    dist: uniform
    low: 0.72
    high: 0.80
    source: "MIL-F-8785C sec. 3.7.2: W20 is the mean wind at 20 ft (6.1 m), so the turbulence follows the drawn wind (before: W20 drawn independently, i.e. calm air with moderate turbulence). Log profile u(z) ~ ln(z/z0) from 6.1 m to the 30 m turbulence altitude of config/environment.yaml: ln(6.1/z0)/ln(30/z0) = 0.72 (z0 = 0.1 m, crops) to 0.80 (z0 = 0.01 m, open flat ground)"
  gust_amplitude_m_s:
    dist: uniform
    low: 0.0
    high: 5.0
    source: "ASSUMPTION: discrete 1-cos gust (MIL-F-8785C sec. 3.7.3 shape) up to ~2 sigma_u of moderate turbulence at 30 m"
  gust_from_deg:
    dist: uniform
    low: 0.0
    high: 360.0
    source: "any direction"
  gust_start_s:
    dist: uniform
    low: 5.0
    high: 95.0
    source: "anywhere in the paper mission's 100 s (Table 2), after take-off"
  gust_duration_s:
    dist: uniform
    low: 1.0
    high: 5.0
    source: "MIL-F-8785C gust lengths d_m of 10-50 m at the mission's few m/s to 10 m/s relative airspeed"
  noise_seed:
    dist: randint
    low: 0
    high: 2147483647
    source: "independent sensor noise, bias drift and turbulence realisation per run"
  accel_bias_m_s2:
    dist: normal
    mean: 0.0
    std: 0.196133
    source: "BMI088 data sheet zero-g offset +-20 mg typ., as 1-sigma (config/sensors.yaml)"
  gyro_bias_rad_s:
    dist: normal
    mean: 0.0
    std: 0.01745329
    source: "BMI088 data sheet zero-rate offset +-1 deg/s typ., as 1-sigma (config/sensors.yaml)"
  initial_position_m:
    dist: uniform
    low: -5.0
    high: 5.0
    source: "ASSUMPTION: take-off anywhere on a 10 m x 10 m pad area around the home point O"
  initial_yaw_deg:
    dist: uniform
    low: -180.0
    high: 180.0
    source: "any heading at take-off"
  # --- the drag model: what sets the wind envelope; the GNC keeps config/vehicle.yaml's k and C_d A
  rotor_drag_rate_scale:
    dist: uniform
    low: 0.57
    high: 1.43
    source: "config/vehicle.yaml: identified linear drag rates of 0.5-2 kg quadrotors span 0.2-0.5 1/s around the assumed 0.35 1/s (factor 0.57-1.43)"
  parasitic_drag_area_scale:
    dist: uniform
    low: 0.5
    high: 1.5
    source: "bluff-body C_d 0.5-1.5 for the hub, battery and arms (Hoerner, Fluid-Dynamic Drag, 1965) around the assumed 1.0, and the frontal areas are estimates from the frame"
  # --- propulsion: motor gain and the battery (borea_sim/plant/battery.py; nominal = the ideal supply of eq. 6)
  motor_gain_scale:
    dist: uniform
    low: 0.92
    high: 1.08
    source: "ASSUMPTION: hobby outrunners are sold with KV within about +-5 % (SunnySky X2212 KV980 lot spread) plus ESC output-stage losses of a few %; factor on b of (6)"
  battery_open_circuit_V:
    dist: uniform
    low: 10.8
    high: 12.6
    source: "3S LiPo resting voltage 3.6-4.2 V/cell (4.2 V full charge is the LiPo charge limit; 3.6 V ~ 20 % charge left): where in its discharge the pack is at take-off"
  battery_internal_resistance_ohm:
    dist: uniform
    low: 0.02
    high: 0.10
    source: "ASSUMPTION from charger IR readings of 3S 2200 mAh 25-35C packs (no data sheet quotes one): ~3-10 mOhm/cell new, 15-30 mOhm/cell aged, plus ~10 mOhm of connectors and wiring"
  # --- GNSS error (the plant's receiver; the navigation keeps its nominal design, the fix reports its own accuracy)
  gnss_accuracy_scale:
    dist: uniform
    low: 0.5
    high: 2.0
    source: "ASSUMPTION: data-sheet CEPs are open-sky 24 h statistics (ZED-F9P UBX-17051259, NEO-M8 UBX-15031086); a flight sees a better or a worse sky (multipath near trees and buildings) by about a factor 2"
  gnss_correlation_time_scale:
    dist: uniform
    low: 0.5
    high: 2.0
    source: "ASSUMPTION: the Gauss-Markov correlation times of config/sensors.yaml (60 s RTK, 300 s standalone) are themselves assumptions; GM models in the literature span 100-1000 s"
