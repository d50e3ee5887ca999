"""WGS-84 geodetic ↔ ECEF ↔ ENU: exact round trips and known values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from borea_sim.maths.geodesy import (
    WGS84_A_M,
    WGS84_F,
    ecef_to_geodetic,
    enu_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_enu,
)

HOME = (45.0625, 7.6621, 287.0)
E2 = WGS84_F * (2.0 - WGS84_F)


def test_known_ecef_points():
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 0.0, 0.0), (WGS84_A_M, 0.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(geodetic_to_ecef(0.0, 90.0, 100.0), (0.0, WGS84_A_M + 100.0, 0.0), atol=1e-8)
    b = WGS84_A_M * (1.0 - WGS84_F)
    np.testing.assert_allclose(geodetic_to_ecef(90.0, 0.0, 0.0), (0.0, 0.0, b), atol=1e-8)
    assert b == pytest.approx(6356752.314245, abs=1e-6)      # WGS-84 semi-minor axis (TR8350.2)
    lat, _, h = ecef_to_geodetic(0.0, 0.0, -b - 5.0)
    assert (lat, h) == pytest.approx((-90.0, 5.0), abs=1e-9)


def test_geodetic_ecef_round_trip_worldwide():
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(3000):
        lat, lon, h = rng.uniform(-90, 90), rng.uniform(-180, 180), rng.uniform(-500.0, 30000.0)
        x = geodetic_to_ecef(lat, lon, h)
        lat2, lon2, h2 = ecef_to_geodetic(*x)
        worst = max(worst, math.dist(x, geodetic_to_ecef(lat2, lon2, h2)), abs(h2 - h))
    assert worst < 1e-6


def test_enu_round_trip_about_home():
    rng = np.random.default_rng(1)
    for _ in range(2000):
        enu = rng.uniform([-5000, -5000, -300], [5000, 5000, 3000])
        back = geodetic_to_enu(*enu_to_geodetic(enu, HOME), HOME)
        np.testing.assert_allclose(back, enu, atol=1e-6)


def test_enu_axes_and_local_radii():
    assert np.allclose(geodetic_to_enu(*HOME, HOME), 0.0, atol=1e-9)
    up = geodetic_to_enu(HOME[0], HOME[1], HOME[2] + 10.0, HOME)
    np.testing.assert_allclose(up, [0, 0, 10.0], atol=1e-8)
    lat = math.radians(HOME[0])
    w = math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    meridian = WGS84_A_M * (1.0 - E2) / w**3           # radius of curvature M(φ)
    prime = WGS84_A_M / w                              # N(φ)
    d = 1e-5                                           # ~1 m
    north = geodetic_to_enu(HOME[0] + d, HOME[1], HOME[2], HOME)
    east = geodetic_to_enu(HOME[0], HOME[1] + d, HOME[2], HOME)
    assert north[1] == pytest.approx((meridian + HOME[2]) * math.radians(d), rel=1e-5)
    assert abs(north[0]) < 1e-9
    assert east[0] == pytest.approx((prime + HOME[2]) * math.cos(lat) * math.radians(d), rel=1e-5)
    assert abs(east[1]) < 1e-6


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="latitude"):
        geodetic_to_enu(91.0, 0.0, 0.0, HOME)
    with pytest.raises(ValueError, match="finite"):
        enu_to_geodetic(np.array([np.nan, 0.0, 0.0]), HOME)
    with pytest.raises(ValueError, match="home"):
        geodetic_to_enu(45.0, 7.0, 0.0, (45.0, 7.0))
    with pytest.raises(ValueError, match="centre"):
        ecef_to_geodetic(10.0, 0.0, 0.0)
