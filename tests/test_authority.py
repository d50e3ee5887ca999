"""Authority from physics (issue 17 item 2; docs/gnc.md §8 A1–A4, B1–B2).

The tilt demand limit is derived from the thrust headroom, and guidance plans each manoeuvre's *total*
tilt — reference, the wind's share from the disturbance estimate, the drag of its own motion — within it,
stretching the manoeuvre time instead of clipping.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.control.authority import tilt_authority
from borea_sim.design.wind_envelope import equilibrium_tilt, hover_wind_limit
from borea_sim.guidance.horizontal import _peaks
from borea_sim.mission.flight_log import COLUMNS
from borea_sim.mission.metrics import mission_metrics
from borea_sim.mission.scenario import Scenario, Setpoint
from borea_sim.signals import NavEstimate
from borea_sim.simulation import run_batch
from borea_sim.stack import build_guidance


def test_the_demand_limit_is_the_thrust_headroom_rounded_down(cfg):
    c, v, e = cfg.gnc.control, cfg.vehicle, cfg.environment
    a = tilt_authority(c, v, e.gravity_m_s2, cfg.gnc.timing.control_dt_s)
    assert 3.3 < a.thrust_to_weight < 3.45                      # the vehicle of Table 1 (T/W 3.4)
    assert a.attitude_accel_rad_s2 == pytest.approx(63.1, abs=0.5)   # W9's bound, config comment
    assert math.floor(a.max_tilt_deg) == c.max_tilt_deg            # config states the derived number
    # at the demand limit, capped rotors with the attitude reserve still climb at 1 g: vertical authority
    tilt = math.radians(c.max_tilt_deg)
    assert a.collective_accel_m_s2 * math.cos(tilt) - e.gravity_m_s2 >= e.gravity_m_s2
    # the most loaded rotor at that collective keeps the reserve under the cap
    f_rotor = v.mass_kg * 2.0 * e.gravity_m_s2 / math.cos(tilt) / 4.0
    assert f_rotor + a.attitude_reserve_N <= c.max_thrust_ratio * a.rotor_max_thrust_N
    # the same rotors on a heavier vehicle (T/W 2.4) leave less (none: a_c < 2 g): physics, not a constant
    heavy = dataclasses.replace(v, mass_kg=v.mass_kg * 3.4 / 2.4)
    assert tilt_authority(c, heavy, e.gravity_m_s2, 0.02).max_tilt_deg < a.max_tilt_deg - 15.0


def test_the_envelope_figure_is_the_hover_wind_at_the_demand_limit(cfg):
    """One envelope figure from the GNC's own model: 14.8 m/s at 34 deg (docs/gnc.md §8, config)."""
    c, v, e = cfg.gnc.control, cfg.vehicle, cfg.environment
    w_h = hover_wind_limit(math.radians(c.max_tilt_deg), v, e.gravity_m_s2, e.air_density_kg_m3)
    assert round(w_h, 1) == 14.8
    tilt = equilibrium_tilt((-w_h, 0.0, 0.0), (0.0, 0.0, 0.0), v, e.gravity_m_s2, e.air_density_kg_m3)
    assert math.degrees(tilt) == pytest.approx(c.max_tilt_deg, abs=0.01)


def _nav(d: tuple[float, float]) -> NavEstimate:
    z3 = (0.0, 0.0, 0.0)
    return NavEstimate(30_000_000_000, (0.0, 0.0, 30.0), z3, (d[0], d[1], 0.0), (0.0, 0.0), (0.0, 0.0),
                       (0.0, 0.0), 0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), z3, z3, True)


