"""Strapdown IMU model: triaxial accelerometer and gyro sampled once per plant step.

Measurement model, per instrument (accelerometer: specific force ``f_B``; gyro: ``ω_B``), axis by
axis in body frame B (FLU; the IMU is assumed aligned with B at the centre of mass):

``y = Q( sat( M x + b_0 + b_GM(t) + b_RW(t) + n(t) ) )``

* ``M = diag(1 + s) + C``: scale-factor errors ``s`` and cross-axis coupling ``C`` (off-diagonal),
  drawn once per seed;
* ``b_0``: turn-on bias, drawn once per seed (or given: ``InertialSensorParams.turn_on_bias``);
* ``b_GM``: bias instability, a first-order Gauss–Markov process whose Allan-deviation peak equals
  the configured floor (:func:`borea_sim.maths.stochastic.gauss_markov_sigma_for_floor`);
* ``b_RW``: in-run bias random walk (rate random walk; ADEV slope +1/2);
* ``n``: white noise of the datasheet density, per-sample σ = density·√rate;
* ``sat``/``Q``: the ADC — codes ``round(y/LSB)`` clamped to ``[−2^(bits−1), 2^(bits−1) − 1]``,
  ``LSB = range / 2^(bits−1)``.

The truth-independent part (``b_0 + b_GM + b_RW + n``) is pre-generated in blocks
(:class:`ImuErrorProcess`), so a call costs one 6×6 product and the ADC arithmetic (one compiled kernel).
Parameter values and their datasheet sources: ``config/sensors.yaml`` (section ``imu``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_sim._compiled.jit import fma, njit
from borea_sim.config import spec
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.stochastic import (
    gauss_markov_phi,
    gauss_markov_series,
    gauss_markov_sigma_for_floor,
    random_walk_series,
    white_noise_std,
)
from borea_sim.signals import ImuSample, Truth

__all__ = ["Imu", "ImuErrorProcess", "ImuParams", "InertialSensorParams"]


#: the columns of the IMU's converter table (6 rows: accel x y z, gyro x y z): the truth-to-code matrix
#: ``Ms``, the code limits and the step (units per code)
ADC = Layout("ImuAdc", Ms=6, code_hi=1, code_lo=1, lsb=1)


#: Samples pre-generated per block (a block costs ~1 ms; 4096 steps are 20 s at 200 Hz).
BLOCK_SAMPLES = 4096


@dataclass(frozen=True)
class InertialSensorParams:
    """One triaxial instrument of the IMU — the accelerometer (unit ``u`` = m/s²) or the gyro (u = rad/s);
    the same error model for both (module docstring), so it is stated once.

    ``bias_instability`` is the Allan-deviation floor (vendor "bias stability");
    ``bias_random_walk`` the rate-random-walk density K (ADEV = K√(τ/3));
    ``scale_factor_std`` / ``cross_axis_std`` are 1-σ fractions drawn once per seed.
    """

    range: float = spec(gt=0.0)                      # full scale, u
    bits: int = spec(ge=8, le=32)                    # ADC word length
    noise_density: float = spec(ge=0.0)              # white noise, u/√Hz
    bias_instability: float = spec(ge=0.0)           # ADEV floor, u
    bias_instability_tau_s: float = spec(gt=0.0)     # its Gauss–Markov correlation time
    bias_random_walk: float = spec(ge=0.0)           # u/s/√Hz
    turn_on_bias_std: float = spec(ge=0.0)           # u, 1-σ, drawn once per seed
    scale_factor_std: float = spec(ge=0.0, lt=0.2)
    cross_axis_std: float = spec(ge=0.0, lt=0.2)
    #: Turn-on bias given instead of drawn (a dispersed plant sets it; ``None``: drawn from the seed), u.
    turn_on_bias: tuple[float, float, float] | None = spec(ge=-10.0, le=10.0, default=None)

    @property
    def lsb(self) -> float:
        """Resolution: ``range / 2^(bits−1)``, u."""
        return self.range / 2.0 ** (self.bits - 1)

    def noise_std(self, rate_hz: float) -> float:
        """1-σ per-sample noise at ``rate_hz``: white ``density·√rate`` ⊕ quantisation ``LSB/√12``, u."""
        return math.hypot(white_noise_std(self.noise_density, rate_hz), self.lsb / math.sqrt(12.0))

    def covariance(self, rate_hz: float) -> Vec:
        """3×3 per-sample noise covariance at ``rate_hz`` (u²), for navigation."""
        return np.eye(3) * self.noise_std(rate_hz) ** 2

    def bias_std(self) -> float:
        """1-σ of the bias at turn-on (constant ⊕ stationary GM part), u."""
        return math.hypot(self.turn_on_bias_std, gauss_markov_sigma_for_floor(self.bias_instability))


@dataclass(frozen=True)
class ImuParams:
    """IMU parameters, SI units (see ``config/sensors.yaml`` for the datasheet value of each): the part,
    one sample per ``1/rate_hz``, and its two instruments."""

    part: str
    rate_hz: float = spec(gt=0.0)
    accel: InertialSensorParams    # specific force, m/s²
    gyro: InertialSensorParams     # angular rate, rad/s


@njit
def _adc(y: Vec, block: Vec, k: int, code_hi: Vec, code_lo: Vec, lsb: Vec) -> None:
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


@njit
def _imu_codes(adc: Vec, sx: float, sy: float, sz: float, wx: float, wy: float, wz: float, block: Vec, k: int,
               y: Vec) -> None:
    """``y ← ADC(Ms·(f_B, ω_B) + block[k])`` (the model of the module docstring, in ADC codes → units);
    ``adc`` holds ``Ms`` and the converter's limits and step by column (layout :data:`ADC`).

    The 6×6 product is summed as numpy's ``Ms @ v`` (OpenBLAS's double-precision ``gemv`` kernel for six
    columns: the first four products pairwise, ``(p0 + p2) + (p1 + p3)``, then ``+ fma(a4, x4, p5)``),
    so a sample is bit for bit the one the matrix product gave (``tests/test_fast_paths.py``).
    """
    _product6(adc[:, ADC.Ms:ADC.Ms + 6], sx, sy, sz, wx, wy, wz, y)
    _adc(y, block, k, adc[:, ADC.code_hi], adc[:, ADC.code_lo], adc[:, ADC.lsb])


@njit
def _product6(M: Vec, x0: float, x1: float, x2: float, x3: float, x4: float, x5: float, y: Vec) -> None:
    """``y ← M x`` for a 6×6 ``M``, each row summed as OpenBLAS's dgemv kernel sums it (see above)."""
    for i in range(6):
        y[i] = (((M[i, 0] * x0 + M[i, 2] * x2) + (M[i, 1] * x1 + M[i, 3] * x3))
                + fma(M[i, 4], x4, M[i, 5] * x5))


