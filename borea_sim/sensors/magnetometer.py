"""Triaxial magnetometer: Earth field in B with hard/soft-iron distortion, noise and ADC.

Model: ``m_meas = Q( sat( S R_LBᵀ m_L + h + n ) )`` where

* ``m_L``: the site's Earth field in ENU (tesla), from WMM (``config/site.yaml``,
  :meth:`borea_sim.sensors.suite.SiteParams.magnetic_field_L`);
* ``R_LBᵀ``: L → B rotation of the body-to-L quaternion;
* ``S``: soft-iron matrix (symmetric, near identity), ``h``: hard-iron offset (tesla) — either
  configured, or drawn once per seed from the configured σ (residuals after a compass calibration);
* ``n``: white noise; ``sat``: per-axis range; ``Q``: rounding to the resolution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from borea_sim._compiled.jit import fma, njit
from borea_sim.config import spec
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import quat_matrix_entries
from borea_sim.signals import MagSample, Truth

__all__ = ["Magnetometer", "MagnetometerParams"]


#: Readings pre-generated per block.
BLOCK_READINGS = 1024


@dataclass(frozen=True)
class MagnetometerParams:
    """Magnetometer parameters (tesla); see ``config/sensors.yaml`` (section ``magnetometer``).

    ``hard_iron_T`` (3 values) and ``soft_iron_matrix`` (9 values, row-major) fix the distortion
    when given; when null they are drawn once per seed from ``hard_iron_std_T`` and
    ``soft_iron_scale_std`` (diagonal) / ``soft_iron_cross_std`` (symmetric off-diagonal).
    """

    part: str
    rate_hz: float = spec(gt=0.0)
    range_xy_T: float = spec(gt=0.0)
    range_z_T: float = spec(gt=0.0)
    resolution_T: float = spec(ge=0.0)
    noise_std_T: float = spec(ge=0.0)
    hard_iron_std_T: float = spec(ge=0.0)
    soft_iron_scale_std: float = spec(ge=0.0, lt=0.5)
    soft_iron_cross_std: float = spec(ge=0.0, lt=0.5)
    hard_iron_T: tuple[float, float, float] | None = None
    soft_iron_matrix: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.soft_iron_matrix is not None:
            if len(self.soft_iron_matrix) != 9:
                raise ValueError(f"soft_iron_matrix needs 9 values (row-major 3×3), "
                                 f"got {len(self.soft_iron_matrix)}")
            if not np.all(np.isfinite(self.soft_iron_matrix)):
                raise ValueError("soft_iron_matrix must be finite")
            if abs(np.linalg.det(np.reshape(self.soft_iron_matrix, (3, 3)))) < 1e-6:
                raise ValueError("soft_iron_matrix is singular")

    @property
    def noise_std_total_T(self) -> float:
        """1-σ per-axis reading noise: white plus quantisation ``q/√12``."""
        return float(np.hypot(self.noise_std_T, self.resolution_T / np.sqrt(12.0)))

    def covariance_B(self) -> Vec:
        """3×3 reading noise covariance in B (T²), for navigation."""
        return np.eye(3) * self.noise_std_total_T**2


@njit
def _field_B(q: Vec, f: Vec, out: Vec) -> None:
    """``out ← R_LBᵀ f``, ``R_LB`` of the quaternion ``q`` as :func:`~borea_sim.maths.frames.quat_to_matrix`
    forms it, each row summed as numpy's ``quat_to_matrix(q).T @ f`` did (OpenBLAS dgemv, transposed
    3×3: ``(a0 x0 + a1 x1) + a2 x2``)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_matrix_entries(q[0], q[1], q[2], q[3])
    out[0] = (r00 * f[0] + r10 * f[1]) + r20 * f[2]
    out[1] = (r01 * f[0] + r11 * f[1]) + r21 * f[2]
    out[2] = (r02 * f[0] + r12 * f[1]) + r22 * f[2]


@njit
def _reading(S: Vec, b: Vec, hard: Vec, noise: Vec, k: int, rng_hi: Vec, resolution: float, out: Vec) -> None:
    """``out ← Q(clamp(S b + h + n_k))``: soft iron (each row summed as numpy's ``S @ b``, OpenBLAS dgemv
    of a C-order 3×3: ``fma(a2, x2, fma(a0, x0, a1 x1))``), hard iron, noise, range, then the resolution."""
    for i in range(3):
        v = fma(S[i, 2], b[2], fma(S[i, 0], b[0], S[i, 1] * b[1]))
        v = (v + hard[i]) + noise[k, i]
        if v > rng_hi[i]:      # np.minimum(y, range), then np.maximum(y, -range)
            v = rng_hi[i]
        if v < -rng_hi[i]:
            v = -rng_hi[i]
        if resolution > 0.0:
            v = np.rint(v / resolution) * resolution
        out[i] = v


class Magnetometer:
    """Magnetometer of :class:`MagnetometerParams` in the site field ``field_L``.

    Parameters
    ----------
    params : MagnetometerParams
    rng : numpy.random.Generator
        This sensor's own stream; draws hard iron (3), soft-iron diagonal (3) and off-diagonal (3)
        — always, even when configured, so the noise stream does not depend on that choice — then
        noise blocks.
    field_L : (3,) Earth field in ENU, tesla.
    ideal : bool
        Exact ``R_LBᵀ m_L`` (no distortion, noise, saturation or quantisation).
    """

    def __init__(self, params: MagnetometerParams, rng: np.random.Generator, field_L: Vec,
                 ideal: bool = False) -> None:
        p = params
        self.params = params
        self.ideal = ideal
        self._rng = rng
        self.field_L = np.array(field_L, dtype=float)
        if self.field_L.shape != (3,) or not np.all(np.isfinite(self.field_L)):
            raise ValueError(f"field_L must be 3 finite numbers, got {field_L!r}")
        h = rng.standard_normal(3) * p.hard_iron_std_T
        d = rng.standard_normal(3) * p.soft_iron_scale_std
        o = rng.standard_normal(3) * p.soft_iron_cross_std
        S = np.diag(1.0 + d)
        S[0, 1] = S[1, 0] = o[0]
        S[0, 2] = S[2, 0] = o[1]
        S[1, 2] = S[2, 1] = o[2]
        #: Hard-iron offset (T) and soft-iron matrix actually applied.
        self.hard_iron_T = np.array(p.hard_iron_T, dtype=float) if p.hard_iron_T is not None else h
        self.soft_iron = (np.reshape(np.array(p.soft_iron_matrix, dtype=float), (3, 3))
                          if p.soft_iron_matrix is not None else S)
        self._range = np.array([p.range_xy_T, p.range_xy_T, p.range_z_T])
        self._neg_range = -self._range
        self._noise = np.empty((0, 3))
        self._k = 0

    def measure(self, truth: Truth) -> MagSample:
        """The field reading in B at ``truth.stamp_ns``."""
        b = np.empty(3)
        _field_B(truth.quat_LB, self.field_L, b)
        if self.ideal:
            return MagSample(truth.stamp_ns, b)
        p = self.params
        k = self._k
        if k >= self._noise.shape[0]:
            self._noise = self._rng.standard_normal((BLOCK_READINGS, 3)) * p.noise_std_T
            k = 0
        self._k = k + 1
        y = np.empty(3)
        _reading(self.soft_iron, b, self.hard_iron_T, self._noise, k, self._range, p.resolution_T, y)
        return MagSample(truth.stamp_ns, y)
