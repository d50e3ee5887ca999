"""The tilt demand limit gives way to the thrust headroom actually achieved (issue 17; W11 of
borea_sim/control/horizontal.py).

Campaign seed 1 (`borea campaign --runs 170 --sensors all --controller emc --seed 1`), run 98, rtk: a
heavy plant (1.58 kg against the model's 1.49), a sagging battery (0.085 ohm), 10.6 m/s of wind. The rotors
deliver ~0.6 of the model's thrust (vertical disturbance estimate -11 m/s^2); at the 34 deg demand limit the
collective sits at its cap, the true tilt reaches 50-56 deg, and at 12-13 s the attitude loop limit-cycles
over (the campaign's one flip). Bounded also by cos(tilt) = (g - d_z)/a_c (A3's collective cap), the demand
falls to ~29 deg while the deficit lasts, and the vehicle climbs to its checkpoint.
"""

from __future__ import annotations

import numpy as np

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.simulation import load_sim_config, run_batch

#: run 98 of that campaign (default dispersions)
RUN_98 = {
    "mass_kg": 1.580563134722834, "inertia_scale_x": 0.8875764293453874,
    "inertia_scale_y": 1.0729493975066766, "inertia_scale_z": 0.8874974634358818,
    "rotor_time_constant_scale": 1.273475214984074, "thrust_coefficient_scale": 1.0143347925281578,
    "torque_coefficient_scale": 1.0629389896683734, "weak_rotor": 4,
    "weak_rotor_thrust_scale": 0.8713326973585096,
    "rotor_misalignment_rad_1_phi": 0.0031102575495176297,
    "rotor_misalignment_rad_1_theta": -0.00355562209920785,
    "rotor_misalignment_rad_2_phi": -0.006553407846106282,
    "rotor_misalignment_rad_2_theta": 0.001921572450472641,
    "rotor_misalignment_rad_3_phi": -0.015665369070094765,
    "rotor_misalignment_rad_3_theta": -0.009746156785293293,
    "rotor_misalignment_rad_4_phi": -0.0006908467065450959,
    "rotor_misalignment_rad_4_theta": 0.00859995843971684, "com_offset_m_x": -0.005193956297058493,
    "com_offset_m_y": -0.0067031036783540745, "com_offset_m_z": -0.008054185550238808,
    "wind_speed_m_s": 10.581596426838768, "wind_from_deg": 152.77736462768115,
    "turbulence_w20_per_wind_speed": 0.7385130433039467, "gust_amplitude_m_s": 1.173627094400581,
    "gust_from_deg": 297.7338279970036, "gust_start_s": 58.84626918182926,
    "gust_duration_s": 1.7428493778171377, "noise_seed": 2085783374,
    "accel_bias_m_s2_x": -0.05815277289836507, "accel_bias_m_s2_y": -0.3194201770161553,
    "accel_bias_m_s2_z": 0.07749489106571858, "gyro_bias_rad_s_x": 0.02305377185581576,
    "gyro_bias_rad_s_y": -0.007061360410086793, "gyro_bias_rad_s_z": -0.003472955434891331,
    "initial_position_m_x": 4.5589742709266226, "initial_position_m_y": -0.556099376716511,
    "initial_yaw_deg": 172.72182995906553, "rotor_drag_rate_scale": 1.3498544722747892,
    "parasitic_drag_area_scale": 0.928019638040356, "motor_gain_scale": 1.0293543865655084,
    "battery_open_circuit_V": 11.09717950389713,
    "battery_internal_resistance_ohm": 0.08540919689199158, "gnss_accuracy_scale": 0.6943413674962322,
    "gnss_correlation_time_scale": 1.2726727102699125,
}


def test_weak_heavy_plant_in_strong_wind_does_not_flip():
    cfg = load_sim_config(sensor_grade="rtk")
    scenario = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, scen, seed = apply_draw(RUN_98, cfg, scenario)
    r = run_batch(cfg, scen, seed=seed, duration_s=18.0, plant_cfg=plant_cfg)
    d = r.log.data[: r.log.n]
    roll, pitch = d[:, COLUMNS.index("roll")], d[:, COLUMNS.index("pitch")]
    tilt = np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))
    assert tilt.max() < 45.0, f"true tilt {tilt.max():.1f} deg (flipped at 13 s without the headroom limit)"
    assert d[-1, COLUMNS.index("z")] > 12.0   # and it climbs on towards the 30 m checkpoint