def _plan(cfg, d: tuple[float, float], target=(30.0, 0.0, 30.0)):
    g = build_guidance(cfg)
    g.set_target((0.0, 0.0, 30.0))
    g.update(0, _nav((0.0, 0.0)))      # climbing, horizontal hold
    g.set_target(target)
    nav = _nav(d)
    g.update(nav.stamp_ns, nav)
    return g, g._h.manoeuvre


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 180.0])
def test_a_manoeuvre_in_wind_is_stretched_to_fit_the_budget_not_clipped(cfg, heading_deg):
    """(B1–B2) A 10 m/s hover wind (disturbance estimate of the GNC's drag model, 22.6 deg): every plan's
    total tilt stays within demand − margin. Into the wind (heading 180: the wind blows towards −x, the
    move is +x) the calm-air plan would need more, so it is stretched; downwind (0) and across (90) the
    wind leaves room and the calm-air duration stands. In calm air the plan is the calm-air one."""
    e = cfg.environment
    _, calm = _plan(cfg, (0.0, 0.0))
    g0 = build_guidance(cfg)
    g0.total_accel_max_h = math.inf
    tilt_10 = equilibrium_tilt((-10.0, 0.0, 0.0), (0.0, 0.0, 0.0), cfg.vehicle, e.gravity_m_s2,
                               e.air_density_kg_m3)
    a_w = e.gravity_m_s2 * math.tan(tilt_10)
    h = math.radians(heading_deg)
    d = (a_w * math.cos(h), a_w * math.sin(h))      # the wind blowing towards `heading`
    g, windy = _plan(cfg, d)
    k = cfg.gnc.guidance.wind_envelope.drag_rate_per_s
    *_, total = _peaks(windy.x0, windy.target, windy.t_m, 400, d, k)
    assert total <= g.total_accel_max_h * 1.01
    budget = cfg.gnc.control.max_tilt_deg - cfg.gnc.guidance.horizontal.feedback_margin_deg
    assert math.degrees(math.atan(g.total_accel_max_h / e.gravity_m_s2)) == pytest.approx(budget)
    *_, total_calm = _peaks(calm.x0, calm.target, calm.t_m, 400, d, k)
    if heading_deg == 180.0:   # the calm-air plan flown into this wind would need more than the budget
        assert total_calm > g.total_accel_max_h and windy.t_m > 1.3 * calm.t_m, (total_calm, windy.t_m)
    else:
        assert total_calm <= g.total_accel_max_h and windy.t_m == calm.t_m
    # and in calm air nothing changes: the budget leaves the calm-air plan alone
    g0.set_target((0.0, 0.0, 30.0))
    g0.update(0, _nav((0.0, 0.0)))
    g0.set_target((30.0, 0.0, 30.0))
    g0.update(30_000_000_000, _nav((0.0, 0.0)))
    assert g0._h.manoeuvre.t_m == calm.t_m


@pytest.mark.slow
@pytest.mark.parametrize("law", ["emc", "pid"])
def test_into_ten_metres_per_second_every_checkpoint_within_half_a_metre(cfg, law):
    """The paper mission's first move flown straight into a 10 m/s mean wind with the light turbulence
    and the 2 m/s gust (rtk, seed 1): before issue 17 (17 deg demand, 10 deg fixed manoeuvre budget)
    0/64 of such flights completed at 10 m/s; now each checkpoint within 0.5 m, under the safety limit."""
    sc = Scenario("head-wind", "", 56.0, 1,
                  (Setpoint(0.0, (0.0, 0.0, 30.0)), Setpoint(30.0, (30.0, 0.0, 30.0))),
                  wind_mean_L_m_s=(-10.0, 0.0, 0.0))
    r = run_batch(cfg, sc, controller=law)
    m = mission_metrics({n: r.log.column(n) for n in COLUMNS}, sc)
    assert len(m["targets"]) == 2 and all(t["error_m"] < 0.5 for t in m["targets"]), m["targets"]
    assert m["max_tilt_deg"] < cfg.gnc.control.safety_tilt_deg
    tilt = np.degrees(np.arcsin(np.minimum(1.0, np.hypot(r.log.column("tilt_x"), r.log.column("tilt_y")))))
    assert tilt.max() > 20.0     # the wind really needed authority beyond the old 17 deg
