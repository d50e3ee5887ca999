"""Strapdown IMU model: triaxial accelerometer and gyro sampled once per plant step.

Measurement model, per instrument (accelerometer: specific force ``f_B``; gyro: ``ω_B``), axis by
axis in body frame B (FLU; the IMU is assumed aligned with B at the centre of mass):

``y = Q( sat( M x + b_0 + b_GM(t) + b_RW(t) + n(t) ) )``

* ``M = diag(1 + s) + C``: scale-factor errors ``s`` and cross-axis coupling ``C`` (off-diagonal),
  drawn once per seed;
* ``b_0``: turn-on bias, drawn once per seed (or given: ``ImuParams.*_turn_on_bias_*``);
* ``b_GM``: bias instability, a first-order Gauss–Markov process whose Allan-deviation peak equals
  the configured floor (:func:`borea_sim.sensors.noise.gauss_markov_sigma_for_floor`);
* ``b_RW``: in-run bias random walk (rate random walk; ADEV slope +1/2);
* ``n``: white noise of the datasheet density, per-sample σ = density·√rate;
* ``sat``/``Q``: the ADC — codes ``round(y/LSB)`` clamped to ``[−2^(bits−1), 2^(bits−1) − 1]``,
  ``LSB = range / 2^(bits−1)``.

The truth-independent part (``b_0 + b_GM + b_RW + n``) is pre-generated in blocks
(:class:`ImuErrorProcess`), so a call costs one 6×6 product and the ADC arithmetic.
Parameter values and their datasheet sources: ``config/sensors.yaml`` (section ``imu``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from borea_sim._jit import njit
from borea_sim.config import spec
from borea_sim.sensors.noise import (
    gauss_markov_phi,
    gauss_markov_series,
    gauss_markov_sigma_for_floor,
    random_walk_series,
    white_noise_std,
)
from borea_sim.signals import ImuSample, Truth

__all__ = ["Imu", "ImuErrorProcess", "ImuParams"]

Arr = NDArray[np.float64]

#: Samples pre-generated per block (a block costs ~1 ms; 4096 steps are 20 s at 200 Hz).
BLOCK_SAMPLES = 4096


@dataclass(frozen=True)
class ImuParams:
    """IMU parameters, SI units (see ``config/sensors.yaml`` for the datasheet value of each).

    ``*_bias_instability_*`` is the Allan-deviation floor (vendor "bias stability");
    ``*_bias_random_walk_*`` the rate-random-walk density K (ADEV = K√(τ/3));
    ``*_scale_factor_std`` / ``*_cross_axis_std`` are 1-σ fractions drawn once per seed.
    """

    part: str
    rate_hz: float = spec(gt=0.0)
    accel_range_m_s2: float = spec(gt=0.0)
    accel_bits: int = spec(ge=8, le=32)
    accel_noise_density_m_s2_rthz: float = spec(ge=0.0)
    accel_bias_instability_m_s2: float = spec(ge=0.0)
    accel_bias_instability_tau_s: float = spec(gt=0.0)
    accel_bias_random_walk_m_s3_rthz: float = spec(ge=0.0)
    accel_turn_on_bias_std_m_s2: float = spec(ge=0.0)
    accel_scale_factor_std: float = spec(ge=0.0, lt=0.2)
    accel_cross_axis_std: float = spec(ge=0.0, lt=0.2)
    gyro_range_rad_s: float = spec(gt=0.0)
    gyro_bits: int = spec(ge=8, le=32)
    gyro_noise_density_rad_s_rthz: float = spec(ge=0.0)
    gyro_bias_instability_rad_s: float = spec(ge=0.0)
    gyro_bias_instability_tau_s: float = spec(gt=0.0)
    gyro_bias_random_walk_rad_s2_rthz: float = spec(ge=0.0)
    gyro_turn_on_bias_std_rad_s: float = spec(ge=0.0)
    gyro_scale_factor_std: float = spec(ge=0.0, lt=0.2)
    gyro_cross_axis_std: float = spec(ge=0.0, lt=0.2)
    #: Turn-on biases given instead of drawn (a dispersed plant sets them; ``None``: drawn from the seed).
    accel_turn_on_bias_m_s2: tuple[float, float, float] | None = spec(ge=-10.0, le=10.0, default=None)
    gyro_turn_on_bias_rad_s: tuple[float, float, float] | None = spec(ge=-1.0, le=1.0, default=None)

    @property
    def accel_lsb_m_s2(self) -> float:
        """Accelerometer resolution: ``range / 2^(bits−1)``."""
        return self.accel_range_m_s2 / 2.0 ** (self.accel_bits - 1)

    @property
    def gyro_lsb_rad_s(self) -> float:
        """Gyro resolution: ``range / 2^(bits−1)``."""
        return self.gyro_range_rad_s / 2.0 ** (self.gyro_bits - 1)

    def accel_noise_std(self, rate_hz: float | None = None) -> float:
        """1-σ per-sample accelerometer noise (m/s²) at ``rate_hz`` (default: the IMU rate).

        White noise ``density·√rate`` plus the quantisation noise ``LSB/√12``.
        """
        rate = self.rate_hz if rate_hz is None else rate_hz
        return math.hypot(white_noise_std(self.accel_noise_density_m_s2_rthz, rate),
                          self.accel_lsb_m_s2 / math.sqrt(12.0))

    def gyro_noise_std(self, rate_hz: float | None = None) -> float:
        """1-σ per-sample gyro noise (rad/s) at ``rate_hz`` (default: the IMU rate)."""
        rate = self.rate_hz if rate_hz is None else rate_hz
        return math.hypot(white_noise_std(self.gyro_noise_density_rad_s_rthz, rate),
                          self.gyro_lsb_rad_s / math.sqrt(12.0))

    def accel_covariance(self, rate_hz: float | None = None) -> Arr:
        """3×3 per-sample accelerometer noise covariance (m/s²)², for navigation."""
        return np.eye(3) * self.accel_noise_std(rate_hz) ** 2

    def gyro_covariance(self, rate_hz: float | None = None) -> Arr:
        """3×3 per-sample gyro noise covariance (rad/s)², for navigation."""
        return np.eye(3) * self.gyro_noise_std(rate_hz) ** 2

    def accel_bias_std_m_s2(self) -> float:
        """1-σ of the accelerometer bias at turn-on (constant + stationary GM part)."""
        return math.hypot(self.accel_turn_on_bias_std_m_s2,
                          gauss_markov_sigma_for_floor(self.accel_bias_instability_m_s2))

    def gyro_bias_std_rad_s(self) -> float:
        """1-σ of the gyro bias at turn-on (constant + stationary GM part)."""
        return math.hypot(self.gyro_turn_on_bias_std_rad_s,
                          gauss_markov_sigma_for_floor(self.gyro_bias_instability_rad_s))


@njit
def _adc(y: Arr, block: Arr, k: int, code_hi: Arr, code_lo: Arr, lsb: Arr) -> None:
    """In place: ``y ← clamp(rint(y + block[k]), code_lo, code_hi) · lsb`` (the ADC, element by element).

    Same operations, in the same order, as ``+=``, ``np.rint``, ``np.minimum``, ``np.maximum``, ``*=``.
    """
    for i in range(y.shape[0]):
        c = np.rint(y[i] + block[k, i])
        if c > code_hi[i]:
            c = code_hi[i]
        if c < code_lo[i]:
            c = code_lo[i]
        y[i] = c * lsb[i]


class ImuErrorProcess:
    """The additive, truth-independent IMU errors, generated in blocks.

    Columns 0–2 are accelerometer x, y, z (m/s²), columns 3–5 gyro x, y, z (rad/s); each row is
    ``b_0 + b_GM + b_RW + n`` at one IMU sample. State carries over between calls, so
    ``draw(a)`` followed by ``draw(b)`` is one continuous realisation.

    Parameters
    ----------
    params : ImuParams
    rng : numpy.random.Generator
        Draws, in order: the turn-on biases (6), the stationary GM initial state (6), then per
        call ``draw(n)``: white (n×6), GM drive (n×6), random-walk drive (n×6).
    """

    def __init__(self, params: ImuParams, rng: np.random.Generator) -> None:
        p = params
        self._rng = rng
        dt = 1.0 / p.rate_hz
        self.turn_on_bias = rng.standard_normal(6) * np.array(
            [p.accel_turn_on_bias_std_m_s2] * 3 + [p.gyro_turn_on_bias_std_rad_s] * 3)
        # given biases replace the drawn ones after the draw, so the rest of the stream is unchanged
        if p.accel_turn_on_bias_m_s2 is not None:
            self.turn_on_bias[:3] = p.accel_turn_on_bias_m_s2
        if p.gyro_turn_on_bias_rad_s is not None:
            self.turn_on_bias[3:] = p.gyro_turn_on_bias_rad_s
        self._white_std = np.array(
            [white_noise_std(p.accel_noise_density_m_s2_rthz, p.rate_hz)] * 3
            + [white_noise_std(p.gyro_noise_density_rad_s_rthz, p.rate_hz)] * 3)
        self._gm_std = np.array([gauss_markov_sigma_for_floor(p.accel_bias_instability_m_s2)] * 3
                                + [gauss_markov_sigma_for_floor(p.gyro_bias_instability_rad_s)] * 3)
        self._phi_a = gauss_markov_phi(p.accel_bias_instability_tau_s, dt)
        self._phi_g = gauss_markov_phi(p.gyro_bias_instability_tau_s, dt)
        self._rw_step = math.sqrt(dt) * np.array([p.accel_bias_random_walk_m_s3_rthz] * 3
                                                 + [p.gyro_bias_random_walk_rad_s2_rthz] * 3)
        self._gm = rng.standard_normal(6) * self._gm_std   # stationary start
        self._rw = np.zeros(6)

    def draw(self, n: int) -> Arr:
        """The next ``n`` rows of additive error, shape (n, 6)."""
        rng = self._rng
        white = rng.standard_normal((n, 6))
        w_gm = rng.standard_normal((n, 6))
        w_rw = rng.standard_normal((n, 6))
        gm_a, self._gm[:3] = gauss_markov_series(w_gm[:, :3], self._gm[:3], self._phi_a, self._gm_std[:3])
        gm_g, self._gm[3:] = gauss_markov_series(w_gm[:, 3:], self._gm[3:], self._phi_g, self._gm_std[3:])
        rw, self._rw = random_walk_series(w_rw, self._rw, self._rw_step)
        out = white * self._white_std
        out[:, :3] += gm_a
        out[:, 3:] += gm_g
        out += rw
        out += self.turn_on_bias
        return out


class Imu:
    """Accelerometer + gyro of :class:`ImuParams`, one :class:`ImuSample` per :meth:`measure`.

    Parameters
    ----------
    params : ImuParams
    rng : numpy.random.Generator
        This sensor's own stream; draws scale factors (6), cross-axis terms (12), then the
        :class:`ImuErrorProcess`.
    ideal : bool
        Exact truth: no noise, bias, scale, cross-axis, saturation or quantisation.
    """

    def __init__(self, params: ImuParams, rng: np.random.Generator, ideal: bool = False) -> None:
        p = params
        self.params = params
        self.ideal = ideal
        s = rng.standard_normal(6) * np.array([p.accel_scale_factor_std] * 3 + [p.gyro_scale_factor_std] * 3)
        c = rng.standard_normal(12) * np.array([p.accel_cross_axis_std] * 6 + [p.gyro_cross_axis_std] * 6)
        off = ~np.eye(3, dtype=bool)
        Ma = np.diag(1.0 + s[:3])
        Ma[off] = c[:6]
        Mg = np.diag(1.0 + s[3:])
        Mg[off] = c[6:]
        #: ``M = diag(1+s) + C`` of the accelerometer and of the gyro.
        self.accel_matrix = Ma
        self.gyro_matrix = Mg
        self.errors = ImuErrorProcess(p, rng)
        lsb = np.array([p.accel_lsb_m_s2] * 3 + [p.gyro_lsb_rad_s] * 3)
        self._lsb = lsb
        M6 = np.zeros((6, 6))
        M6[:3, :3] = Ma
        M6[3:, 3:] = Mg
        self._Ms = M6 / lsb[:, np.newaxis]          # truth → ADC codes
        self._code_hi = np.array([2.0 ** (p.accel_bits - 1) - 1.0] * 3 + [2.0 ** (p.gyro_bits - 1) - 1.0] * 3)
        self._code_lo = np.array([-(2.0 ** (p.accel_bits - 1))] * 3 + [-(2.0 ** (p.gyro_bits - 1))] * 3)
        self._block = np.empty((0, 6))
        self._k = 0

    @property
    def accel_turn_on_bias_m_s2(self) -> Arr:
        return self.errors.turn_on_bias[:3].copy()

    @property
    def gyro_turn_on_bias_rad_s(self) -> Arr:
        return self.errors.turn_on_bias[3:].copy()

    def measure(self, truth: Truth) -> ImuSample:
        """The IMU sample at ``truth.stamp_ns`` (eq. model in the module docstring)."""
        if self.ideal:
            return ImuSample(truth.stamp_ns, np.array(truth.specific_force_B, dtype=float),
                             np.array(truth.omega_B, dtype=float))
        k = self._k
        if k >= self._block.shape[0]:
            self._block = self.errors.draw(BLOCK_SAMPLES) / self._lsb
            k = 0
        self._k = k + 1
        y = self._Ms @ np.concatenate((truth.specific_force_B, truth.omega_B))
        _adc(y, self._block, k, self._code_hi, self._code_lo, self._lsb)
        return ImuSample(truth.stamp_ns, y[:3], y[3:])
