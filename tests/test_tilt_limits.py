"""Tilt: a demand limit below a safety limit (issue 9 §3/§6; docs/gnc.md §8 "Demand and safety limits").

Before, the horizontal laws clipped the tilt demand at exactly the 20° the campaign's success criterion
tests, so any overshoot or tilt-estimate error in a clipped manoeuvre failed the run (campaign seed 1,
runs 13 and 18: every checkpoint within 0.05 m, true tilt 21.1° and 20.4°).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.campaign.dispersions import apply_draw
from borea_sim.campaign.wind_exposure import envelope_wind_limit
from borea_sim.config import ConfigError, load_dataclass
from borea_sim.control.horizontal import HorizontalLaw
from borea_sim.design.wind_envelope import hover_wind_limit
from borea_sim.guidance.wind_monitor import WindEnvelopeParams
from borea_sim.mission.scenario import Scenario, Setpoint
from borea_sim.signals import GuidanceState, NavEstimate
from borea_sim.simulation import run_batch
from borea_sim.stack import build_guidance, build_stack


def test_the_demand_limit_is_strictly_below_the_safety_limit(cfg):
    c = cfg.gnc.control
    assert c.max_tilt_deg < c.safety_tilt_deg
    # the margin covers at least a 2-sigma accelerometer turn-on bias read as tilt (b/g), the dominant term
    sigma_deg = math.degrees(cfg.sensors.imu.accel.turn_on_bias_std / cfg.environment.gravity_m_s2)
    assert c.safety_tilt_deg - c.max_tilt_deg >= 2.0 * sigma_deg
    for bad in (c.safety_tilt_deg, c.safety_tilt_deg + 1.0):
        with pytest.raises(ConfigError, match=r"must be below control\.safety_tilt_deg"):
            dataclasses.replace(c, max_tilt_deg=bad)


def test_the_wind_envelope_is_derived_from_the_demand_limit_stated_once(cfg):
    c, e = cfg.gnc.control, cfg.environment
    w_demand = hover_wind_limit(math.radians(c.max_tilt_deg), cfg.vehicle, e.gravity_m_s2,
                                e.air_density_kg_m3)
    w_safety = hover_wind_limit(math.radians(c.safety_tilt_deg), cfg.vehicle, e.gravity_m_s2,
                                e.air_density_kg_m3)
    assert envelope_wind_limit(cfg) == w_demand < w_safety          # the usable tilt, not the safety limit
    monitor = build_guidance(cfg).envelope
    assert monitor.authority == pytest.approx(e.gravity_m_s2 * math.tan(math.radians(c.max_tilt_deg)))
    # the monitor's block no longer repeats the limit: a stale key is rejected, not silently ignored
    assert "max_tilt_deg" not in {f.name for f in dataclasses.fields(WindEnvelopeParams)}
    env = dataclasses.asdict(cfg.gnc.guidance.wind_envelope)
    with pytest.raises(ConfigError):
        load_dataclass(WindEnvelopeParams, {**env, "max_tilt_deg": 20.0})


def _ref(jerk: float, snap: float) -> GuidanceState:
    """A reference 30 m east, accelerating east (L x = paper axis y)."""
    return GuidanceState(stamp_ns=0, position_m=(30.0, 0.0, 10.0), velocity_m_s=(5.0, 0.0, 0.0),
                         acceleration_m_s2=(1.7, 0.0, 0.0), jerk_m_s3=(jerk, 0.0, 0.0),
                         snap_m_s4=(snap, 0.0, 0.0), yaw_rad=0.0, target_m=(30.0, 0.0, 10.0),
                         phase_horizontal=1, phase_vertical=1, manoeuvre_time_s=0.0)


def test_a_clipped_demand_drops_the_reference_feed_forward(cfg):
    """(W10) While the tilt demand is clipped, the reference jerk/snap no longer act (they describe the
    reference tilt, not the clipped demand, and carried EMC's tilt 0.6° past its demand limit)."""
    c, dt = cfg.gnc.control, cfg.gnc.timing.control_dt_s
    law = HorizontalLaw(c.horizontal_eigenvalues, math.radians(c.max_tilt_deg), c.limit_total_tilt,
                        math.radians(c.max_tilt_error_deg))
    z3 = (0.0, 0.0, 0.0)
    q = math.sin(math.radians(c.max_tilt_deg))

    def nav(x: float, v: float, tilt: float) -> NavEstimate:   # tilted towards +x (paper axis y = r_x)
        return NavEstimate(0, (x, 0.0, 10.0), (v, 0.0, 0.0), z3, (0.0, tilt), (0.0, 0.0), (0.0, 0.0),
                           0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), z3, z3, True)

    def cmd(est: NavEstimate, jerk: float, snap: float) -> tuple[tuple[float, float], bool]:
        out = law.command(_ref(jerk, snap), est, 9.80665, dt)
        return out, law.tilt_limited

    behind = nav(0.0, 0.0, q)                    # 30 m behind the reference: the demand is clipped
    far, lim_far = cmd(behind, 0.0, 0.0)
    far_ff, _ = cmd(behind, 0.8, 2.0)
    assert lim_far and far_ff == pytest.approx(far, abs=1e-12)
    on_ref = nav(30.0, 5.0, 1.7 / 9.80665)       # on the reference: not clipped, the feed-forward acts
    near, lim_near = cmd(on_ref, 0.0, 0.0)
    near_ff, _ = cmd(on_ref, 0.8, 2.0)
    assert not lim_near and abs(near_ff[1] - near[1]) > 1.0


