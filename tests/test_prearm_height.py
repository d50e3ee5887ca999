"""Pre-arm "height estimate settled" (issue 17; borea_sim/supervisor/prearm.py, PX4's COM_ARM_EKF_HGT).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 56, gnss grade,
3.2 m/s: its first fix is ~15 m off (gnss_accuracy_scale 1.9) and the slow vertical predictor is still
converging at rest (model error (23) +4.3 m) when the alignment completes at 3 s. It took off on that
estimate, rose 0.2 m, was read "on the ground while flying" (the estimate 2.4 m above the arming point),
disarmed at 0.4 m and hit at 1.81 m/s. With the check the take-off waits until the estimate has settled.
"""

from __future__ import annotations

import numpy as np

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.simulation import load_sim_config, run_batch

#: run 56 of that campaign (default dispersions)
RUN_56 = {
    "mass_kg": 1.4665344279500323, "inertia_scale_x": 0.8931339914567351,
    "inertia_scale_y": 0.9162027374691097, "inertia_scale_z": 1.0958463830776064,
    "rotor_time_constant_scale": 1.0908353827343096, "thrust_coefficient_scale": 0.9504398104362897,
    "torque_coefficient_scale": 0.9582401676411576, "weak_rotor": 1,
    "weak_rotor_thrust_scale": 0.8850119663159598, "rotor_misalignment_rad_1_phi": -0.006211772129521426,
    "rotor_misalignment_rad_1_theta": -0.011464119302831637,
    "rotor_misalignment_rad_2_phi": 0.006304534802793803,
    "rotor_misalignment_rad_2_theta": 0.005528923520314714,
    "rotor_misalignment_rad_3_phi": 0.0058835375309092015,
    "rotor_misalignment_rad_3_theta": -0.007798622637781638,
    "rotor_misalignment_rad_4_phi": -0.00022260033831998766,
    "rotor_misalignment_rad_4_theta": -0.0003159849314872395, "com_offset_m_x": -0.003843459523408823,
    "com_offset_m_y": 0.007429907332011347, "com_offset_m_z": -0.005326514694663118,
    "wind_speed_m_s": 3.231274336065823, "wind_from_deg": 47.73765401820222,
    "turbulence_w20_per_wind_speed": 0.7381746791156409, "gust_amplitude_m_s": 4.859401755455858,
    "gust_from_deg": 295.8054186991163, "gust_start_s": 24.98876462675642,
    "gust_duration_s": 4.450322883944488, "noise_seed": 1923236928, "accel_bias_m_s2_x": -0.21216576873111906,
    "accel_bias_m_s2_y": -0.12374115880781796, "accel_bias_m_s2_z": -0.36018984813186006,
    "gyro_bias_rad_s_x": -0.009780690819823846, "gyro_bias_rad_s_y": -0.01665830085227856,
    "gyro_bias_rad_s_z": 0.0022444140061859863, "initial_position_m_x": 3.8485829137356813,
    "initial_position_m_y": 1.44588404237685, "initial_yaw_deg": 42.93115995584006,
    "rotor_drag_rate_scale": 1.1191394739150304, "parasitic_drag_area_scale": 1.1570882172544967,
    "motor_gain_scale": 0.9632355811413607, "battery_open_circuit_V": 11.422242648951793,
    "battery_internal_resistance_ohm": 0.02049858159064617, "gnss_accuracy_scale": 1.9346205570187922,
    "gnss_correlation_time_scale": 1.6712323009230983,
}


def test_takeoff_waits_for_the_height_estimate_to_settle_and_the_vehicle_climbs():
    cfg = load_sim_config(sensor_grade="gnss")
    limit = cfg.gnc.supervisor.prearm_max_height_model_error_m
    scenario = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, scen, seed = apply_draw(RUN_56, cfg, scenario)
    r = run_batch(cfg, scen, seed=seed, duration_s=12.0, plant_cfg=plant_cfg)
    d = r.log.data[: r.log.n]
    col = {c: d[:, COLUMNS.index(c)] for c in ("t", "z", "ez_model", "phase_v")}
    refused = [t for t in (e.text for e in r.events)
               if t.startswith("arming refused") and "height estimate not settled" in t]
    assert refused, "the take-off on an unsettled height estimate was not refused"
    armed = [e.stamp_ns for e in r.events if e.text == "pre-arm checks passed: armed"]
    assert len(armed) == 1
    at = np.searchsorted(col["t"], armed[0] / 1e9)
    assert abs(col["ez_model"][at]) <= limit + 1e-9
    # and it flies: climbing towards the first checkpoint, no "on the ground while flying" disarm
    assert col["z"][-1] > 3.0
    assert not any("on the ground while flying" in e.text for e in r.events)