@njit
def _imu_measure(adc: Vec, sf: Vec, om: Vec, block: Vec, k: int, y: Vec) -> None:
    """:func:`_imu_codes` of a specific force ``sf`` (3,) and a body rate ``om`` (3,)."""
    _imu_codes(adc, sf[0], sf[1], sf[2], om[0], om[1], om[2], block, k, y)


@njit
def _imu_measure_rows(adc: Vec, rows: Vec, j0: int, n: int, step: int, i_sf: int, i_om: int, block: Vec,
                      k: int, y: Vec) -> None:
    """:func:`_imu_codes` of rows ``j0, j0 + step, …`` (``n`` of them) of packed truths (specific force
    at ``i_sf``, rate at ``i_om``) with error rows ``k, k + 1, …`` into ``y[0..n)`` (``adc``: :data:`ADC`)."""
    for m in range(n):
        j = j0 + m * step
        _imu_codes(adc, rows[j, i_sf], rows[j, i_sf + 1], rows[j, i_sf + 2], rows[j, i_om], rows[j, i_om + 1],
                   rows[j, i_om + 2], block, k + m, y[m])


def _per_axis(accel: float, gyro: float) -> Vec:
    """``[accel]×3 + [gyro]×3``: one value per column of the (accel x y z, gyro x y z) layout."""
    return np.array([accel] * 3 + [gyro] * 3)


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
        a, g = params.accel, params.gyro
        self._rng = rng
        dt = 1.0 / params.rate_hz
        self.turn_on_bias = rng.standard_normal(6) * _per_axis(a.turn_on_bias_std, g.turn_on_bias_std)
        # given biases replace the drawn ones after the draw, so the rest of the stream is unchanged
        if a.turn_on_bias is not None:
            self.turn_on_bias[:3] = a.turn_on_bias
        if g.turn_on_bias is not None:
            self.turn_on_bias[3:] = g.turn_on_bias
        self._white_std = _per_axis(white_noise_std(a.noise_density, params.rate_hz),
                                    white_noise_std(g.noise_density, params.rate_hz))
        self._gm_std = _per_axis(gauss_markov_sigma_for_floor(a.bias_instability),
                                 gauss_markov_sigma_for_floor(g.bias_instability))
        self._phi_a = gauss_markov_phi(a.bias_instability_tau_s, dt)
        self._phi_g = gauss_markov_phi(g.bias_instability_tau_s, dt)
        self._rw_step = math.sqrt(dt) * _per_axis(a.bias_random_walk, g.bias_random_walk)
        self._gm = rng.standard_normal(6) * self._gm_std   # stationary start
        self._rw = np.zeros(6)

    def draw(self, n: int) -> Vec:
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
        a, g = params.accel, params.gyro
        self.params = params
        self.ideal = ideal
        s = rng.standard_normal(6) * _per_axis(a.scale_factor_std, g.scale_factor_std)
        c = rng.standard_normal(12) * np.array([a.cross_axis_std] * 6 + [g.cross_axis_std] * 6)
        off = ~np.eye(3, dtype=bool)
        Ma = np.diag(1.0 + s[:3])
        Ma[off] = c[:6]
        Mg = np.diag(1.0 + s[3:])
        Mg[off] = c[6:]
        #: ``M = diag(1+s) + C`` of the accelerometer and of the gyro.
        self.accel_matrix = Ma
        self.gyro_matrix = Mg
        self.errors = ImuErrorProcess(params, rng)
        lsb = _per_axis(a.lsb, g.lsb)
        self._lsb = lsb
        M6 = np.zeros((6, 6))
        M6[:3, :3] = Ma
        M6[3:, 3:] = Mg
        self._Ms = M6 / lsb[:, np.newaxis]          # truth → ADC codes
        self._code_hi = _per_axis(2.0 ** (a.bits - 1) - 1.0, 2.0 ** (g.bits - 1) - 1.0)
        self._code_lo = _per_axis(-(2.0 ** (a.bits - 1)), -(2.0 ** (g.bits - 1)))
        self._block = np.empty((0, 6))
        self._k = 0
        adc = np.empty((6, ADC.size))
        adc[:, ADC.Ms:ADC.Ms + 6], adc[:, ADC.lsb] = self._Ms, self._lsb
        adc[:, ADC.code_hi], adc[:, ADC.code_lo] = self._code_hi, self._code_lo
        self._adc = adc

    @property
    def accel_turn_on_bias_m_s2(self) -> Vec:
        return self.errors.turn_on_bias[:3].copy()

    @property
    def gyro_turn_on_bias_rad_s(self) -> Vec:
        return self.errors.turn_on_bias[3:].copy()

    def measure(self, truth: Truth) -> ImuSample:
        """The IMU sample at ``truth.stamp_ns`` (eq. model in the module docstring)."""
        if self.ideal:
            return ImuSample(truth.stamp_ns, np.array(truth.specific_force_B, dtype=float),
                             np.array(truth.omega_B, dtype=float))
        k = self._next_error()
        y = np.empty(6)
        _imu_measure(self._adc, truth.specific_force_B, truth.omega_B, self._block, k, y)
        return ImuSample(truth.stamp_ns, y[:3], y[3:])

    def measure_rows(self, n: int, rows: Vec, j0: int, step: int, i_sf: int, i_om: int) -> Vec:
        """:meth:`measure` of the ``n`` truths packed in ``rows[j0::step]`` (specific force at
        ``rows[j, i_sf:i_sf+3]``, body rate at ``rows[j, i_om:i_om+3]``) as one ``(n, 6)`` array: row ``m``
        is the specific force and the body rate of ``rows[j0 + m step]`` as measured. The same values,
        without building a ``Truth`` and in one kernel call per error block."""
        y = np.empty((n, 6))
        if self.ideal:
            for m in range(n):
                y[m, :3] = rows[j0 + m * step, i_sf:i_sf + 3]
                y[m, 3:] = rows[j0 + m * step, i_om:i_om + 3]
            return y
        done = 0
        while done < n:
            k = self._next_error()  # the first row of this run; a new block is drawn when one is used up
            m = min(n - done, self._block.shape[0] - k)
            self._k = k + m
            _imu_measure_rows(self._adc, rows, j0 + done * step, m, step, i_sf, i_om, self._block, k,
                              y[done:done + m])
            done += m
        return y

    def _next_error(self) -> int:
        """Row of the error block for the next sample (a new block is drawn when one is used up)."""
        k = self._k
        if k >= self._block.shape[0]:
            self._block = self.errors.draw(BLOCK_SAMPLES) / self._lsb
            k = 0
        self._k = k + 1
        return k
