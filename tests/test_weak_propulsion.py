"""Weak propulsion (issue 17): dispersed plants with a sagging battery, a low motor gain or a heavy airframe
flipped in the default 510-run campaign (69 flips). Two of those draws, replayed: they must not flip.

* campaign seed 1, run 21, rtk, calm air: rests 0.46 s on the ground under rising thrust, its vertical
  disturbance estimate winds up, it leaves the ground with the collective at the cap; the former dispatch
  priority (collective before roll/pitch) scaled the attitude torque away: 175 deg at 5 s. Fixed by the
  attitude-priority desaturation (control/dispatch.py).
* run 110, gnss, 3.7 m/s: never lifts (its model-driven height estimate climbs with the reference to
  24 m), sits 13 s on the ground with the attitude loop winding up and tips over at 16 s. Fixed by the
  supervisor: the ultrasound reads the ground while the estimate is 1 m up -> disarmed with an ERROR.
"""

from __future__ import annotations

import numpy as np
import pytest

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.config import config_dir
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.scenario import load_scenario
from borea_sim.simulation import load_sim_config, run_batch

#: the draws of `borea campaign --runs 170 --sensors all --controller emc --seed 1` (default dispersions)
RUN_21 = {
    "mass_kg": 1.4908154420469542, "inertia_scale_x": 1.1010857843715374,
    "inertia_scale_y": 1.099488740787449, "inertia_scale_z": 0.9465249942830821,
    "rotor_time_constant_scale": 1.5141058728038055, "thrust_coefficient_scale": 1.0570639852437236,
    "torque_coefficient_scale": 0.9594722954494028, "weak_rotor": 2,
    "weak_rotor_thrust_scale": 0.8822356895173673, "rotor_misalignment_rad_1_phi": -0.003354552717868984,
    "rotor_misalignment_rad_1_theta": -0.002172356609593315,
    "rotor_misalignment_rad_2_phi": -0.002903187320070075,
    "rotor_misalignment_rad_2_theta": -0.0020957726580021546,
    "rotor_misalignment_rad_3_phi": 0.010369100605144005,
    "rotor_misalignment_rad_3_theta": -0.0008649214573635234,
    "rotor_misalignment_rad_4_phi": -0.00907026874936829,
    "rotor_misalignment_rad_4_theta": -0.0022254390282784773, "com_offset_m_x": 0.009798804948571152,
    "com_offset_m_y": 0.0001483901241097832, "com_offset_m_z": -0.0009554669590822497,
    "wind_speed_m_s": 0.02282420304056454, "wind_from_deg": 116.74289379505538,
    "turbulence_w20_per_wind_speed": 0.7873216095309674, "gust_amplitude_m_s": 0.7402491755853835,
    "gust_from_deg": 278.2929448641991, "gust_start_s": 44.33499231540772,
    "gust_duration_s": 4.039133946920003, "noise_seed": 1490688828,
    "accel_bias_m_s2_x": -0.0063694383782595685, "accel_bias_m_s2_y": -0.08440582547740721,
    "accel_bias_m_s2_z": 0.2881697435689907, "gyro_bias_rad_s_x": -0.014411577336769869,
    "gyro_bias_rad_s_y": 0.001794739492891882, "gyro_bias_rad_s_z": 0.009750863888096678,
    "initial_position_m_x": -3.3481003479755787, "initial_position_m_y": -1.3158959879377274,
    "initial_yaw_deg": -59.256311966242066, "rotor_drag_rate_scale": 0.9274504211713511,
    "parasitic_drag_area_scale": 0.5508259302177977, "motor_gain_scale": 0.9284721024658222,
    "battery_open_circuit_V": 11.240425478283758, "battery_internal_resistance_ohm": 0.09117122901676995,
    "gnss_accuracy_scale": 0.7402990110966756, "gnss_correlation_time_scale": 1.5777204257972453,
}
RUN_110 = {
    "mass_kg": 1.6098237227765684, "inertia_scale_x": 0.9679203972990083,
    "inertia_scale_y": 0.9872173635583172, "inertia_scale_z": 0.9811383018844966,
    "rotor_time_constant_scale": 1.1319704478149977, "thrust_coefficient_scale": 0.9879094928121142,
    "torque_coefficient_scale": 0.9832116656663397, "weak_rotor": 4,
    "weak_rotor_thrust_scale": 0.8956402882955431, "rotor_misalignment_rad_1_phi": -0.00015978704412766888,
    "rotor_misalignment_rad_1_theta": 0.008140952884932133,
    "rotor_misalignment_rad_2_phi": -0.0012393579652072975,
    "rotor_misalignment_rad_2_theta": -0.0023091801038343496,
    "rotor_misalignment_rad_3_phi": -0.001511638084448855,
    "rotor_misalignment_rad_3_theta": -0.001732484325863292,
    "rotor_misalignment_rad_4_phi": -0.007946314272341427,
    "rotor_misalignment_rad_4_theta": -0.008159248119391086, "com_offset_m_x": -0.009991140470094369,
    "com_offset_m_y": 0.0009354670820591292, "com_offset_m_z": -0.0048220415941676925,
    "wind_speed_m_s": 3.6837957422606866, "wind_from_deg": 180.90886906420803,
    "turbulence_w20_per_wind_speed": 0.7659348329375161, "gust_amplitude_m_s": 3.1683113842463144,
    "gust_from_deg": 319.9968465014643, "gust_start_s": 64.1399831145206,
    "gust_duration_s": 3.679429323067153, "noise_seed": 1766150642,
    "accel_bias_m_s2_x": 0.13366338241727868, "accel_bias_m_s2_y": 0.12653631153340048,
    "accel_bias_m_s2_z": 0.2241308082404135, "gyro_bias_rad_s_x": -0.009615922897313143,
    "gyro_bias_rad_s_y": 0.0033881256980956512, "gyro_bias_rad_s_z": -0.01154248972766457,
    "initial_position_m_x": 4.771626135082249, "initial_position_m_y": 0.8443806766616335,
    "initial_yaw_deg": -131.10715326933996, "rotor_drag_rate_scale": 1.3801741734699882,
    "parasitic_drag_area_scale": 1.0281656061308795, "motor_gain_scale": 0.96780249669072,
    "battery_open_circuit_V": 12.037547658430194, "battery_internal_resistance_ohm": 0.09988861810877823,
    "gnss_accuracy_scale": 0.6944780737434326, "gnss_correlation_time_scale": 1.6329453560347735,
}


