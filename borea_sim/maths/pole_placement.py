"""Gains from closed-loop eigenvalues, for every EMC loop of the paper.

All loops here are chains of discrete integrators ``x(i+1) = x(i) + ...`` (eqs. 15–16, 24–27), so the
characteristic polynomials are written in ``s = λ − 1`` and the gains follow in closed form from the
coefficients of ``Π_k (s − (λ_k − 1)) = s^n + c_1 s^{n-1} + … + c_n``. The derivations are in
``docs/gnc.md``; the tests rebuild every closed-loop matrix and compare its eigenvalues with the request.

Multi-rate position predictors (GNSS/ultrasound slower than the control rate) use the *lifted* error
dynamics over one measurement period, solved numerically from the closed-form single-rate guess.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from borea_sim.maths import embedded_model
from borea_sim.maths.embedded_model import attitude_model, horizontal_model, position_model, vertical_model

__all__ = [
    "AttitudePredictorGains",
    "PolePlacementError",
    "PredictorGains",
    "attitude_predictor_error_matrix",
    "attitude_predictor_gains",
    "chain2_closed_loop",
    "chain2_feedback",
    "chain4_closed_loop",
    "chain4_feedback",
    "lifted_predictor_gains",
    "lifted_predictor_matrix",
    "predictor_error_matrix",
    "predictor_gains",
    "s_polynomial",
    "velocity_aided_error_matrix",
    "velocity_aided_gains",
]


class PolePlacementError(ValueError):
    """The requested eigenvalues cannot be placed (unstable, not conjugate-closed, solver failure)."""


def _check_eigenvalues(eigenvalues: Sequence[complex], n: int, what: str) -> NDArray[np.complex128]:
    lam = np.asarray(eigenvalues, dtype=complex)
    if lam.shape != (n,):
        raise PolePlacementError(f"{what}: expected {n} eigenvalues, got {lam.size}")
    if not np.all(np.isfinite(lam)):
        raise PolePlacementError(f"{what}: eigenvalues must be finite")
    if np.any(np.abs(lam) >= 1.0):
        raise PolePlacementError(f"{what}: eigenvalues must lie inside the unit circle, got {list(lam)}")
    poly = np.poly(lam)
    if np.max(np.abs(poly.imag)) > 1e-12:
        raise PolePlacementError(f"{what}: complex eigenvalues must come in conjugate pairs")
    return lam


def s_polynomial(eigenvalues: Sequence[complex]) -> NDArray[np.float64]:
    """Coefficients ``[c_1, …, c_n]`` of ``Π (s − (λ_k − 1))`` (monic leading 1 dropped)."""
    lam = np.asarray(eigenvalues, dtype=complex)
    return np.real(np.poly(lam - 1.0))[1:]


# --------------------------------------------------------------------------- control laws
def chain2_feedback(eigenvalues: Sequence[complex]) -> tuple[float, float]:
    """Gains ``(k_z, k_v)`` of the vertical law (27) (also the spin law).

    Tracking error of the embedded model (15) under ``u = ū + k_z δz + k_v δv``:
    ``δ(i+1) = [[1, 1], [-k_z, 1 - k_v]] δ(i)`` whose polynomial is ``s² + k_v s + k_z``.
    """
    _check_eigenvalues(eigenvalues, 2, "chain2_feedback")
    c1, c2 = s_polynomial(eigenvalues)
    return float(c2), float(c1)


def chain2_closed_loop(k_z: float, k_v: float) -> NDArray[np.float64]:
    """Closed-loop tracking-error matrix of (15) with (27): ``A − B k`` on the controllable ``[z, v]``."""
    m = vertical_model()
    return m.A[:2, :2] - m.B[:2] @ np.array([[k_z, k_v]])


def chain4_feedback(eigenvalues: Sequence[complex], alpha: float) -> tuple[float, float, float, float]:
    """Variable horizontal gains ``(k_x, k_v, k_q, k_Ω)`` for ``α(i) = a(i)T²`` (eqs. 16–17).

    The controllable part of (16) is the chain ``x → v → q → Ω`` with the only non-unit link ``α``.
    With ``u = ū + k·δ`` the error polynomial is
    ``s⁴ + k_Ω s³ + k_q s² + α k_v s + α k_x``, hence ``k_Ω = c_1``, ``k_q = c_2``, ``k_v = c_3/α``,
    ``k_x = c_4/α``: the eigenvalues stay where requested whatever the thrust.
    """
    if not alpha > 0.0:
        raise PolePlacementError(f"chain4_feedback: alpha must be > 0, got {alpha!r}")
    _check_eigenvalues(eigenvalues, 4, "chain4_feedback")
    c1, c2, c3, c4 = s_polynomial(eigenvalues)
    return float(c4 / alpha), float(c3 / alpha), float(c2), float(c1)


def chain4_closed_loop(gains: Sequence[float], alpha: float) -> NDArray[np.float64]:
    """Closed-loop tracking-error matrix of the controllable part of (16)."""
    m = horizontal_model(alpha)
    return m.A[:4, :4] - m.B[:4] @ np.array([list(gains)], dtype=float)


# --------------------------------------------------------------------------- state predictors
@dataclass(frozen=True, slots=True)
class PredictorGains:
    """Noise-estimator gains of the position predictors (24) and (26); ``lz, kv, kd``: the velocity-aided
    correction of a step with a GNSS velocity (:func:`velocity_aided_gains`, docs/gnc.md §3.9; 0: none)."""

    beta: float
    l0: float
    m0: float
    m1: float
    lz: float = 0.0
    kv: float = 0.0
    kd: float = 0.0


@dataclass(frozen=True, slots=True)
class AttitudePredictorGains:
    """Noise-estimator gains of the attitude predictor (25)."""

    l0: float
    m0: float
    m1: float


def predictor_error_matrix(g: PredictorGains) -> NDArray[np.float64]:
    """Error dynamics of (24)/(26), state ``[ε_z, ε_v, ε_d, p]``, corrected every step.

    ``p(i+1) = (1-β)p + e``, ``v̂ += l0 e + m0 p``, ``d̂ += m1 p`` with ``e = ε_z`` (eq. 23): the embedded
    model :func:`~borea_sim.maths.embedded_model.position_model` ``(A, C)`` closed by the noise estimator,
    ``[[A − L C, −M], [C, 1 − β]]`` with ``L = (0, l0, 0)``, ``M = (0, m0, m1)``.
    """
    m = position_model()
    L = np.array([[0.0], [g.l0], [0.0]])
    M = np.array([[0.0], [g.m0], [g.m1]])
    return np.block([[m.A - L @ m.C, -M], [m.C, np.array([[1.0 - g.beta]])]])


def predictor_gains(eigenvalues: Sequence[complex]) -> PredictorGains:
    """Closed-form gains of (24)/(26) corrected every control step.

    The error polynomial of :func:`predictor_error_matrix` is
    ``s⁴ + β s³ + l0 s² + (l0 β + m0) s + m1``.
    """
    _check_eigenvalues(eigenvalues, 4, "predictor_gains")
    c1, c2, c3, c4 = s_polynomial(eigenvalues)
    return PredictorGains(beta=float(c1), l0=float(c2), m0=float(c3 - c2 * c1), m1=float(c4))


#: Between measurements: the embedded model open loop, the filter state ``p`` frozen.
_OPEN_LOOP_4 = np.block([[position_model().A, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])


def lifted_predictor_matrix(g: PredictorGains, n_steps: int) -> NDArray[np.float64]:
    """Error transition over one measurement period of ``n_steps`` control steps.

    The noise estimator acts once, at the step of the measurement, and the embedded model runs
    open loop (``p`` frozen) for the other ``n_steps − 1`` steps.
    """
    if n_steps < 1:
        raise PolePlacementError(f"n_steps must be >= 1, got {n_steps}")
    return np.linalg.matrix_power(_OPEN_LOOP_4, n_steps - 1) @ predictor_error_matrix(g)


def lifted_predictor_gains(eigenvalues: Sequence[complex], n_steps: int) -> PredictorGains:
    """Gains of (24)/(26) whose *lifted* (measurement-rate) error eigenvalues are ``eigenvalues``.

    For ``n_steps == 1`` this is :func:`predictor_gains`. Otherwise the characteristic polynomial of
    :func:`lifted_predictor_matrix` is matched by least squares from a time-scaled closed-form guess;
    the result is checked and :class:`PolePlacementError` is raised if the eigenvalues are missed.
    """
    lam = _check_eigenvalues(eigenvalues, 4, "lifted_predictor_gains")
    if n_steps == 1:
        return predictor_gains(eigenvalues)
    if n_steps < 1:
        raise PolePlacementError(f"n_steps must be >= 1, got {n_steps}")
    return _lifted_gains(tuple(complex(x) for x in lam), int(n_steps))


@lru_cache(maxsize=32)
def _lifted_gains(lam_t: tuple[complex, ...], n_steps: int) -> PredictorGains:
    """:func:`lifted_predictor_gains` after the checks; cached in memory (a pure function of its
    arguments, and a least-squares solve that every user of the same design — navigation, its covariance
    — repeats) and on disk (:mod:`borea_sim._compiled.disk_cache`: the solve and scipy.optimize's import are
    most of a ``borea sim`` process's set-up). A stored value is used only if it places the eigenvalues."""
    from borea_sim._compiled.disk_cache import memo

    lam = np.asarray(lam_t)

    def places(x: list[float]) -> bool:
        got = np.sort_complex(np.linalg.eigvals(lifted_predictor_matrix(PredictorGains(*x), n_steps)))
        return bool(np.max(np.abs(got - np.sort_complex(lam))) <= 1e-6)

    x = memo("lifted_gains", (lam_t, n_steps), lambda: _solve_lifted_gains(lam, n_steps),
             sources=(__file__, embedded_model.__file__),
             check=lambda v: len(v) == 4 and all(type(c) is float for c in v) and places(v))
    gains = PredictorGains(*x)
    if not places(x):
        raise PolePlacementError(
            f"lifted_predictor_gains: could not place {list(lam)} with {n_steps} steps "
            f"(got {list(np.sort_complex(np.linalg.eigvals(lifted_predictor_matrix(gains, n_steps))))})")
    return gains


def _solve_lifted_gains(lam: NDArray[np.complex128], n_steps: int) -> list[float]:
    """The least-squares solve of :func:`lifted_predictor_gains` (``[beta, l0, m0, m1]``)."""
    target = np.real(np.poly(lam))
    # guess: the single-rate design of the eigenvalues λ^(1/N), velocity/disturbance gains scaled by N.
    guess = predictor_gains(np.array([complex(x) ** (1.0 / n_steps) for x in lam]))
    N = n_steps
    x0 = np.array([guess.beta * N, guess.l0 * N, guess.m0 * N**2, guess.m1 * N**3])

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        g = PredictorGains(*x)
        return np.real(np.poly(lifted_predictor_matrix(g, n_steps)))[1:] - target[1:]

    best = None
    for start in (x0, x0 / n_steps, x0 * 0.5):
        from scipy.optimize import least_squares  # lazy: scipy.optimize is slow to import

        sol = least_squares(residual, start, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None
    return [float(v) for v in best.x]


def velocity_aided_error_matrix(lz: float, kv: float, kd: float, n_steps: int) -> NDArray[np.float64]:
    """Error transition ``[ε_z, ε_v, ε_d]`` over one measurement period of the velocity-aided predictor
    (docs/gnc.md §3.9, D1): at the measurement step ``ẑ += lz e``, ``v̂ += kv e_v``, ``d̂ += kd e_v``
    (``e = ε_z`` (23), ``e_v = ε_v`` the velocity model error), then ``n_steps − 1`` open-loop steps."""
    if n_steps < 1:
        raise PolePlacementError(f"n_steps must be >= 1, got {n_steps}")
    A = position_model().A
    S = A - np.array([[lz, 0.0, 0.0], [0.0, kv, 0.0], [0.0, kd, 0.0]])
    return np.linalg.matrix_power(A, n_steps - 1) @ S


def velocity_aided_gains(velocity_eigenvalues: Sequence[complex], position_eigenvalue: float,
                         n_steps: int) -> tuple[float, float, float]:
    """Gains ``(lz, kv, kd)`` of the velocity-aided predictor whose lifted error eigenvalues are
    ``velocity_eigenvalues`` (the ``[v, d]`` chain, observed through the velocity) and
    ``position_eigenvalue`` (the position, corrected by its own error only).

    The lifted matrix (:func:`velocity_aided_error_matrix`) is block-triangular: ``ε_z`` does not feed
    ``[ε_v, ε_d]``, whose lifted matrix ``[[1 − kv − (N−1) kd, N], [−kd, 1]]`` has trace
    ``2 − kv − (N−1) kd`` and determinant ``1 − kv + kd`` (D2); with ``λ_1 + λ_2`` and ``λ_1 λ_2``:
    ``kd = (1 − λ_1)(1 − λ_2)/N``, ``kv = 1 − λ_1 λ_2 + kd``, and ``lz = 1 − λ_z`` (D3).
    """
    lam = _check_eigenvalues(velocity_eigenvalues, 2, "velocity_aided_gains")
    _check_eigenvalues([position_eigenvalue], 1, "velocity_aided_gains (position)")
    if n_steps < 1:
        raise PolePlacementError(f"n_steps must be >= 1, got {n_steps}")
    l1, l2 = lam
    kd = float(np.real((1.0 - l1) * (1.0 - l2))) / n_steps
    kv = 1.0 - float(np.real(l1 * l2)) + kd
    return 1.0 - float(position_eigenvalue), kv, kd


def attitude_predictor_error_matrix(g: AttitudePredictorGains) -> NDArray[np.float64]:
    """Error dynamics of (25), state ``[ε_q, ε_Ω, ε_d]``, angle and rate measured every step: the
    embedded model :func:`~borea_sim.maths.embedded_model.attitude_model` closed by ``A − L C`` with
    ``L = [[0, 0], [m0, l0], [m1, 0]]`` (angle error, rate error)."""
    m = attitude_model()
    L = np.array([[0.0, 0.0], [g.m0, g.l0], [g.m1, 0.0]])
    return m.A - L @ m.C


def attitude_predictor_gains(eigenvalues: Sequence[complex]) -> AttitudePredictorGains:
    """Closed-form gains of (25): the error polynomial is ``s³ + l0 s² + m0 s + m1``."""
    _check_eigenvalues(eigenvalues, 3, "attitude_predictor_gains")
    c1, c2, c3 = s_polynomial(eigenvalues)
    return AttitudePredictorGains(l0=float(c1), m0=float(c2), m1=float(c3))
