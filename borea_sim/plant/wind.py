"""Environment parameters and the wind field: mean wind, Gauss–Markov turbulence, 1−cos gusts.

The wind enters the plant through the air-relative velocity of the rotor hubs (rotor drag, eq. 2) and of
the body (parasitic drag); it is sampled once per plant step and held over the step.

Turbulence is a first-order Gauss–Markov process per L axis, the discrete-time exact form of

.. math:: \\dot u = -u/\\tau + \\sigma\\sqrt{2/\\tau}\\, n(t),

i.e. ``u[k+1] = phi u[k] + sigma sqrt(1 - phi^2) n[k]``, ``phi = exp(-dt/tau)``, started stationary. It is
the first-order approximation of the Dryden spectrum (same variance and integral time scale
``tau = L/V``) with the MIL-F-8785C low-altitude intensities and scale lengths
(:func:`dryden_low_altitude`). Samples are generated in blocks with a compiled recursion
(:func:`borea_sim.maths.stochastic.first_order_filter`, scipy's ``lfilter`` bit for bit) from
``numpy.random.default_rng(seed)``, so a run is reproducible and the per-step cost is one array read.

References
----------
MIL-F-8785C, *Flying Qualities of Piloted Airplanes*, 1980, sec. 3.7 (atmospheric disturbances).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from borea_sim.config import load_config, spec
from borea_sim.maths.arrays import Vec
from borea_sim.maths.stochastic import first_order_filter

__all__ = [
    "EnvironmentParams",
    "GaussMarkov",
    "GustParams",
    "TurbulenceParams",
    "WindField",
    "WindParams",
    "dryden_low_altitude",
    "gauss_markov_coefficients",
    "gust_velocity",
    "load_environment",
    "turbulence_sigma_tau",
]

_FT = 0.3048


@dataclass(frozen=True)
class GustParams:
    """One discrete full ``1 − cos`` gust: ``u = A/2 (1 − cos(2π (t − t0)/T))`` for ``t0 <= t <= t0 + T``."""

    start_s: float = spec(ge=0.0)
    duration_s: float = spec(gt=0.0)
    amplitude_L_m_s: tuple[float, float, float] = spec(ge=-50.0, le=50.0)


@dataclass(frozen=True)
class TurbulenceParams:
    """MIL-F-8785C low-altitude turbulence primitives (see :func:`dryden_low_altitude`)."""

    enabled: bool
    w20_m_s: float = spec(ge=0.0, le=40.0)
    altitude_m: float = spec(gt=0.0, le=300.0)
    reference_speed_m_s: float = spec(gt=0.0, le=100.0)


@dataclass(frozen=True)
class WindParams:
    """Mean wind in L, turbulence and gusts; ``enabled = False`` means still air."""

    enabled: bool
    mean_L_m_s: tuple[float, float, float] = spec(ge=-50.0, le=50.0)
    turbulence: TurbulenceParams
    gusts: tuple[GustParams, ...] = spec(default=())


@dataclass(frozen=True)
class EnvironmentParams:
    """Gravity, air density and wind (``config/environment.yaml``)."""

    gravity_m_s2: float = spec(gt=9.7, lt=9.9)
    air_density_kg_m3: float = spec(gt=0.5, lt=1.5)
    wind: WindParams


def load_environment(path: str | Path | None = None) -> EnvironmentParams:
    """Load :class:`EnvironmentParams` from ``config/environment.yaml`` (or ``path``).

    Raises
    ------
    ConfigError
        Unknown/missing key, NaN, out-of-range value; the message is one line.
    """
    return load_config(EnvironmentParams, "environment.yaml", path)


def dryden_low_altitude(altitude_m: float, w20_m_s: float) -> tuple[Vec, Vec]:
    """MIL-F-8785C low-altitude (h < 1000 ft) turbulence intensities and scale lengths.

    ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``,
    ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` with ``h`` in feet.

    Returns
    -------
    sigma_m_s, length_m : (3,) arrays
        For the L axes (east, north, up): the horizontal components use (u, v), the vertical one w.

    Raises
    ------
    ValueError
        Altitude not in (0, 1000 ft] or negative W20.
    """
    h_ft = altitude_m / _FT
    if not 0.0 < h_ft <= 1000.0:
        raise ValueError(f"altitude must be in (0, 304.8] m for the low-altitude model, got {altitude_m}")
    if w20_m_s < 0.0:
        raise ValueError(f"W20 must be >= 0, got {w20_m_s}")
    base = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20_m_s
    sigma_u = sigma_w / base**0.4
    l_u = h_ft / base**1.2 * _FT
    l_w = altitude_m
    return np.array([sigma_u, sigma_u, sigma_w]), np.array([l_u, l_u, l_w])


def turbulence_sigma_tau(turbulence: TurbulenceParams) -> tuple[Vec, Vec]:
    """Gauss–Markov ``sigma`` (m/s) and correlation time ``tau = L / V`` (s) per L axis."""
    sigma, length = dryden_low_altitude(turbulence.altitude_m, turbulence.w20_m_s)
    return sigma, length / turbulence.reference_speed_m_s


def gauss_markov_coefficients(sigma: Vec, tau_s: Vec, dt_s: float) -> tuple[Vec, Vec]:
    """Exact discretisation of the first-order Gauss–Markov process.

    Returns ``phi = exp(-dt/tau)`` and the driving gain ``c = sigma sqrt(1 - phi^2)`` such that
    ``u[k+1] = phi u[k] + c n[k]`` with unit white ``n`` has stationary standard deviation ``sigma``
    and autocorrelation ``exp(-|t|/tau)``.
    """
    sigma = np.asarray(sigma, dtype=float)
    tau_s = np.asarray(tau_s, dtype=float)
    if np.any(tau_s <= 0.0) or dt_s <= 0.0:
        raise ValueError("tau and dt must be > 0")
    phi = np.exp(-dt_s / tau_s)
    return phi, sigma * np.sqrt(1.0 - phi * phi)


class GaussMarkov:
    """Vector first-order Gauss–Markov process, sampled every ``dt_s``, generated in blocks.

    Parameters
    ----------
    sigma, tau_s : (n,) arrays
        Stationary standard deviation and correlation time per component.
    dt_s : float
        Sample period.
    rng : numpy.random.Generator
        Source of the unit normal driving noise; the first sample is drawn from the stationary law.
    """

    def __init__(self, sigma: Vec, tau_s: Vec, dt_s: float, rng: np.random.Generator) -> None:
        self.sigma = np.asarray(sigma, dtype=float)
        self.phi, self.gain = gauss_markov_coefficients(self.sigma, np.asarray(tau_s, float), dt_s)
        self._rng = rng
        self._last: Vec | None = None

    def sample(self, n: int) -> Vec:
        """The next ``n`` consecutive samples, shape ``(n, len(sigma))``."""
        m = self.sigma.size
        noise = self._rng.standard_normal((n, m))
        if self._last is None:  # stationary start: u[0] = sigma n[0]
            first = self.sigma * noise[0]
            out = np.empty((n, m))
            out[0] = first
            if n > 1:
                out[1:] = self._filter(noise[1:], first)
        else:
            out = self._filter(noise, self._last)
        self._last = out[-1].copy()
        return out

    def _filter(self, noise: Vec, previous: Vec) -> Vec:
        out = np.empty_like(noise)
        for j in range(noise.shape[1]):  # u[k] = phi u[k-1] + c n[k], initial condition u[-1] = previous
            col = np.ascontiguousarray(noise[:, j:j + 1])
            out[:, j] = first_order_filter(col, float(self.gain[j]), float(-self.phi[j]),
                                           np.array([self.phi[j] * previous[j]]))[:, 0]
        return out


def gust_velocity(t_s: Vec, gusts: tuple[GustParams, ...]) -> Vec:
    """Sum of the ``1 − cos`` gusts at times ``t_s``; shape ``(len(t_s), 3)``."""
    t = np.asarray(t_s, dtype=float)
    out = np.zeros((t.size, 3))
    for g in gusts:
        phase = (t - g.start_s) / g.duration_s
        inside = (phase >= 0.0) & (phase <= 1.0)
        shape = np.where(inside, 0.5 * (1.0 - np.cos(2.0 * math.pi * phase)), 0.0)
        out += shape[:, None] * np.asarray(g.amplitude_L_m_s)[None, :]
    return out


class WindField:
    """Wind velocity in L at the plant sample times ``t_k = k dt``, served in blocks.

    Parameters
    ----------
    params : WindParams
    dt_s : float
        Plant step.
    rng : numpy.random.Generator
        Turbulence noise source (seeded by the caller).
    block_len : int
        Samples generated per block.
    """

    def __init__(self, params: WindParams, dt_s: float, rng: np.random.Generator,
                 block_len: int = 4096) -> None:
        if block_len < 1:
            raise ValueError(f"block_len must be >= 1, got {block_len}")
        if dt_s <= 0.0:
            raise ValueError(f"dt must be > 0, got {dt_s}")
        self.params = params
        self.dt_s = dt_s
        self.block_len = block_len
        self._next_index = 0
        self._mean = np.asarray(params.mean_L_m_s, dtype=float)
        self._gm: GaussMarkov | None = None
        if params.enabled and params.turbulence.enabled:
            sigma, tau = turbulence_sigma_tau(params.turbulence)
            self._gm = GaussMarkov(sigma, tau, dt_s, rng)

    def next_block(self) -> Vec:
        """The next ``block_len`` samples, shape ``(block_len, 3)``, C-contiguous float64."""
        n = self.block_len
        k0 = self._next_index
        self._next_index += n
        if not self.params.enabled:
            return np.zeros((n, 3))
        out = np.repeat(self._mean[None, :], n, axis=0)
        if self._gm is not None:
            out += self._gm.sample(n)
        if self.params.gusts:
            out += gust_velocity((k0 + np.arange(n)) * self.dt_s, self.params.gusts)
        return np.ascontiguousarray(out)

