"""The tilt loop is robust to the attitude-gain and rotor-lag errors the dispersions draw (docs/gnc.md §5.1).

Issue 9 §3/§4: with the `gnss` grade, 4 of 24 dispersed EMC runs of campaign seed 1 flipped. Cause: the
tilt loop (horizontal law + attitude predictor (25), designed on the discrete chain (16)) had, on the
continuous plant with rotor lag behind the deadbeat inverse, a 4 Hz mode on the unit circle at the
*nominal* plant, unstable for a +13 % attitude gain (run 18: thrust coefficient x1.13, roll inertia
x0.91). The fix slows the attitude predictor (4-6 rad/s). The linear test is the analysis; the slow
one flies the worst draw (run 18 of seed 1, inside the wind envelope) and fails on the old code
(flip at 83 s, 77 deg at 9 s).
"""

from __future__ import annotations

import math

import pytest
import yaml

from borea_sim.config import config_dir
from borea_sim.control.tilt_robustness import tilt_loop_spectral_radius
from borea_sim.gnc_params import load_gnc

T = 0.02
ROTOR_POLE = 1.0 / 0.1125  # nominal 1/q of (6), config/vehicle.yaml via borea_sim/plant/vehicle.py
OLD_ATTITUDE_EIGENVALUES = [0.8187, 0.7866, 0.7408]  # 10, 12, 15 rad/s: the design before issue 9 §3


def _radius(att, rho=1.0, tau=1.0):
    gnc = load_gnc()
    return tilt_loop_spectral_radius(gnc.control.horizontal_eigenvalues, att, T, ROTOR_POLE, 9.81,
                                     gain_ratio=rho, rotor_time_constant_scale=tau)


def test_the_linear_model_reproduces_the_design_on_the_design_model():
    """Sanity of the analysis: nominal plant, configured loop → the slowest design pole (3 rad/s)
    dominates (|λ| = exp(−3 T) within the rotor/ZOH perturbation)."""
    assert _radius(load_gnc().navigation.attitude_eigenvalues) == pytest.approx(math.exp(-3 * T), abs=0.02)


@pytest.mark.parametrize("tau", [0.7, 1.0, 1.39, 1.6])
@pytest.mark.parametrize("rho", [0.75, 1.0, 1.13, 1.25])
def test_configured_tilt_loop_is_stable_over_the_dispersed_gain_and_rotor_lag(rho, tau):
    # rho: thrust coefficient 0.85-1.15 x inertia 1/(0.85-1.15) (config/dispersions/default.yaml);
    # tau: rotor time constant x0.7-1.6. Margin: |lambda| <= 0.995 (a time constant <= 4 s).
    assert _radius(load_gnc().navigation.attitude_eigenvalues, rho, tau) <= 0.995


def test_old_attitude_predictor_had_no_margin():
    """What flipped the campaign runs: the old 10/12/15 rad/s predictor is unstable at run 18's gain."""
    assert _radius(OLD_ATTITUDE_EIGENVALUES, 1.0, 1.0) > 0.999
    assert _radius(OLD_ATTITUDE_EIGENVALUES, 1.13, 1.39) > 1.0


# run 18 of `borea campaign --seed 1` (the draw of out/mc24/runs/00018-emc-gnss.json)
RUN18_DRAW = {
    "mass_kg": 1.3755628409393508, "inertia_scale_x": 0.905458617136721,
    "inertia_scale_y": 1.0224636091917956, "inertia_scale_z": 0.9355788937430632,
    "rotor_time_constant_scale": 1.389412071710207, "thrust_coefficient_scale": 1.1341865126403556,
    "torque_coefficient_scale": 0.9856458502085573, "weak_rotor": 3, "weak_rotor_thrust_scale": 0.8956217563644916,
    "rotor_misalignment_rad_1_phi": 0.006074593401089231, "rotor_misalignment_rad_1_theta": 0.005518916247466895,
    "rotor_misalignment_rad_2_phi": 0.011767291092093615, "rotor_misalignment_rad_2_theta": -0.007502658701414966,
    "rotor_misalignment_rad_3_phi": 0.0110736777564478, "rotor_misalignment_rad_3_theta": -0.004905582378440785,
    "rotor_misalignment_rad_4_phi": -0.0031361148754497532, "rotor_misalignment_rad_4_theta": 0.019231058852075607,
    "com_offset_m_x": -0.00517748383345336, "com_offset_m_y": 0.005252281471912796,
    "com_offset_m_z": 0.0005010429530231137, "wind_speed_m_s": 2.1945758853084967,
    "wind_from_deg": 120.56083291433835, "turbulence_w20_per_wind_speed": 0.7442740256300177,
    "gust_amplitude_m_s": 3.4786153831547466, "gust_from_deg": 202.46089872883857,
    "gust_start_s": 74.67666606006193, "gust_duration_s": 3.3058452969999004, "noise_seed": 107255613,
    "accel_bias_m_s2_x": 0.010498150072627332, "accel_bias_m_s2_y": -0.16572686925800956,
    "accel_bias_m_s2_z": 0.25226722876473656, "gyro_bias_rad_s_x": 0.010958851231617033,
    "gyro_bias_rad_s_y": 0.012357004862616452, "gyro_bias_rad_s_z": 0.020695020222102022,
    "initial_position_m_x": -4.390910982882952, "initial_position_m_y": -1.3782682096775978,
    "initial_yaw_deg": 144.1110377718449,
}


@pytest.mark.slow
def test_worst_gnss_draw_of_the_campaign_flies_without_flipping():
    """Run 18, EMC, gnss grade, whole 100 s paper mission: before the fix 77° at 9 s and a flip at 83 s
    (max tilt 177°, 35 % of ticks saturated); now it holds its tilt and keeps flying the mission."""
    from borea_sim.campaign.run import RunSpec, run_row

    path = config_dir() / "scenarios" / "paper.yaml"
    spec = RunSpec(run_id="00018-emc-gnss", run_index=18, campaign_seed=1, controller="emc", sensors="gnss",
                   scenario_path=str(path), scenario=yaml.safe_load(path.read_text()), duration_s=None,
                   draw=dict(RUN18_DRAW))
    row = run_row(spec)
    assert row["status"] == "ok"
    assert row["inside_envelope"] == 1.0
    assert row["flipped"] == 0.0
    assert row["max_tilt_deg"] < 25.0              # now 21.3°: the 20° demand limit plus turbulence
    assert row["saturation_fraction"] < 0.15       # now 8 %; before 35 %
    assert row["ground_strike"] == 0.0
    assert row["envelope_reported"] < 2.0          # it did not have to give up and land
    assert row["target_err_max"] < 10.0            # the gnss grade's own error (σ 2.1/2.1/4.2 m) dominates