@pytest.mark.slow
@pytest.mark.parametrize("law", ["emc", "pid"])
def test_a_clipped_manoeuvre_stays_under_the_safety_limit_with_slow_rotors(cfg, law):
    """Slow rotors (time constant x1.6, the dispersion's end) and one rotor -15 %, ideal sensors (the
    attitude loop alone): a 30 m move into a steady head wind of 0.68 W_h is clipped at the demand limit
    for seconds; the true tilt stays within the overshoot budget of the margin (0.5 deg; measured 0.0-0.2)
    and under the safety limit. On the old code (demand = safety = 20 deg, 6.0 m/s) EMC reached 20.1 deg
    in the manoeuvre; without W10 EMC overshot its demand by 0.6 deg (docs/gnc.md §8). The take-off into
    the wind (first 5 s) is not a clipped manoeuvre and is left out: with the 4-6 rad/s attitude predictor
    EMC's true tilt runs up to 4 deg ahead of its estimate there (20.6 deg; 24.2 deg with the old limits) —
    a known limitation (docs/gnc.md §8 W10)."""
    c = cfg.gnc.control
    wind = 0.68 * envelope_wind_limit(cfg)
    sc = Scenario("clip", "", 30.0, 1, (Setpoint(0.0, (0.0, 0.0, 10.0)), Setpoint(12.0, (30.0, 0.0, 10.0))),
                  wind_mean_L_m_s=(-wind, 0.0, 0.0))
    draw = {"rotor_time_constant_scale": 1.6, "weak_rotor": 1, "weak_rotor_thrust_scale": 0.85}
    plant_cfg, scen, _ = apply_draw(draw, cfg, sc)
    w = plant_cfg.environment.wind
    steady = dataclasses.replace(w, turbulence=dataclasses.replace(w.turbulence, enabled=False), gusts=())
    env = dataclasses.replace(plant_cfg.environment, wind=steady)
    plant_cfg = dataclasses.replace(plant_cfg, environment=env)
    # guidance now stretches a manoeuvre to fit the wind (B1-B2) so it is no longer clipped: plan as before
    # (tilt budget without the wind's share) to force the clipped manoeuvre this test is about
    stack = build_stack(cfg, law)
    stack.guidance.total_accel_max_h = math.inf
    r = run_batch(cfg, scen, plant_cfg=plant_cfg, stack=stack, ideal_sensors=True)
    L = r.log
    fly = (L.column("z") > 0.3) & (L.column("t") > 5.0)
    tilt = np.degrees(np.arccos(np.cos(L.column("roll")) * np.cos(L.column("pitch"))))[fly]
    est = np.degrees(np.arcsin(np.minimum(1.0, np.hypot(L.column("tilt_x_est"), L.column("tilt_y_est")))))
    clipped_s = np.count_nonzero(est[fly] > c.max_tilt_deg - 0.3) * cfg.gnc.timing.control_dt_s
    assert clipped_s > 1.0, clipped_s                   # the manoeuvre really is clipped
    assert L.column("x")[-1] > 25.0                      # and it gets there
    assert tilt.max() < c.max_tilt_deg + 0.5 < c.safety_tilt_deg, tilt.max()


def test_campaign_success_tests_the_safety_limit_not_the_demand_limit(cfg):
    """A run whose true tilt lies between the two limits succeeds; above the safety limit it fails."""
    from borea_sim.campaign.run import _metrics
    from borea_sim.sim_config import plant_environment

    a = cfg.gnc.navigation.alignment_s  # take-off waits for the pre-flight alignment
    sc = Scenario("short", "", 12.0 + a, 1,
                  (Setpoint(0.0, (0.0, 0.0, 5.0)), Setpoint(5.0 + a, (5.0, 0.0, 5.0))))
    r = run_batch(cfg, sc)
    env = plant_environment(cfg.environment, sc)
    row = _metrics(r, sc, cfg, env)
    tilt = row["max_tilt_deg"]
    assert row["success"] == 1.0 and 3.0 < tilt < cfg.gnc.control.max_tilt_deg

    def limits(demand: float, safety: float):
        control = dataclasses.replace(cfg.gnc.control, max_tilt_deg=demand, safety_tilt_deg=safety)
        return dataclasses.replace(cfg, gnc=dataclasses.replace(cfg.gnc, control=control))

    assert _metrics(r, sc, limits(tilt - 2.0, tilt + 0.1), env)["success"] == 1.0   # above the demand only
    assert _metrics(r, sc, limits(tilt - 2.0, tilt - 0.1), env)["success"] == 0.0   # above the safety limit
