"""Horizontal polynomial guidance, eqs. (18)–(22), and the automatic manoeuvre time (Fig. 3).

Per axis, the feedback-linearised horizontal dynamics is a chain of four integrators
``snap → jerk (Ω) → acceleration (q) → velocity → position`` (the paper's ``[Ω, q, v, x]`` in
continuous time, ``q`` being the acceleration ``a·q_tilt``). A cubic command ``u(t) = [1 t t² t³]·a``
(18) moves the chain from any initial state to rest at the target in ``T_m`` seconds; the coefficient
vector solves ``x(T_m) = x_0(T_m) + T1 A T2 a`` (21)–(22). Because the whole chain is continuous, tilt
and tilt rate never jump ("the attitude variables are not forced").

``T_m`` is the shortest time for which the acceleration (tilt), jerk (tilt rate), velocity and total
thrust stay within their limits along the path, found by bisection on a sampled evaluation.

The per-step evaluation is a numba kernel (:func:`manoeuvre_at`) on the manoeuvre packed once
(:attr:`PolynomialManoeuvre.packed`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import py_max, py_min
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec

__all__ = ["A_MATRIX", "PolynomialManoeuvre", "chain_state", "choose_manoeuvre_time", "manoeuvre_at",
           "solve_coefficients"]


#: :attr:`PolynomialManoeuvre.packed`: start, duration, end (``t0 + t_m``), target (x, y), then per axis
#: the initial chain state ``[jerk, acceleration, velocity, position]`` and the coefficients ``a0..a3``.
M = Layout("PackedManoeuvre", t0=1, t_m=1, end=1, target=2, x0=2 * 4, coeffs=2 * 4)
#: one axis of :func:`manoeuvre_at`'s output: the chain (18)–(19) with its command
CHAIN = Layout("ChainState", snap=1, jerk=1, acceleration=1, velocity=1, position=1)

#: The constant matrix A of eq. (20).
A_MATRIX = np.array([
    [1.0, 1 / 2, 1 / 3, 1 / 4],
    [1.0, 1 / 3, 1 / 6, 1 / 10],
    [1.0, 1 / 4, 1 / 10, 1 / 20],
    [1.0, 1 / 5, 1 / 15, 1 / 35],
])
_A_INV = np.linalg.inv(A_MATRIX)


def _free_response(x0: Sequence[float], t: float) -> Vec:
    """``x_0(t)`` of eq. (19): the chain with zero command. ``x0 = [Ω, q, v, x]``."""
    w, q, v, x = x0
    return np.array([w, q + w * t, v + q * t + w * t * t / 2, x + v * t + q * t * t / 2 + w * t ** 3 / 6])


def solve_coefficients(x0: Sequence[float], xf: Sequence[float], t_m: float) -> Vec:
    """Eq. (22): ``a = T2⁻¹ A⁻¹ T1⁻¹ (x(T_m) − x_0(T_m))`` for the state ``[Ω, q, v, x]``."""
    if not t_m > 0.0:
        raise ValueError(f"manoeuvre time must be > 0, got {t_m!r}")
    t = t_m
    T1_inv = np.array([1 / t, 2 / t ** 2, 6 / t ** 3, 24 / t ** 4])
    T2_inv = np.array([1.0, 1 / t, 1 / t ** 2, 1 / t ** 3])
    rhs = T1_inv * (np.asarray(xf, dtype=float) - _free_response(x0, t))
    return T2_inv * (_A_INV @ rhs)


def chain_state(x0: Sequence[float], a: Vec, t: float | Vec) -> Vec:
    """Eqs. (18)–(19): ``[u, Ω, q, v, x]`` at time(s) ``t`` (array shape ``(5,)`` or ``(5, n)``)."""
    t = np.asarray(t, dtype=float)
    w0, q0, v0, p0 = x0
    a0, a1, a2, a3 = a
    u = a0 + a1 * t + a2 * t ** 2 + a3 * t ** 3
    w = w0 + a0 * t + a1 * t ** 2 / 2 + a2 * t ** 3 / 3 + a3 * t ** 4 / 4
    q = q0 + w0 * t + a0 * t ** 2 / 2 + a1 * t ** 3 / 6 + a2 * t ** 4 / 12 + a3 * t ** 5 / 20
    v = (v0 + q0 * t + w0 * t ** 2 / 2 + a0 * t ** 3 / 6 + a1 * t ** 4 / 24 + a2 * t ** 5 / 60
         + a3 * t ** 6 / 120)
    x = (p0 + v0 * t + q0 * t ** 2 / 2 + w0 * t ** 3 / 6 + a0 * t ** 4 / 24 + a1 * t ** 5 / 120
         + a2 * t ** 6 / 360 + a3 * t ** 7 / 840)
    return np.array([u, w, q, v, x])


@njit
def _chain_state_of(packed: Vec, x: int, c: int, t: float, t2: float, t3: float, t4: float, t5: float,
                    t6: float, t7: float) -> tuple[float, float, float, float, float]:
    """:func:`chain_state` at one time on floats: the chain start ``[Ω, q, v, x]`` at ``packed[x:]``, the
    coefficients at ``packed[c:]``; ``t2…t7`` the powers of ``t``, same operation order."""
    w0, q0, v0, p0 = packed[x], packed[x + 1], packed[x + 2], packed[x + 3]
    a0, a1, a2, a3 = packed[c], packed[c + 1], packed[c + 2], packed[c + 3]
    u = a0 + a1 * t + a2 * t2 + a3 * t3
    w = w0 + a0 * t + a1 * t2 / 2 + a2 * t3 / 3 + a3 * t4 / 4
    q = q0 + w0 * t + a0 * t2 / 2 + a1 * t3 / 6 + a2 * t4 / 12 + a3 * t5 / 20
    v = v0 + q0 * t + w0 * t2 / 2 + a0 * t3 / 6 + a1 * t4 / 24 + a2 * t5 / 60 + a3 * t6 / 120
    x = (p0 + v0 * t + q0 * t2 / 2 + w0 * t3 / 6 + a0 * t4 / 24 + a1 * t5 / 120 + a2 * t6 / 360
         + a3 * t7 / 840)
    return u, w, q, v, x


@njit
def manoeuvre_at(packed: Vec, t: float, out: Vec) -> None:
    """:meth:`PolynomialManoeuvre.evaluate` of a packed manoeuvre into ``out`` (10,): per axis
    ``[snap, jerk, acceleration, velocity, position]``.

    The powers of ``τ`` are those numpy forms for a 0-d array, as :func:`chain_state` did: ``τ²`` is
    ``τ·τ`` (numpy's square), ``τ³…τ⁷`` libm's ``pow`` (numba does not rewrite ``pow(τ, n)`` for
    ``n ≥ 3`` without fastmath; for ``n = 2`` LLVM would, hence the product).
    """
    t0, t_m = packed[M.t0], packed[M.t_m]
    if t - t0 >= t_m:
        for k in range(2):
            for j in range(CHAIN.position):
                out[CHAIN.size * k + j] = 0.0
            out[CHAIN.size * k + CHAIN.position] = packed[M.target + k]
        return
    tau = py_min(py_max(t - t0, 0.0), t_m)
    t2 = tau * tau
    t3, t4, t5 = math.pow(tau, 3.0), math.pow(tau, 4.0), math.pow(tau, 5.0)
    t6, t7 = math.pow(tau, 6.0), math.pow(tau, 7.0)
    for k in range(2):
        u, w, q, v, p = _chain_state_of(packed, M.x0 + 4 * k, M.coeffs + 4 * k, tau, t2, t3, t4, t5, t6, t7)
        o = CHAIN.size * k
        out[o + CHAIN.snap] = u
        out[o + CHAIN.jerk] = w
        out[o + CHAIN.acceleration] = q
        out[o + CHAIN.velocity] = v
        out[o + CHAIN.position] = p


@dataclass(frozen=True)
class PolynomialManoeuvre:
    """One manoeuvre of both horizontal axes (L frame x and y) starting at ``t0``, lasting ``t_m``.

    ``x0`` holds, per axis, the initial chain state ``[jerk, acceleration, velocity, position]``.
    """

    t0: float
    t_m: float
    x0: tuple[tuple[float, float, float, float], tuple[float, float, float, float]]
    coeffs: tuple[tuple[float, ...], tuple[float, ...]]
    target: tuple[float, float]

    @classmethod
    def plan(cls, t0: float, x0: Sequence[Sequence[float]], target: Sequence[float], t_m: float
             ) -> PolynomialManoeuvre:
        xs = tuple(tuple(float(v) for v in ax) for ax in x0)
        coeffs = tuple(tuple(float(c) for c in solve_coefficients(xs[k], (0.0, 0.0, 0.0, target[k]), t_m))
                       for k in range(2))
        return cls(t0, t_m, xs, coeffs, (float(target[0]), float(target[1])))  # type: ignore[arg-type]

    @cached_property
    def packed(self) -> Vec:
        """The manoeuvre as :func:`manoeuvre_at` reads it (layout :data:`M`; not to be modified)."""
        return np.array([self.t0, self.t_m, self.t0 + self.t_m, *self.target, *self.x0[0], *self.x0[1],
                         *self.coeffs[0], *self.coeffs[1]], dtype=float)

    def evaluate(self, t: float) -> NDArray[np.float64]:
        """``(2, 5)`` array: per axis ``[snap, jerk, acceleration, velocity, position]`` at ``t``."""
        out = np.empty(10)
        manoeuvre_at(self.packed, t, out)
        return out.reshape(2, 5)


def _peaks(x0s: Sequence[Sequence[float]], targets: Sequence[float], t_m: float, n: int,
           wind_accel: Sequence[float] = (0.0, 0.0), drag_rate: float = 0.0
           ) -> tuple[float, float, float, float]:
    """Peaks along the path of the reference acceleration, jerk and speed, and of the *total* horizontal
    acceleration the thrust must give, ``|a(t) − â_w + k v(t)|`` (B1: the manoeuvre's acceleration, the
    wind's share (W5) and the drag of the vehicle's own motion, linear model of W5)."""
    tau = np.linspace(0.0, t_m, n)
    states = [chain_state(x0s[k], solve_coefficients(x0s[k], (0, 0, 0, targets[k]), t_m), tau)
              for k in range(2)]
    acc = np.hypot(states[0][2], states[1][2])
    jerk = np.hypot(states[0][1], states[1][1])
    vel = np.hypot(states[0][3], states[1][3])
    total = np.hypot(states[0][2] - wind_accel[0] + drag_rate * states[0][3],
                     states[1][2] - wind_accel[1] + drag_rate * states[1][3])
    return float(acc.max()), float(jerk.max()), float(vel.max()), float(total.max())


def choose_manoeuvre_time(x0s: Sequence[Sequence[float]], targets: Sequence[float], *, accel_max: float,
                          jerk_max: float, speed_max: float, t_min: float, t_max: float, quantum: float,
                          samples: int = 96, wind_accel: Sequence[float] = (0.0, 0.0), drag_rate: float = 0.0,
                          total_accel_max: float = math.inf) -> float:
    """Shortest ``T_m`` (a multiple of ``quantum``) for which the limits hold along the path.

    ``accel_max`` is the horizontal acceleration of the manoeuvre's own tilt budget (``g·tan(tilt_max)``
    bounded by the thrust margin), ``jerk_max`` the tilt-rate limit times ``g``. ``total_accel_max`` bounds
    the whole horizontal thrust acceleration along the path, manoeuvre plus wind share ``wind_accel`` (W5)
    plus own-motion drag ``drag_rate · v`` (B1–B2, docs/gnc.md §8): the paper's rule "an appropriate
    maneuver time is selected" (Fig. 3) applied to the wind — a manoeuvre that would clip at the tilt
    demand limit is stretched instead. If even ``t_max`` violates a limit (a start state far outside
    the envelope, or a wind that leaves no budget), ``t_max`` is returned.
    """
    def ok(t: float) -> bool:
        a, j, v, tot = _peaks(x0s, targets, t, samples, wind_accel, drag_rate)
        return a <= accel_max and j <= jerk_max and v <= speed_max and tot <= total_accel_max

    lo, hi = t_min, t_min
    while not ok(hi):
        lo = hi
        hi *= 2.0
        if hi >= t_max:
            hi = t_max
            if not ok(hi):
                return t_max
            break
    if hi == t_min:
        return math.ceil(t_min / quantum - 1e-9) * quantum
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
        if hi - lo < 0.25 * quantum:
            break
    return math.ceil(hi / quantum - 1e-9) * quantum