@pytest.mark.parametrize(("grade", "draw", "seconds"), [("rtk", RUN_21, 12.0), ("gnss", RUN_110, 20.0)],
                         ids=["rtk-run21", "gnss-run110"])
def test_weak_propulsion_takes_off_without_flipping(grade, draw, seconds):
    cfg = load_sim_config(sensor_grade=grade)
    scenario = load_scenario(config_dir() / "scenarios" / "paper.yaml")
    plant_cfg, scen, seed = apply_draw(draw, cfg, scenario)
    r = run_batch(cfg, scen, seed=seed, duration_s=seconds, plant_cfg=plant_cfg)
    d = r.log.data[: r.log.n]
    roll, pitch = d[:, COLUMNS.index("roll")], d[:, COLUMNS.index("pitch")]
    tilt = np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))
    assert tilt.max() < 90.0, f"flipped: true tilt {tilt.max():.1f} deg"   # the campaign's flip criterion
    # and it flies on, climbing towards the first checkpoint. rtk: wobbling, its rotors are 1.5x slower than
    # modelled (docs/gnc.md sec. 8 "Not covered"). gnss: before the GNSS Doppler velocity was fused in the
    # predictors this plant never lifted (the height estimate followed the nominal model up while it sat on
    # the ground) and was disarmed by the "on the ground while flying" rule; the vertical Doppler now shows
    # the estimate that it is not climbing, so the thrust rises until it does
    assert d[-1, COLUMNS.index("z")] > 5.0
    assert not any("on the ground while flying" in e.text for e in r.events)
