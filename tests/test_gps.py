"""GNSS model: correlated error statistics, geodetic output, latency and rate."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.maths.geodesy import geodetic_to_enu
from borea_sim.sensors.gps import BLOCK_FIXES, CEP_PER_SIGMA, Gps, GpsErrorProcess, GpsParams
from borea_sim.sensors.suite import SensorSuite, load_sensors, load_site
from borea_sim.signals import GpsSample, Truth

DT_NS = 5_000_000


def make_truth(stamp_ns: int = 0, position_L=(3.0, -4.0, 12.0)) -> Truth:
    return Truth(stamp_ns=stamp_ns, position_L=np.array(position_L, dtype=float), velocity_L=np.zeros(3),
                 quat_LB=np.array([1.0, 0.0, 0.0, 0.0]), omega_B=np.zeros(3), rotor_speed=np.zeros(4),
                 rotor_thrust=np.zeros(4), specific_force_B=np.array([0.0, 0.0, 9.80665]),
                 wind_L=np.zeros(3), on_ground=False)


@pytest.fixture(scope="module")
def params() -> GpsParams:
    return load_sensors().gps


@pytest.fixture(scope="module")
def home() -> tuple[float, float, float]:
    return load_site().home


def test_datasheet_accuracy_to_sigma(params):
    # 0.01 m + 1 ppm × 1 km CEP → per-axis σ = CEP / 1.1774; vertical twice that.
    assert abs(CEP_PER_SIGMA - 1.17741) < 1e-5
    assert params.horizontal_std_m == pytest.approx(0.011 / 1.17741, rel=1e-4)
    assert params.vertical_std_m == pytest.approx(2.0 * params.horizontal_std_m)
    # CEP check by simulation: half the horizontal errors fall inside the datasheet CEP.
    white_like = dataclasses.replace(params, correlation_time_s=1e-3)      # independent fixes
    e = GpsErrorProcess(white_like, np.random.default_rng(0)).draw(40000)
    inside = np.mean(np.hypot(e[:, 0], e[:, 1]) < params.horizontal_cep_m + 1e-6 * params.baseline_m)
    assert inside == pytest.approx(0.5, abs=0.01)


def test_correlated_error_std_and_correlation_time(params):
    dt = 1.0 / params.rate_hz
    e = GpsErrorProcess(params, np.random.default_rng(1)).draw(int(1000 * params.correlation_time_s / dt))
    sd = e.std(axis=0)
    np.testing.assert_allclose(sd, [params.horizontal_std_m, params.horizontal_std_m, params.vertical_std_m],
                               rtol=0.10)
    # Correlation time from the autocovariances at lags 1 and 2 (white part only affects lag 0):
    # C(2)/C(1) = φ = exp(-dt/T); axes normalised and pooled.
    x = (e - e.mean(axis=0)) / sd

    def autocov(lag: int) -> float:
        return float(np.sum(x[lag:] * x[: len(x) - lag]) / (len(x) - lag))

    tau_hat = -dt / math.log(autocov(2) / autocov(1))
    assert tau_hat == pytest.approx(params.correlation_time_s, rel=0.15)
    x = e - e.mean(axis=0)
    # Lag-1 drop in covariance is the white variance plus the GM's (1 − φ) share.
    c0 = np.mean(x * x, axis=0)
    c_1 = np.einsum("ij,ij->j", x[1:], x[:-1]) / (len(x) - 1)
    phi = math.exp(-dt / params.correlation_time_s)
    expected = params.white_std_enu_m**2 + params.correlated_std_enu_m**2 * (1.0 - phi)
    np.testing.assert_allclose(c0 - c_1, expected, rtol=0.10)


def test_fix_is_truth_plus_error_in_geodetic(params, home):
    seed = 2
    gps = Gps(params, np.random.default_rng(seed), home)
    proc = GpsErrorProcess(params, np.random.default_rng(seed))
    reference = np.concatenate([proc.draw(BLOCK_FIXES), proc.draw(BLOCK_FIXES)])   # same block order
    truth_pos = np.array([120.0, -75.0, 30.0])
    for k in range(1500):
        s = gps.measure(make_truth(k * 20 * DT_NS, truth_pos))
        assert isinstance(s, GpsSample) and s.stamp_ns == k * 20 * DT_NS
        enu = geodetic_to_enu(s.latitude_deg, s.longitude_deg, s.altitude_m, home)
        np.testing.assert_allclose(enu - truth_pos, reference[k], atol=1e-6)
    assert s.status == 2
    assert s.h_std_m == pytest.approx(params.horizontal_std_m)
    assert s.v_std_m == pytest.approx(params.vertical_std_m)


def test_latency_and_rate_in_suite(home):
    sp = load_sensors()
    suite = SensorSuite(sp, load_site(), DT_NS, seed=3)
    deliveries: list[tuple[int, GpsSample]] = []
    for k in range(400):                                  # 2 s at 200 Hz
        t = k * DT_NS
        for s in suite.sample(make_truth(t)):
            if isinstance(s, GpsSample):
                deliveries.append((t, s))
    latency_ns = round(sp.gps.latency_s * 1e9)
    assert latency_ns == 50_000_000
    assert all(t - s.stamp_ns == latency_ns for t, s in deliveries)
    stamps = [s.stamp_ns for _, s in deliveries]
    assert stamps[0] == 0
    assert np.all(np.diff(stamps) == round(1e9 / sp.gps.rate_hz))
    assert len(stamps) == 20                              # 10 Hz, valid at 0.0..1.9 s, delivered by 1.95 s
    assert suite.rates_hz["gps"] == 10.0


def test_latency_rounds_up_to_plant_step(home):
    sp = load_sensors()
    sp = dataclasses.replace(sp, gps=dataclasses.replace(sp.gps, latency_s=0.0123))
    suite = SensorSuite(sp, load_site(), DT_NS, seed=3)
    first = next(k for k in range(100)
                 if any(isinstance(s, GpsSample) for s in suite.sample(make_truth(k * DT_NS))))
    assert first * DT_NS == 15_000_000                     # first step at or after 12.3 ms


def test_ideal_fix_is_exact(params, home):
    gps = Gps(params, np.random.default_rng(4), home, ideal=True)
    assert gps.latency_ns == 0
    p = np.array([-1234.5, 987.6, 55.5])
    s = gps.measure(make_truth(0, p))
    enu = geodetic_to_enu(s.latitude_deg, s.longitude_deg, s.altitude_m, home)
    np.testing.assert_allclose(enu, p, atol=1e-6)
    origin = gps.measure(make_truth(0, (0.0, 0.0, 0.0)))
    assert (origin.latitude_deg, origin.longitude_deg) == pytest.approx(home[:2], abs=1e-12)
    assert origin.altitude_m == pytest.approx(home[2], abs=1e-6)


def test_white_part_larger_than_total_is_rejected(params):
    with pytest.raises(ValueError, match="white_std_m"):
        dataclasses.replace(params, white_std_m=1.0)
