"""Wind: Gauss–Markov statistics, MIL-F-8785C numbers, gusts, reproducibility, the plant's use of it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from borea_sim.plant.dynamics import Plant
from borea_sim.plant.vehicle import load_vehicle
from borea_sim.plant.wind import (
    GaussMarkov,
    GustParams,
    WindField,
    dryden_low_altitude,
    gust_velocity,
    turbulence_sigma_tau,
)


def _autocorr(x, lag):
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


def test_gauss_markov_sigma_and_correlation_time():
    sigma = np.array([1.3, 0.8, 0.4])
    tau = np.array([0.5, 1.0, 0.25])
    dt = 0.005
    gm = GaussMarkov(sigma, tau, dt, np.random.default_rng(42))
    x = np.concatenate([gm.sample(50_000) for _ in range(12)])  # 3000 s, >= 3000 tau
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.05)
    for j in range(3):
        lag = round(tau[j] / dt)
        assert _autocorr(x[:, j], lag) == pytest.approx(math.exp(-1.0), abs=0.03)
        # correlation time from the one-step correlation, tau = -dt / ln(rho_1)
        tau_hat = -dt / math.log(_autocorr(x[:, j], 1))
        assert tau_hat == pytest.approx(tau[j], rel=0.1)
    # mean zero within 4 standard errors of a correlated sample
    n_eff = x.shape[0] * dt / (2 * tau)
    assert np.all(np.abs(x.mean(axis=0)) < 4 * sigma / np.sqrt(n_eff))


def test_gauss_markov_blocks_are_one_stream():
    a = GaussMarkov(np.ones(3), np.full(3, 0.3), 0.005, np.random.default_rng(9))
    b = GaussMarkov(np.ones(3), np.full(3, 0.3), 0.005, np.random.default_rng(9))
    whole = a.sample(1000)
    parts = np.concatenate([b.sample(1), b.sample(499), b.sample(500)])
    np.testing.assert_allclose(whole, parts, rtol=1e-13, atol=1e-13)


def test_mil_f_8785c_light_turbulence_at_30_m():
    """h = 98.43 ft: base = 0.177 + 0.000823 h = 0.25801."""
    sigma, length = dryden_low_altitude(30.0, 7.717)
    base = 0.177 + 0.000823 * 30.0 / 0.3048
    assert sigma[2] == pytest.approx(0.7717, rel=1e-12)
    assert sigma[0] == pytest.approx(0.7717 / base**0.4, rel=1e-12)
    assert sigma[0] == pytest.approx(1.3265, rel=1e-3)
    assert length[0] == pytest.approx(152.4, rel=2e-3)
    assert length[2] == 30.0
    with pytest.raises(ValueError):
        dryden_low_altitude(400.0, 7.7)


def test_gust_is_one_minus_cosine():
    g = GustParams(start_s=2.0, duration_s=4.0, amplitude_L_m_s=(2.0, 0.0, -1.0))
    u = gust_velocity(np.array([0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), (g,))
    np.testing.assert_allclose(u[:, 0], [0, 0, 1.0, 2.0, 1.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(u[:, 2], -0.5 * u[:, 0], atol=1e-12)


def test_disabled_wind_is_zero_and_mean_only(env_real):
    off = WindField(dataclasses.replace(env_real.wind, enabled=False), 0.005, np.random.default_rng(1), 256)
    np.testing.assert_array_equal(off.next_block(), 0.0)
    calm = dataclasses.replace(env_real.wind, gusts=(),
                               turbulence=dataclasses.replace(env_real.wind.turbulence, enabled=False))
    wf = WindField(calm, 0.005, np.random.default_rng(1), 256)
    np.testing.assert_array_equal(wf.next_block(), np.tile(env_real.wind.mean_L_m_s, (256, 1)))


def test_shipped_wind_statistics(env_real):
    """Configured field: mean as configured and per-axis sigma from MIL-F-8785C (long seeded sample)."""
    turbulence = dataclasses.replace(env_real.wind.turbulence, reference_speed_m_s=100.0)
    wind = dataclasses.replace(env_real.wind, gusts=(), turbulence=turbulence)
    sigma, tau = turbulence_sigma_tau(wind.turbulence)   # tau shortened for a short test
    wf = WindField(wind, 0.005, np.random.default_rng(3), block_len=100_000)
    x = np.concatenate([wf.next_block() for _ in range(4)])
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.1)
    n_eff = x.shape[0] * 0.005 / (2 * tau)
    assert np.all(np.abs(x.mean(axis=0) - wind.mean_L_m_s) < 4 * sigma / np.sqrt(n_eff))


def test_plant_wind_is_the_seeded_field_held_per_step(env_real):
    veh = load_vehicle(environment=env_real)
    plant = Plant(veh, env_real, 0.005, seed=21)
    ref = WindField(env_real.wind, 0.005, np.random.default_rng(21), block_len=Plant.WIND_BLOCK)
    expect = np.concatenate([ref.next_block(), ref.next_block()])
    got = [plant.truth().wind_L.copy()]
    for _ in range(Plant.WIND_BLOCK + 10):  # crosses a block boundary
        plant.step(np.zeros(4))
        got.append(plant.truth().wind_L.copy())
    np.testing.assert_array_equal(np.array(got), expect[:Plant.WIND_BLOCK + 11])
    # the gust is in there at its configured time
    g = env_real.wind.gusts[0]
    k_peak = round((g.start_s + g.duration_s / 2) / 0.005)
    blk = WindField(dataclasses.replace(env_real.wind, turbulence=dataclasses.replace(
        env_real.wind.turbulence, enabled=False)), 0.005, np.random.default_rng(0), k_peak + 1).next_block()
    np.testing.assert_allclose(blk[k_peak], np.add(env_real.wind.mean_L_m_s, g.amplitude_L_m_s), atol=1e-12)
