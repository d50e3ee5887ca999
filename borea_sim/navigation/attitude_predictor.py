"""Attitude state predictor (25), one horizontal tilt axis (also used for spin).

State ``[q̂, Ω̂, d̂_q]`` in model units (``q`` dimensionless, ``Ω = q̇ T``, ``d_q`` per step²), measured
angle ``y_q`` and rate ``y_Ω`` every control step:

    e_q = y_q − q̂,  e_Ω = y_Ω − Ω̂
    q̂(i+1)   = q̂ + Ω̂
    Ω̂(i+1)   = Ω̂ + d̂_q + u + m0 e_q + l0 e_Ω
    d̂_q(i+1) = d̂_q + m1 e_q

(the input matrix of (25) as printed pairs ``m0`` with the gyro; the angle error is meant, which is what
makes the error polynomial ``s³ + l0 s² + m0 s + m1``.) The angle measurement comes from the attitude
filter (:mod:`borea_sim.navigation.ahrs`:
gyro integration corrected by the accelerometer and, at its lower rate,
the magnetometer); the rate measurement from the gyro through (14).
"""

from __future__ import annotations

from borea_sim.pole_placement import AttitudePredictorGains

__all__ = ["AttitudePredictor"]


class AttitudePredictor:
    """Predictor (25); call :meth:`measure` then :meth:`propagate` once per control step."""

    def __init__(self, gains: AttitudePredictorGains) -> None:
        self.gains = gains
        self.q = 0.0
        self.w = 0.0
        self.d = 0.0
        self._eq = 0.0
        self._ew = 0.0

    def reset(self, q: float = 0.0, w: float = 0.0, d: float = 0.0) -> None:
        self.q, self.w, self.d = q, w, d
        self._eq = self._ew = 0.0

    def measure(self, y_q: float, y_w: float) -> tuple[float, float]:
        """Model errors of the current step (used by the next :meth:`propagate`)."""
        self._eq = y_q - self.q
        self._ew = y_w - self.w
        return self._eq, self._ew

    def propagate(self, u: float) -> None:
        """Advance one control step with the command ``u`` (model units) of the current step."""
        g = self.gains
        q, w, d = self.q, self.w, self.d
        self.q = q + w
        self.w = w + d + u + g.m0 * self._eq + g.l0 * self._ew
        self.d = d + g.m1 * self._eq
        self._eq = self._ew = 0.0
