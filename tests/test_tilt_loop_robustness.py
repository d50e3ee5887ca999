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

import json
import math
from pathlib import Path

import pytest
import yaml

from borea_sim.config import config_dir
from borea_sim.design.tilt_robustness import tilt_loop_spectral_radius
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


# run 18 of `borea campaign --seed 1` (out/mc24/runs/00018-emc-gnss.json), its drawn plant
RUN18_FILE = Path(__file__).parent / "data" / "campaign_seed1_run18_draw.json"
RUN18_DRAW = json.loads(RUN18_FILE.read_text())["draw"]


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


def _pid_radius(scale, rho, tau):
    from borea_sim.design.pid_design import place_horizontal
    from borea_sim.design.tilt_robustness import pid_tilt_loop_matrix, spectral_radius

    c = load_gnc().control
    integrators = (c.pid.velocity_integrator_eigenvalue, c.pid.rate_integrator_eigenvalue)
    h = place_horizontal(c.horizontal_eigenvalues, integrators, None, T, 9.81)
    return spectral_radius(pid_tilt_loop_matrix(h, T, ROTOR_POLE, 9.81, rate_gain_scale=scale,
                                                gain_ratio=rho, rotor_time_constant_scale=tau))


@pytest.mark.parametrize("tau", [0.7, 1.0, 1.6])
@pytest.mark.parametrize("rho", [0.75, 1.0, 1.13, 1.25, 1.4])
def test_pid_rate_loop_is_stable_over_the_dispersed_gain_and_rotor_lag(rho, tau):
    # 0.9995: above the 0.9940 of the 0.3 rad/s velocity integrator, below any growing or ringing mode
    assert _pid_radius(load_gnc().control.pid.rate_gain_scale, rho, tau) < 0.9995


def test_pid_at_the_placed_rate_gain_had_no_margin():
    """The unscaled K_ω (38.4 1/s): unstable at +25 % gain and with rotors 30 % faster than the model.
    (Stable: |λ| = 0.9940, the 0.3 rad/s velocity-integrator pole.)"""
    assert _pid_radius(1.0, 1.25, 1.0) > 1.0
    assert _pid_radius(1.0, 1.0, 0.7) > 1.0
