"""Stochastic error processes shared by the sensor models.

Every process is generated in **blocks** from standard-normal draws so that a sensor model pays
one vectorised call every few thousand samples instead of one random draw per sample. The maths is
exact discretisation at the sample interval ``dt``:

* white noise of density ``N`` (unit/√Hz) sampled at ``f_s``: per-sample σ = ``N·√f_s``;
* first-order Gauss–Markov (GM) process of stationary σ and correlation time ``T``:
  ``x[k] = φ x[k-1] + σ √(1-φ²) w[k]``, ``φ = exp(-dt/T)``;
* random walk of density ``K`` (unit/√s): ``b[k] = b[k-1] + K √dt w[k]``.

Their Allan variances (IEEE Std 952-1997, Annex C; El-Sheimy et al., IEEE TIM 57(1), 2008) are
given as functions so tests and navigation can compare simulated noise with its specification.

References
----------
IEEE Std 952-1997, *Specification Format Guide and Test Procedure for Single-Axis Interferometric
Fiber Optic Gyros*, Annex C (Allan variance).
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim.maths.arrays import Vec

__all__ = [
    "GM_ADEV_PEAK_RATIO",
    "GM_ADEV_PEAK_TAU_RATIO",
    "allan_variance_gauss_markov",
    "allan_variance_random_walk",
    "allan_variance_white",
    "first_order_filter",
    "gauss_markov_phi",
    "gauss_markov_series",
    "gauss_markov_sigma_for_floor",
    "random_walk_series",
    "white_noise_std",
]


def white_noise_std(density: float, rate_hz: float) -> float:
    """Per-sample σ of white noise of density ``density`` (unit/√Hz) sampled at ``rate_hz``.

    Means of ``m`` independent samples of variance ``σ²`` have variance ``σ²/m``; for white noise
    this is also its Allan variance at ``τ = m/f_s``, which must equal ``N²/τ`` (IEEE Std 952,
    Annex C, two-sided PSD ``N²``). Hence ``σ² = N² f_s`` and ``ADEV(1 s) = N``.
    """
    if rate_hz <= 0.0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    return density * math.sqrt(rate_hz)


def gauss_markov_phi(tau_s: float, dt_s: float) -> float:
    """Discrete pole ``φ = exp(-dt/T)`` of a first-order Gauss–Markov process."""
    if tau_s <= 0.0 or dt_s <= 0.0:
        raise ValueError(f"tau_s and dt_s must be > 0, got {tau_s!r}, {dt_s!r}")
    return math.exp(-dt_s / tau_s)


def gauss_markov_series(w: Vec, x0: Vec, phi: float, sigma: Vec | float) -> tuple[Vec, Vec]:
    """Run ``x[k] = φ x[k-1] + σ√(1-φ²) w[k]`` over the rows of ``w`` from the state ``x0``.

    Parameters
    ----------
    w : (n, m) standard-normal draws (one column per axis).
    x0 : (m,) state before the first row.
    phi : discrete pole, see :func:`gauss_markov_phi`.
    sigma : stationary σ per column (scalar or (m,)).

    Returns
    -------
    x : (n, m) process values; last : (m,) copy of the final state (the next block's ``x0``).
    """
    q = np.asarray(sigma, dtype=float) * math.sqrt(max(0.0, 1.0 - phi * phi))
    zi = phi * np.asarray(x0, dtype=float)
    x = first_order_filter(np.ascontiguousarray(w * q, dtype=float), 1.0, -phi, zi)
    return x, x[-1].copy()


def random_walk_series(w: Vec, b0: Vec, step_std: Vec | float) -> tuple[Vec, Vec]:
    """Run ``b[k] = b[k-1] + step_std·w[k]`` over the rows of ``w`` from ``b0``.

    ``step_std = K √dt`` for a random walk of density ``K`` (unit/√s).
    """
    b = np.cumsum(w * np.asarray(step_std, dtype=float), axis=0)
    b += np.asarray(b0, dtype=float)[np.newaxis, :]
    return b, b[-1].copy()


def allan_variance_white(tau_s: Vec | float, density: float) -> Vec:
    """AVAR of white noise of density ``N``: ``N²/τ`` (slope −1/2 in ADEV)."""
    return density**2 / np.asarray(tau_s, dtype=float)


def allan_variance_random_walk(tau_s: Vec | float, density: float) -> Vec:
    """AVAR of a random walk of density ``K``: ``K² τ / 3`` (slope +1/2 in ADEV)."""
    return density**2 * np.asarray(tau_s, dtype=float) / 3.0


def allan_variance_gauss_markov(tau_s: Vec | float, sigma: float, tc_s: float) -> Vec:
    """AVAR of a first-order GM process (stationary σ, correlation time ``T_c``).

    ``σ²(τ) = (2σ²T_c/τ)·[1 − (T_c/2τ)(3 − 4e^{−τ/T_c} + e^{−2τ/T_c})]``
    (the PSD form ``q_c T_c²/τ [...]`` of IEEE Std 952 with ``q_c = 2σ²/T_c``).
    """
    u = np.asarray(tau_s, dtype=float) / tc_s
    return sigma**2 * (2.0 / u) * (1.0 - (3.0 - 4.0 * np.exp(-u) + np.exp(-2.0 * u)) / (2.0 * u))


def _gm_peak() -> tuple[float, float]:
    """The ADEV peak of a unit-σ GM process and its τ/T_c, by bounded scalar maximisation."""
    from scipy.optimize import minimize_scalar

    def neg(u: float) -> float:
        return -float(allan_variance_gauss_markov(u, 1.0, 1.0))

    res = minimize_scalar(neg, bounds=(0.1, 10.0), method="bounded", options={"xatol": 1e-10})
    return math.sqrt(-res.fun), float(res.x)


#: ADEV peak of a unit-σ GM process (≈ 0.6174) and the τ/T_c where it occurs (≈ 1.893): the values of
#: :func:`_gm_peak`, written out so that importing the sensors does not import and run scipy.optimize
#: (a test checks they are equal to the last bit).
GM_ADEV_PEAK_RATIO, GM_ADEV_PEAK_TAU_RATIO = 0.6173642831444414, 1.892617860206025


@njit
def first_order_filter(x: Vec, b0: float, a1: float, z0: Vec) -> Vec:
    """``scipy.signal.lfilter([b0], [1, a1], x, axis=0, zi=z0[None])[0]`` for 2-D ``x``, bit for bit.

    The same direct-form-II-transposed recursion scipy runs (``y = z + b0 x``, ``z = x·0 − a1 y``),
    without importing scipy.signal (about half of ``borea sim``'s import time).
    """
    n, m = x.shape
    y = np.empty_like(x)
    for j in range(m):
        z = z0[j]
        for k in range(n):
            yk = z + b0 * x[k, j]
            y[k, j] = yk
            z = x[k, j] * 0.0 - yk * a1
    return y


def gauss_markov_sigma_for_floor(floor: float) -> float:
    """Stationary σ of the GM process whose Allan-deviation peak equals ``floor``.

    Bias instability is modelled as a GM process; a datasheet "bias stability" is read as the
    Allan-deviation floor, reached by the GM process at ``τ ≈ 1.89 T_c`` with value
    ``0.6174 σ`` (derived from :func:`allan_variance_gauss_markov`).
    """
    return floor / GM_ADEV_PEAK_RATIO
