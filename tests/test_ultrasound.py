"""Ultrasound altimeter: cone geometry under tilt, REP-117 ±inf, dropouts, float32, noise."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.maths.frames import euler123_to_quat
from borea_sim.sensors.suite import load_sensors
from borea_sim.sensors.ultrasound import Ultrasound, UltrasoundParams, slant_range, tilt_angle
from borea_sim.signals import RangeSample, Truth


def make_truth(z: float, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0, stamp_ns: int = 0) -> Truth:
    return Truth(stamp_ns=stamp_ns, position_L=np.array([1.0, 2.0, z]), velocity_L=np.zeros(3),
                 quat_LB=euler123_to_quat(roll, pitch, yaw), omega_B=np.zeros(3), rotor_speed=np.zeros(4),
                 rotor_thrust=np.zeros(4), specific_force_B=np.array([0.0, 0.0, 9.80665]),
                 wind_L=np.zeros(3), on_ground=False)


@pytest.fixture(scope="module")
def params() -> UltrasoundParams:
    return load_sensors().ultrasound


def test_tilt_angle_of_quaternion():
    assert tilt_angle(euler123_to_quat(0.0, 0.0, 1.3)) == pytest.approx(0.0, abs=1e-7)
    assert tilt_angle(euler123_to_quat(0.3, 0.0, 0.7)) == pytest.approx(0.3, abs=1e-12)
    # Roll and pitch combine: cos ϑ = cos φ cos θ.
    expected = math.acos(math.cos(0.2) * math.cos(0.25))
    assert tilt_angle(euler123_to_quat(0.2, -0.25, 0.0)) == pytest.approx(expected)


def test_cone_geometry():
    half = math.radians(10.0)
    assert slant_range(2.0, math.radians(8.0), half) == 2.0              # vertical ray inside the cone
    assert slant_range(2.0, math.radians(30.0), half) == pytest.approx(2.0 / math.cos(math.radians(20.0)))
    assert slant_range(2.0, math.radians(101.0), half) == math.inf       # cone misses the ground
    assert slant_range(-0.1, 0.0, half) == 0.0


def test_ideal_reading_follows_tilt(params):
    us = Ultrasound(params, np.random.default_rng(0), ideal=True)
    a = params.beam_half_angle_rad
    level = us.measure(make_truth(3.0, yaw=2.0))
    assert level.range_m == float(np.float32(3.0))
    small = us.measure(make_truth(3.0, roll=0.5 * a))
    assert small.range_m == float(np.float32(3.0))
    big = us.measure(make_truth(3.0, roll=0.1, pitch=0.5))
    tilt = math.acos(math.cos(0.1) * math.cos(0.5))
    assert big.range_m == pytest.approx(3.0 / math.cos(tilt - a), rel=1e-6)
    assert big.range_m > 3.0


def test_out_of_range_is_plus_minus_inf(params):
    for ideal in (True, False):
        p = dataclasses.replace(params, dropout_probability=0.0)
        us = Ultrasound(p, np.random.default_rng(1), ideal=ideal)
        assert us.measure(make_truth(0.10)).range_m == -math.inf
        assert us.measure(make_truth(-0.5)).range_m == -math.inf          # below the ground plane
        assert us.measure(make_truth(9.0)).range_m == math.inf
        assert us.measure(make_truth(7.0, roll=0.6)).range_m == math.inf   # slant beyond 7.65 m
        assert us.measure(make_truth(3.0, roll=2.0)).range_m == math.inf   # upside down: no ground
        ok = us.measure(make_truth(2.0))
        assert ok.valid
        assert (ok.min_range_m, ok.max_range_m) == (float(np.float32(params.min_range_m)),
                                                    float(np.float32(params.max_range_m)))
        assert not RangeSample(0, math.inf, 0.2, 7.65, 0.3, 0.0).valid


def test_dropout_rate(params):
    p = dataclasses.replace(params, dropout_probability=0.05)
    us = Ultrasound(p, np.random.default_rng(2))
    n = 20000
    r = np.array([us.measure(make_truth(2.0)).range_m for _ in range(n)])
    frac = np.mean(np.isposinf(r))
    assert abs(frac - 0.05) < 4.0 * math.sqrt(0.05 * 0.95 / n)
    assert np.all(np.isfinite(r[~np.isposinf(r)]))


def test_float32_quantisation_and_noise(params):
    p = dataclasses.replace(params, dropout_probability=0.0)
    us = Ultrasound(p, np.random.default_rng(3))
    r = np.array([us.measure(make_truth(2.3456)).range_m for _ in range(5000)])
    assert all(float(np.float32(v)) == v for v in r)                       # float32 values
    cm = r / p.resolution_m
    np.testing.assert_allclose(cm, np.rint(cm), atol=1e-4)                 # 1 cm steps
    assert r.std() == pytest.approx(math.sqrt(p.variance_m2), rel=0.1)
    assert r.mean() == pytest.approx(2.3456, abs=3 * math.sqrt(p.variance_m2 / 5000) + 1e-4)
    # Ideal keeps the float32 cast: a value that float32 cannot hold is rounded.
    exact = Ultrasound(p, np.random.default_rng(3), ideal=True).measure(make_truth(1.2345678901))
    assert exact.range_m == float(np.float32(1.2345678901)) != 1.2345678901


def test_reported_fields(params):
    s = Ultrasound(params, np.random.default_rng(4)).measure(make_truth(1.0, stamp_ns=777))
    assert s.stamp_ns == 777
    assert s.field_of_view_rad == pytest.approx(2.0 * params.beam_half_angle_rad)
    assert s.variance_m2 == pytest.approx(params.noise_std_m**2 + params.resolution_m**2 / 12.0)
    # Every float field is float32-exact: the sample survives sensor_msgs/Range unchanged.
    for v in (s.range_m, s.min_range_m, s.max_range_m, s.field_of_view_rad, s.variance_m2):
        assert float(np.float32(v)) == v


def test_min_not_below_max_rejected(params):
    with pytest.raises(ValueError, match="min_range_m"):
        dataclasses.replace(params, min_range_m=8.0)
