"""Guidance: polynomial boundary conditions (18)–(22), minimum-time limits, state machine, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from borea_sim.gnc_params import load_gnc
from borea_sim.guidance.horizontal import (
    PolynomialManoeuvre,
    chain_state,
    choose_manoeuvre_time,
    solve_coefficients,
)
from borea_sim.guidance.planner import Guidance, SetpointRejected, validate_setpoint
from borea_sim.guidance.vertical import plan_minimum_time
from borea_sim.signals import PHASE_HOLD, PHASE_IDLE, PHASE_MANOEUVRE, NavEstimate

GNC = load_gnc()


@pytest.mark.parametrize("x0", [(0, 0, 0, 0), (0.3, -0.5, 1.2, 4.0), (-0.1, 0.2, -2.0, -3.0)])
def test_polynomial_reaches_target_at_rest(x0):
    t_m = 9.0
    a = solve_coefficients(x0, (0, 0, 0, 30.0), t_m)
    start = chain_state(x0, a, 0.0)
    end = chain_state(x0, a, t_m)
    assert np.allclose(start[1:], x0)                       # initial state kept: no jump in tilt/rate
    assert np.allclose(end[1:], [0.0, 0.0, 0.0, 30.0], atol=1e-9)


def test_polynomial_state_is_the_integral_chain():
    """Numerically integrating u(t) (18) reproduces the closed form (19)."""
    x0 = (0.1, 0.2, 0.3, 0.4)
    a = solve_coefficients(x0, (0, 0, 0, 5.0), 6.0)
    t = np.linspace(0.0, 6.0, 60001)
    s = chain_state(x0, a, t)
    dt = t[1] - t[0]
    for k in range(4):  # each state is the integral of the previous one
        integral = x0[k] + np.concatenate([[0.0], np.cumsum(0.5 * (s[k][1:] + s[k][:-1]) * dt)])
        assert np.allclose(integral, s[k + 1], atol=1e-6)


def test_manoeuvre_time_respects_limits_and_is_tight():
    x0 = ((0, 0, 0, 0), (0, 0, 0, 0))
    kw = dict(accel_max=1.7, jerk_max=3.4, speed_max=5.0, t_min=2.0, t_max=120.0, quantum=0.02)
    t_m = choose_manoeuvre_time(x0, (30.0, 0.0), **kw)
    m = PolynomialManoeuvre.plan(0.0, x0, (30.0, 0.0), t_m)
    tt = np.linspace(0.0, t_m, 2001)
    s = np.array([m.evaluate(t) for t in tt])
    assert np.max(np.abs(s[:, 0, 2])) <= 1.7 + 1e-6
    assert np.max(np.abs(s[:, 0, 1])) <= 3.4 + 1e-6
    assert np.max(np.abs(s[:, 0, 3])) <= 5.0 + 1e-6
    faster = PolynomialManoeuvre.plan(0.0, x0, (30.0, 0.0), t_m - 0.5)
    s2 = np.array([faster.evaluate(t) for t in np.linspace(0.0, t_m - 0.5, 2001)])
    assert (np.max(np.abs(s2[:, 0, 2])) > 1.7 or np.max(np.abs(s2[:, 0, 1])) > 3.4
            or np.max(np.abs(s2[:, 0, 3])) > 5.0)


@pytest.mark.parametrize("z0,v0,target", [(0, 0, 30), (30, 0, 15), (0, 0, 2), (10, 2.0, 5), (5, -2.5, 8)])
def test_minimum_time_profile_limits_and_end(z0, v0, target):
    a_max, v_max = 1.0, 2.5
    p = plan_minimum_time(0.0, z0, v0, target, a_max, v_max)
    tt = np.linspace(0.0, p.duration, 5001)
    s = np.array([p.evaluate(t) for t in tt])
    assert np.max(np.abs(s[:, 1])) <= v_max + 1e-9
    assert np.max(np.abs(s[:, 2])) <= a_max + 1e-9
    assert s[-1, 0] == pytest.approx(target, abs=1e-9) and s[-1, 1] == pytest.approx(0.0, abs=1e-9)
    # continuity of position and velocity
    assert np.max(np.abs(np.diff(s[:, 0]))) < 0.01 and np.max(np.abs(np.diff(s[:, 1]))) < 0.01


def test_minimum_time_rest_to_rest_duration_formula():
    a, v, d = 1.0, 2.5, 30.0
    p = plan_minimum_time(0.0, 0.0, 0.0, d, a, v)
    assert p.duration == pytest.approx(v / a + d / v)
    p2 = plan_minimum_time(0.0, 0.0, 0.0, 2.0, a, v)  # never reaches v_max: triangle
    assert p2.duration == pytest.approx(2.0 * math.sqrt(2.0 / a))


def _nav(pos=(0.0, 0.0, 0.0), stamp=0):
    return NavEstimate(stamp, pos, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                       0.0, 0.0, 0.0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), True, True)


def test_state_machine_idle_manoeuvre_hold():
    g = Guidance(GNC.guidance, 9.80665, 0.02, 30.0, GNC.control.max_tilt_deg)
    s = g.update(0, _nav())
    assert s.phase_vertical == PHASE_IDLE
    g.set_target((10.0, 0.0, 5.0))
    s = g.update(20_000_000, _nav())
    assert s.phase_vertical == PHASE_MANOEUVRE and s.phase_horizontal == PHASE_MANOEUVRE
    late = g.update(200 * 1_000_000_000, _nav((10.0, 0.0, 5.0)))
    assert late.phase_vertical == PHASE_HOLD and late.phase_horizontal == PHASE_HOLD
    assert late.position_m == pytest.approx((10.0, 0.0, 5.0))


@pytest.mark.parametrize("bad", [(math.nan, 0, 10), (0, math.inf, 10), (500, 0, 10), (0, 0, -1), (0, 0, 80)])
def test_bad_setpoints_rejected_and_last_valid_kept(bad):
    g = Guidance(GNC.guidance, 9.80665, 0.02, 30.0, GNC.control.max_tilt_deg)
    g.set_target((1.0, 2.0, 3.0))
    with pytest.raises(SetpointRejected):
        g.set_target(bad)
    assert g.target == (1.0, 2.0, 3.0) and g.rejections == 1
    with pytest.raises(SetpointRejected):
        validate_setpoint(bad, GNC.guidance)


def test_needs_estimate_exactly_when_update_reads_it():
    """Where ``needs_estimate`` is False, the reference without the estimate equals the one with it.

    A simulated flight (take-off, a horizontal move, a retarget during the manoeuvre, a landing, touchdown
    to IDLE, a second take-off) with a drifting estimate, through the supervisor that wraps guidance (it
    decides the landing and the touchdown): the graph's guidance node serves those ticks on /clock before
    the estimate of the tick exists (borea_ros/nodes/guidance.py).
    """
    import copy

    from borea_sim.signals import EmcCommand, RangeSample
    from borea_sim.sim_config import load_sim_config
    from borea_sim.stack import build_supervisor

    dt = 0.02
    g = Guidance(GNC.guidance, 9.80665, dt, 30.0, GNC.control.max_tilt_deg)
    sup = build_supervisor(load_sim_config(), g)
    targets = {0: (0.0, 0.0, 3.0), 150: (4.0, -2.0, 3.0), 260: (1.0, 1.0, 2.5), 700: (1.0, 1.0, 0.0),
               1400: (0.0, 0.0, 1.0)}
    pos = [0.0, 0.0, 0.0]
    free = needed = 0
    phases = set()
    for i in range(1800):
        stamp = round(i * dt * 1e9)
        if i in targets:
            g.set_target(targets[i])
        nav = _nav(tuple(pos), stamp)
        if i % 5 == 0:   # the ultrasound at 10 Hz: -inf below its 0.2 m minimum (REP-117)
            echo = pos[2] if pos[2] >= 0.2 else -math.inf
            sup.observe_range(RangeSample(stamp, echo, 0.2, 7.65, 0.3, 1e-4))
        sup.observe(nav)
        if sup.needs_estimate(stamp):
            needed += 1
            with pytest.raises(ValueError, match="needs the navigation estimate"):
                copy.deepcopy(sup).update(stamp, None)
            ref = sup.update(stamp, nav)
        else:
            free += 1
            alone = copy.deepcopy(sup).update(stamp, None)
            ref = sup.update(stamp, nav)
            assert alone == ref, i
        # thrust: hover in flight, low once the reference is under the ground (the ground carries it)
        sup.observe_command(EmcCommand(stamp, 9.8 if ref.position_m[2] > -0.1 else 2.0, 0.0, (0.0, 0.0), 0.0))
        phases.add((ref.phase_horizontal, ref.phase_vertical))
        # the vehicle follows the reference with a lag (the estimate is not the reference), down to the ground
        pos = [p + 0.2 * (r - p) for p, r in zip(pos, ref.position_m, strict=True)]
        pos[2] = max(pos[2], 0.0)
    assert sup.touchdowns == 1 and [e for e in sup.history if "touchdown detected" in e.text]
    assert g.idle is False and PHASE_IDLE in {v for _, v in phases}   # landed once, then took off again
    assert (PHASE_MANOEUVRE, PHASE_MANOEUVRE) in phases and (PHASE_HOLD, PHASE_HOLD) in phases
    assert free > 0.6 * 1800 and needed > 0   # in flight, ticks are served early (IDLE on the ground is not)
