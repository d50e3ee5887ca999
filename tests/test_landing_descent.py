"""The landing descent's reference waits for the vehicle (issue 17; borea_sim/supervisor/supervisor.py,
``supervisor.max_descent_lead_m``).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 61, gnss grade,
an envelope landing at 14.1 m/s mean wind: tilted beyond the ultrasound's trusted tilt, the height estimate
is held up by the GNSS height (it runs up to 1.7 m above the truth near the ground) while the velocity
estimate (GNSS Doppler) stays right. The descent reference ran on at 0.5 m/s, the estimate lagged it by
0.5-0.6 m and the vertical law's position gain chased it at 1.0-1.1 m/s: touchdown at 1.15 m/s. With the
reference bounded to 0.3 m below the estimate the vehicle descends at the scheduled speed plus at most
the bounded chase, and touches down softly.
"""

from __future__ import annotations

import numpy as np

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.simulation import load_sim_config, run_batch

#: run 61 of that campaign (default dispersions)
RUN_61 = {
    "mass_kg": 1.5091644894191694, "inertia_scale_x": 0.9923908147173424,
    "inertia_scale_y": 1.1182225043303986, "inertia_scale_z": 1.1065932370121854,
    "rotor_time_constant_scale": 0.8368927244278035, "thrust_coefficient_scale": 0.9290279766744152,
    "torque_coefficient_scale": 1.0157682075376628, "weak_rotor": 1,
    "weak_rotor_thrust_scale": 0.926518055148733, "rotor_misalignment_rad_1_phi": -0.02503230519578776,
    "rotor_misalignment_rad_1_theta": 0.005687325055849884,
    "rotor_misalignment_rad_2_phi": 0.011273406966112402,
    "rotor_misalignment_rad_2_theta": 0.007726258413335621,
    "rotor_misalignment_rad_3_phi": 0.0038396575251728442,
    "rotor_misalignment_rad_3_theta": -0.001748847705815366,
    "rotor_misalignment_rad_4_phi": -0.0050889025873661784,
    "rotor_misalignment_rad_4_theta": -0.006764030185795111, "com_offset_m_x": 0.004803472575473103,
    "com_offset_m_y": 0.0029387538042229527, "com_offset_m_z": 0.007664233425673317,
    "wind_speed_m_s": 14.13561973869188, "wind_from_deg": 229.49162763966896,
    "turbulence_w20_per_wind_speed": 0.7569715193095891, "gust_amplitude_m_s": 2.1263911549511323,
    "gust_from_deg": 183.9613858126535, "gust_start_s": 63.97287404689707,
    "gust_duration_s": 2.3159691976546255, "noise_seed": 1716714694, "accel_bias_m_s2_x": 0.18224296088889574,
    "accel_bias_m_s2_y": 0.04642855772539554, "accel_bias_m_s2_z": -0.09351349821391242,
    "gyro_bias_rad_s_x": 0.003987325767239916, "gyro_bias_rad_s_y": 0.007061645893705909,
    "gyro_bias_rad_s_z": 0.022211350304749064, "initial_position_m_x": 4.407393319540327,
    "initial_position_m_y": 0.9849213429915382, "initial_yaw_deg": -150.57209479737224,
    "rotor_drag_rate_scale": 0.9478640887760157, "parasitic_drag_area_scale": 1.499137016146039,
    "motor_gain_scale": 0.9799978595831923, "battery_open_circuit_V": 11.273012476184238,
    "battery_internal_resistance_ohm": 0.08124889262553402, "gnss_accuracy_scale": 1.698483005511362,
    "gnss_correlation_time_scale": 0.5308227614136092,
}


def test_envelope_landing_in_strong_wind_descends_at_the_scheduled_speed():
    cfg = load_sim_config(sensor_grade="gnss")
    scenario = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, scen, seed = apply_draw(RUN_61, cfg, scenario)
    r = run_batch(cfg, scen, seed=seed, duration_s=27.0, plant_cfg=plant_cfg)
    d = r.log.data[: r.log.n]
    col = {c: d[:, COLUMNS.index(c)] for c in ("t", "z", "vz", "z_est", "z_ref", "on_ground")}
    texts = [e.text for e in r.events]
    assert any("landed: disarmed" in t for t in texts), texts
    lead = cfg.gnc.supervisor.max_descent_lead_m
    landing = [e.stamp_ns / 1e9 for e in r.events if "-> land:" in e.text]
    assert landing
    low = (col["t"] > landing[0] + 1.0) & (col["z"] < 3.0) & (col["on_ground"] == 0)
    assert low.any()
    # the reference never ran further below the estimate than the bound (one tick of descent aside) ...
    assert np.all(col["z_est"][low] - col["z_ref"][low] <= lead + 0.05)
    # ... and the last 3 m are flown below the campaign's 1 m/s touchdown limit (was 1.0-1.1 m/s)
    assert -col["vz"][low].min() < 1.0
    first = np.argmax(col["on_ground"] == 1)
    assert -col["vz"][max(first - 1, 0)] < 1.0
