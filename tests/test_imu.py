"""IMU model: statistics (Allan deviation), biases, scale factor, saturation, quantisation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from allan import allan_deviation

from borea_sim.maths.stochastic import (
    GM_ADEV_PEAK_RATIO,
    GM_ADEV_PEAK_TAU_RATIO,
    allan_variance_gauss_markov,
    allan_variance_random_walk,
    allan_variance_white,
    gauss_markov_sigma_for_floor,
)
from borea_sim.sensors.imu import Imu, ImuErrorProcess, ImuParams
from borea_sim.sensors.suite import load_sensors
from borea_sim.signals import ImuSample, Truth

G0 = 9.80665


def make_truth(stamp_ns: int = 0, f_B=(0.0, 0.0, G0), omega_B=(0.0, 0.0, 0.0)) -> Truth:
    return Truth(stamp_ns=stamp_ns, position_L=np.zeros(3), velocity_L=np.zeros(3),
                 quat_LB=np.array([1.0, 0.0, 0.0, 0.0]), omega_B=np.array(omega_B, dtype=float),
                 rotor_speed=np.zeros(4), rotor_thrust=np.zeros(4),
                 specific_force_B=np.array(f_B, dtype=float), wind_L=np.zeros(3), on_ground=True)


@pytest.fixture(scope="module")
def params() -> ImuParams:
    return load_sensors().imu


_ERROR_SOURCES = ("noise_density", "bias_instability", "bias_random_walk", "turn_on_bias_std",
                  "scale_factor_std", "cross_axis_std")


def tweak(p: ImuParams, accel: dict | None = None, gyro: dict | None = None, **imu: float) -> ImuParams:
    """``p`` with the given fields of each instrument (and of the IMU itself) replaced."""
    return dataclasses.replace(p, accel=dataclasses.replace(p.accel, **(accel or {})),
                               gyro=dataclasses.replace(p.gyro, **(gyro or {})), **imu)


def quiet(p: ImuParams, accel: dict | None = None, gyro: dict | None = None, **imu: float) -> ImuParams:
    """``p`` with every error source switched off except those given per instrument."""
    return tweak(p, {**dict.fromkeys(_ERROR_SOURCES, 0.0), **(accel or {})},
                 {**dict.fromkeys(_ERROR_SOURCES, 0.0), **(gyro or {})}, **imu)


def run(imu: Imu, n: int, **truth_kw) -> tuple[np.ndarray, np.ndarray]:
    truth = make_truth(**truth_kw)
    acc = np.empty((n, 3))
    gyr = np.empty((n, 3))
    for k in range(n):
        s = imu.measure(truth)
        acc[k] = s.accel_B
        gyr[k] = s.gyro_B
    return acc, gyr


def test_at_rest_level_reads_plus_g_within_bias_and_noise(params):
    imu = Imu(params, np.random.default_rng(11))
    n = 2000
    acc, gyr = run(imu, n)
    mean_a = acc.mean(axis=0)
    # Coarse physical bound: +g up on z, ~0 on x/y, within 5σ of turn-on bias + scale + cross-axis.
    bias_sd = np.hypot(params.accel.bias_std(), G0 * max(params.accel.scale_factor_std,
                                                         params.accel.cross_axis_std))
    assert abs(mean_a[2] - G0) < 5.0 * bias_sd
    assert np.all(np.abs(mean_a[:2]) < 5.0 * bias_sd)
    # Exact expectation from the drawn constants: M f + b0 (GM part bounded by 5σ_GM, noise by 5σ/√n).
    expected = imu.accel_matrix @ np.array([0.0, 0.0, G0]) + imu.accel_turn_on_bias_m_s2
    tol = 5.0 * gauss_markov_sigma_for_floor(params.accel.bias_instability) \
        + 5.0 * params.accel.noise_std(params.rate_hz) / np.sqrt(n)
    np.testing.assert_array_less(np.abs(mean_a - expected), tol)
    np.testing.assert_array_less(np.abs(gyr.mean(axis=0) - imu.gyro_turn_on_bias_rad_s),
                                 5.0 * gauss_markov_sigma_for_floor(params.gyro.bias_instability)
                                 + 5.0 * params.gyro.noise_std(params.rate_hz) / np.sqrt(n))
    # Not ideal: the turn-on bias is really there and is of datasheet size.
    assert np.linalg.norm(imu.accel_turn_on_bias_m_s2) > 1e-3


def test_white_noise_density_from_allan_deviation_at_1s(params):
    proc = ImuErrorProcess(params, np.random.default_rng(1))
    e = proc.draw(int(2000 * params.rate_hz))          # 2000 s
    adev = allan_deviation(e, params.rate_hz, np.array([1.0]))[0]
    np.testing.assert_allclose(adev[:3], params.accel.noise_density, rtol=0.10)
    np.testing.assert_allclose(adev[3:], params.gyro.noise_density, rtol=0.10)


def test_measured_samples_have_configured_density_and_std(params):
    imu = Imu(params, np.random.default_rng(2))
    acc, gyr = run(imu, int(600 * params.rate_hz))      # 600 s through measure(): ADC included
    adev_a = allan_deviation(acc, params.rate_hz, np.array([1.0]))[0]
    adev_g = allan_deviation(gyr, params.rate_hz, np.array([1.0]))[0]
    assert np.mean(adev_a**2) ** 0.5 == pytest.approx(params.accel.noise_density, rel=0.10)
    assert np.mean(adev_g**2) ** 0.5 == pytest.approx(params.gyro.noise_density, rel=0.10)
    # The per-sample σ given to navigation (first differences remove the slow bias terms).
    sd_a = np.std(np.diff(acc, axis=0), axis=0) / np.sqrt(2.0)
    sd_g = np.std(np.diff(gyr, axis=0), axis=0) / np.sqrt(2.0)
    np.testing.assert_allclose(sd_a, params.accel.noise_std(params.rate_hz), rtol=0.05)
    np.testing.assert_allclose(sd_g, params.gyro.noise_std(params.rate_hz), rtol=0.05)


def test_bias_random_walk_gives_plus_half_slope(params):
    p = quiet(params, {"bias_random_walk": params.accel.bias_random_walk},
              {"bias_random_walk": params.gyro.bias_random_walk}, rate_hz=20.0)
    e = ImuErrorProcess(p, np.random.default_rng(3)).draw(20 * 4000)   # 4000 s
    taus = np.array([2.0, 20.0])
    adev = allan_deviation(e, p.rate_hz, taus)
    slope = np.log(adev[1] / adev[0]) / np.log(taus[1] / taus[0])
    np.testing.assert_allclose(slope, 0.5, atol=0.1)
    k = np.array([p.accel.bias_random_walk] * 3 + [p.gyro.bias_random_walk] * 3)
    np.testing.assert_allclose(adev[0], np.sqrt(allan_variance_random_walk(taus[0], k)), rtol=0.15)


def test_gyro_bias_instability_floor(params):
    tc = params.gyro.bias_instability_tau_s
    p = quiet(params, gyro={"bias_instability": params.gyro.bias_instability}, rate_hz=20.0)
    e = ImuErrorProcess(p, np.random.default_rng(4)).draw(int(20 * 200 * tc))[:, 3:]   # 200 T_c
    tau_peak = GM_ADEV_PEAK_TAU_RATIO * tc
    adev = allan_deviation(e, p.rate_hz, np.array([tau_peak / 8.0, tau_peak, tau_peak * 4.0]))
    rms = np.sqrt(np.mean(adev**2, axis=1))
    assert rms[1] == pytest.approx(params.gyro.bias_instability, rel=0.10)
    assert rms[0] < rms[1] and rms[2] < rms[1]          # it is a floor (a peak of the GM term)


def test_full_gyro_allan_curve_matches_sum_of_terms(params):
    p = dataclasses.replace(params, rate_hz=20.0)
    e = ImuErrorProcess(p, np.random.default_rng(5)).draw(20 * 60000)[:, 3:]   # 60000 s
    taus = np.array([1.0, 10.0, 100.0, 600.0])
    adev = np.sqrt(np.mean(allan_deviation(e, p.rate_hz, taus) ** 2, axis=1))

    def model(t: np.ndarray) -> np.ndarray:
        return np.sqrt(allan_variance_white(t, p.gyro.noise_density)
                       + allan_variance_gauss_markov(t, gauss_markov_sigma_for_floor(
                           p.gyro.bias_instability), p.gyro.bias_instability_tau_s)
                       + allan_variance_random_walk(t, p.gyro.bias_random_walk))

    np.testing.assert_allclose(adev, model(taus), rtol=0.10)
    # The floor of the whole curve is of the datasheet's bias-stability size (2 °/h), not below it.
    floor = model(np.logspace(0, 4, 400)).min()
    assert params.gyro.bias_instability <= floor < 1.5 * params.gyro.bias_instability


def test_saturation_and_quantisation(params):
    p = quiet(params)
    imu = Imu(p, np.random.default_rng(6))
    f = (300.0, -300.0, 5.0037)
    w = (50.0, -0.0123456, -50.0)
    acc, gyr = run(imu, 3, f_B=f, omega_B=w)
    la, lg = p.accel.lsb, p.gyro.lsb
    assert la == pytest.approx(24 * G0 / 32768)
    np.testing.assert_allclose(acc[0], [32767 * la, -32768 * la, round(5.0037 / la) * la], rtol=1e-12)
    np.testing.assert_allclose(gyr[0], [32767 * lg, round(-0.0123456 / lg) * lg, -32768 * lg], rtol=1e-12)
    codes = np.concatenate([acc / la, gyr / lg])
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-6)
    # With noise on, every reading is still an integer number of LSB.
    acc2, _ = run(Imu(params, np.random.default_rng(7)), 500)
    np.testing.assert_allclose(acc2 / la, np.rint(acc2 / la), atol=1e-6)


def test_scale_factor_and_cross_axis(params):
    p = quiet(params, {"scale_factor_std": 0.01, "bits": 32}, {"scale_factor_std": 0.01, "bits": 32})
    # (32-bit words make the ADC negligible)
    imu = Imu(p, np.random.default_rng(8))
    s_a = np.diag(imu.accel_matrix) - 1.0
    assert np.all(np.abs(s_a) > 1e-5)
    f = np.array([3.0, -4.0, 9.0])
    w = np.array([0.5, 1.0, -2.0])
    acc, gyr = run(imu, 1, f_B=f, omega_B=w)
    np.testing.assert_allclose(acc[0], (1.0 + s_a) * f, atol=p.accel.lsb)
    np.testing.assert_allclose(gyr[0], np.diag(imu.gyro_matrix) * w, atol=p.gyro.lsb)
    # Cross-axis: a pure z input leaks into x, y by the drawn coupling.
    pc = tweak(p, {"scale_factor_std": 0.0, "cross_axis_std": 0.005})
    imu_c = Imu(pc, np.random.default_rng(9))
    acc_c, _ = run(imu_c, 1)
    np.testing.assert_allclose(acc_c[0][:2], imu_c.accel_matrix[:2, 2] * G0, atol=pc.accel.lsb)
    # The drawn scale factors have the configured spread (400 seeds × 3 axes).
    draws = np.array([np.diag(Imu(p, np.random.default_rng(s)).accel_matrix) - 1.0 for s in range(400)])
    assert draws.std() == pytest.approx(0.01, rel=0.1)


def test_ideal_imu_is_truth(params):
    imu = Imu(params, np.random.default_rng(10), ideal=True)
    t = make_truth(stamp_ns=123, f_B=(0.123456789, -400.0, 9.7), omega_B=(1e-9, -60.0, 0.3))
    s = imu.measure(t)
    assert isinstance(s, ImuSample) and s.stamp_ns == 123
    np.testing.assert_array_equal(s.accel_B, t.specific_force_B)
    np.testing.assert_array_equal(s.gyro_B, t.omega_B)
    assert s.accel_B is not t.specific_force_B


def test_allan_deviation_of_white_noise_and_bad_tau():
    rng = np.random.default_rng(12)
    x = rng.standard_normal(200_000) * 0.3
    taus = np.array([0.01, 0.1, 1.0])
    adev = allan_deviation(x, 100.0, taus)
    np.testing.assert_allclose(adev, 0.3 / np.sqrt(100.0 * taus), rtol=0.05)
    with pytest.raises(ValueError):
        allan_deviation(x, 100.0, np.array([1e-4]))
    with pytest.raises(ValueError):
        allan_deviation(x, 100.0, np.array([1500.0]))


def test_gauss_markov_peak_constants():
    u = np.linspace(0.2, 10.0, 20001)
    avar = allan_variance_gauss_markov(u, 1.0, 1.0)
    assert np.sqrt(avar.max()) == pytest.approx(GM_ADEV_PEAK_RATIO, rel=1e-6)
    assert u[np.argmax(avar)] == pytest.approx(GM_ADEV_PEAK_TAU_RATIO, rel=1e-3)
    # Limits: white-like 2σ²T/τ for τ ≫ T, random-walk-like ... 2σ²τ/(3T) for τ ≪ T.
    assert allan_variance_gauss_markov(1e4, 1.0, 1.0) == pytest.approx(2.0 / 1e4, rel=1e-3)
    assert allan_variance_gauss_markov(1e-3, 1.0, 1.0) == pytest.approx(2.0e-3 / 3.0, rel=1e-2)
