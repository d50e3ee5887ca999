"""Arm/disarm and failsafe: the descent reference maths, the bridge parameters, plant_sim's arming."""

from __future__ import annotations

import math

import pytest

from borea_ros.mavlink.bridge_params import BridgeParams
from borea_ros.params import load_node_params
from borea_sim.config import ConfigError, load_dataclass
from borea_sim.guidance.failsafe import DescentOnset, FailsafeDescent, descent_reference
from borea_sim.signals import PHASE_HOLD, PHASE_IDLE, PHASE_MANOEUVRE, NavEstimate


def _nav(t_s: float, pos: tuple[float, float, float], yaw: float = 0.3) -> NavEstimate:
    z3 = (0.0, 0.0, 0.0)
    return NavEstimate(round(t_s * 1e9), pos, z3, z3, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), yaw, 0.0, 0.0,
                       (1.0, 0.0, 0.0, 0.0), z3, z3, True)


def test_descent_ramp_holds_horizontal_and_descends_at_the_rate():
    onset = DescentOnset(10_000_000_000, (3.0, -2.0, 4.0), 0.7)
    r = descent_reference(onset, 12_000_000_000, 0.5, touched_down=False)
    assert r.position_m == (3.0, -2.0, pytest.approx(3.0))            # 4 m - 0.5 m/s * 2 s
    assert r.velocity_m_s == (0.0, 0.0, -0.5) and r.yaw_rad == 0.7
    assert r.phase_vertical == PHASE_MANOEUVRE and r.phase_horizontal == PHASE_HOLD
    late = descent_reference(onset, 30_000_000_000, 0.5, touched_down=False)
    assert late.position_m[2] == 0.0 and late.velocity_m_s[2] == 0.0 and late.phase_vertical == PHASE_HOLD
    done = descent_reference(onset, 30_000_000_000, 0.5, touched_down=True)
    assert done.phase_vertical == PHASE_IDLE == done.phase_horizontal
    with pytest.raises(ValueError, match="descent speed"):
        descent_reference(onset, 0, -1.0, False)


def test_failsafe_descent_latches_onset_and_touchdown():
    fd = FailsafeDescent(0.5, 0.05)
    r0 = fd.reference(_nav(100.0, (1.0, 2.0, 2.0)))
    assert fd.active and r0.position_m == (1.0, 2.0, 2.0)
    r1 = fd.reference(_nav(101.0, (1.4, 2.5, 1.6)))                   # drifted: the hold point stays
    assert r1.position_m == (1.0, 2.0, pytest.approx(1.5))
    assert fd.reference(_nav(105.0, (1.0, 2.0, 0.2))).phase_vertical != PHASE_IDLE  # ramp at 0, not landed
    assert fd.reference(_nav(105.2, (1.0, 2.0, 0.03))).phase_vertical == PHASE_IDLE
    assert fd.reference(_nav(106.0, (1.0, 2.0, 0.3))).phase_vertical == PHASE_IDLE  # latched
    fd.reset()
    assert not fd.active and fd.reference(_nav(200.0, (0.0, 0.0, 1.0))).position_m[2] == 1.0
    with pytest.raises(ValueError):
        FailsafeDescent(0.5, math.nan)


def test_bridge_params_file_loads_and_rejects_unknown_keys(tmp_path):
    values = load_node_params("mavlink_bridge", params_type=None)  # config/ros/common.yaml + its own file
    p = load_dataclass(BridgeParams, values, "x")
    assert p.realtime and p.poll_period_s == 0.02 and p.mavlink_url.startswith("udpin:")
    with pytest.raises(ConfigError, match="unknown"):
        load_dataclass(BridgeParams, {**values, "mavlink_uri": "x"}, "x")
    with pytest.raises(ConfigError):
        load_dataclass(BridgeParams, {**values, "poll_period_s": 0.0}, "x")
