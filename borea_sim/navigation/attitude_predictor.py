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

The state lives in a flat ``float64`` array (layout :data:`ATT`) so that the navigation kernel
(:mod:`borea_sim.navigation.fusion`) runs :func:`attitude_measure` and :func:`attitude_propagate` on it
directly; :class:`AttitudePredictor` is the Python view of one such array.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim.layout import Layout
from borea_sim.maths.pole_placement import AttitudePredictorGains

__all__ = ["ATT", "AttitudePredictor", "attitude_measure", "attitude_propagate", "attitude_reset"]

# layout of the state array
ATT = Layout("AttitudePredictorState", q=1, w=1, d=1, e_q=1, e_w=1, l0=1, m0=1, m1=1)


@njit
def attitude_reset(x: NDArray[np.float64], q: float, w: float, d: float) -> None:
    """Restart at ``(q, w, d)`` with no pending model error."""
    x[ATT.q] = q
    x[ATT.w] = w
    x[ATT.d] = d
    x[ATT.e_q] = 0.0
    x[ATT.e_w] = 0.0


@njit
def attitude_measure(x: NDArray[np.float64], y_q: float, y_w: float) -> None:
    """Model errors ``e_q, e_Ω`` of (25) at the current step (used by the next propagation)."""
    x[ATT.e_q] = y_q - x[ATT.q]
    x[ATT.e_w] = y_w - x[ATT.w]


@njit
def attitude_propagate(x: NDArray[np.float64], u: float) -> None:
    """One step of (25) with the command ``u`` (model units); the model errors are then used up."""
    q = x[ATT.q]
    w = x[ATT.w]
    d = x[ATT.d]
    x[ATT.q] = q + w
    x[ATT.w] = w + d + u + x[ATT.m0] * x[ATT.e_q] + x[ATT.l0] * x[ATT.e_w]
    x[ATT.d] = d + x[ATT.m1] * x[ATT.e_q]
    x[ATT.e_q] = 0.0
    x[ATT.e_w] = 0.0


class AttitudePredictor:
    """Predictor (25); call :meth:`measure` then :meth:`propagate` once per control step.

    ``state`` (optional): the ``ATT.size`` float64 array to keep the state in (a view into the
    navigation's state vector); a new one by default.
    """

    def __init__(self, gains: AttitudePredictorGains, state: NDArray[np.float64] | None = None) -> None:
        self._x = np.zeros(ATT.size) if state is None else state
        if self._x.shape != (ATT.size,) or self._x.dtype != np.float64:
            raise ValueError(f"state must be a float64 array of shape ({ATT.size},)")
        self._x[:] = 0.0
        self.gains = gains

    @property
    def gains(self) -> AttitudePredictorGains:
        return self._gains

    @gains.setter
    def gains(self, g: AttitudePredictorGains) -> None:
        self._gains = g
        self._x[ATT.l0], self._x[ATT.m0], self._x[ATT.m1] = g.l0, g.m0, g.m1

    q = property(lambda self: self._x.item(ATT.q), lambda self, v: self._x.__setitem__(ATT.q, v),
                 doc="tilt (or yaw) estimate q̂")
    w = property(lambda self: self._x.item(ATT.w), lambda self, v: self._x.__setitem__(ATT.w, v),
                 doc="rate estimate Ω̂ = q̇ T (model units)")
    d = property(lambda self: self._x.item(ATT.d), lambda self, v: self._x.__setitem__(ATT.d, v),
                 doc="disturbance estimate d̂_q (per step²)")

    def reset(self, q: float = 0.0, w: float = 0.0, d: float = 0.0) -> None:
        attitude_reset(self._x, float(q), float(w), float(d))

    def measure(self, y_q: float, y_w: float) -> tuple[float, float]:
        """Model errors of the current step (used by the next :meth:`propagate`)."""
        attitude_measure(self._x, float(y_q), float(y_w))
        return self._x.item(ATT.e_q), self._x.item(ATT.e_w)

    def propagate(self, u: float) -> None:
        """Advance one control step with the command ``u`` (model units) of the current step."""
        attitude_propagate(self._x, float(u))
