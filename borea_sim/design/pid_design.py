"""Gains of the cascaded-PID baseline by pole placement on EMC's own design model (docs/gnc.md §7).

The rule: *the PID's linear closed loop has exactly EMC's control eigenvalues, plus one eigenvalue per
integrator at the bandwidth with which EMC's navigation learns the same disturbance, plus the D-term's.*

Design model — the one EMC is designed on, the chains of (15)/(16) at the control period ``T``, in
physical units and linearised about hover (``a = g``, small angles, so the tilt ``q`` of (10) is the
roll/pitch angle and the tilt rate ``Ω`` of (14) the body rate):

    horizontal, per axis:  x⁺ = x + T v,  v⁺ = v + T g q,  q⁺ = q + T Ω,  Ω⁺ = Ω + T ω̇
    vertical:              z⁺ = z + T v,  v⁺ = v + T a_z
    yaw:                   ψ⁺ = ψ + T r,  r⁺ = r + T ṙ

The PID of :mod:`borea_sim.control.pid`, with every reference zero (error dynamics):

    v_sp = K_x (−x)                     position P
    e_v  = v_sp − v,  a = K_v e_v + I_v,  I_v⁺ = I_v + K_iv T e_v         velocity PI
    ω_sp = K_q (a/g − q)                attitude P (small-angle quaternion error)
    e_ω  = ω_sp − Ω,  ω̇ = K_ω e_ω + I_ω − K_dω (Ω − Ω⁻)/T,  I_ω⁺ = I_ω + K_iω T e_ω   rate PID
                                        (derivative on the measurement; Ω⁻ the previous rate)

Each loop's characteristic polynomial has as many coefficients as the loop has gains, so the gains
that give a requested eigenvalue set are found by solving ``charpoly(A_cl(K)) = Π(λ − λ_k)``
(:func:`place`: least squares on the s-plane polynomial, verified on the eigenvalues to 1e-9).
Without integrators and D the solution is the closed form ``K_n = c_n / c_{n−1}`` of the
s-polynomial: the cascade is then exactly EMC's state feedback (``k_Ω = K_ω T``, ``k_q = K_q K_ω T²``,
``α k_v = K_v K_q K_ω T³``, ``α k_x = K_x K_v K_q K_ω T⁴``).

Why the integrators are slow: a cascaded PI has no more gains than its loop has eigenvalues, but not
every eigenvalue set is reachable. Vertically (continuous form) the gains solve
``K_v = c_1, K_v K_z + K_i = c_2, K_i K_z = c_3``, real only when ``c_2² ≥ 4 c_1 c_3``: with EMC's
poles at 1.5 and 2.5 rad/s the integrator pole must lie below ~0.48 rad/s (or above ~30 rad/s).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from borea_sim.maths.arrays import Mat

__all__ = [
    "AxisGains",
    "HorizontalGains",
    "PlacementError",
    "horizontal_closed_loop",
    "place",
    "place_horizontal",
    "place_vertical",
    "place_yaw",
    "vertical_closed_loop",
    "yaw_closed_loop",
]


class PlacementError(ValueError):
    """No gain set reproduces the requested eigenvalues (one line)."""


@dataclass(frozen=True)
class AxisGains:
    """A two-level cascade ``P (outer) → PID (inner)``: vertical (z → v_z) or yaw (ψ → r).

    ``k_p_outer`` 1/s; ``k_p`` 1/s, ``k_i`` 1/s², ``k_d`` dimensionless (per ``(Ω − Ω⁻)/T``).
    """

    k_p_outer: float
    k_p: float
    k_i: float
    k_d: float = 0.0


@dataclass(frozen=True)
class HorizontalGains:
    """Position P, velocity PI, attitude P, rate PID of one horizontal axis (physical units)."""

    k_x: float      #: position P, 1/s
    k_v: float      #: velocity P, 1/s
    k_iv: float     #: velocity I, 1/s²
    k_q: float      #: attitude P, 1/s
    k_w: float      #: rate P, 1/s
    k_iw: float     #: rate I, 1/s²
    k_dw: float     #: rate D on the measurement, dimensionless


def horizontal_closed_loop(k: HorizontalGains, T: float, g: float) -> Mat:
    """Closed-loop matrix of one horizontal axis on the design model; state
    ``[x, v, q, Ω, I_v, I_ω, Ω⁻]`` (``Ω⁻`` only when ``k_dw != 0``)."""
    with_d = k.k_dw != 0.0
    n = 7 if with_d else 6
    # rows are the linear maps state → (a, ω̇) of the controller, then the update of each state
    x, v, q, w, iv, iw = range(6)
    e_v = np.zeros(n)
    e_v[x], e_v[v] = -k.k_x, -1.0
    a = k.k_v * e_v
    a[iv] += 1.0
    w_sp = k.k_q * a / g
    w_sp[q] -= k.k_q
    e_w = w_sp.copy()
    e_w[w] -= 1.0
    wdot = k.k_w * e_w
    wdot[iw] += 1.0
    if with_d:
        wdot[w] -= k.k_dw / T
        wdot[6] += k.k_dw / T
    A = np.zeros((n, n))
    A[x, x], A[x, v] = 1.0, T
    A[v, v], A[v, q] = 1.0, T * g
    A[q, q], A[q, w] = 1.0, T
    A[w] = T * wdot
    A[w, w] += 1.0
    A[iv] = k.k_iv * T * e_v
    A[iv, iv] += 1.0
    A[iw] = k.k_iw * T * e_w
    A[iw, iw] += 1.0
    if with_d:
        A[6, w] = 1.0
    return A


def _two_level_closed_loop(k: AxisGains, T: float) -> Mat:
    """State ``[p, v, I, v⁻]`` of ``p⁺ = p + T v, v⁺ = v + T u``, ``u = k_p e + I − k_d (v − v⁻)/T``,
    ``e = −k_p_outer p − v``, ``I⁺ = I + k_i T e`` (``v⁻`` only when ``k_d != 0``)."""
    with_d = k.k_d != 0.0
    n = 4 if with_d else 3
    e = np.zeros(n)
    e[0], e[1] = -k.k_p_outer, -1.0
    u = k.k_p * e
    u[2] += 1.0
    if with_d:
        u[1] -= k.k_d / T
        u[3] += k.k_d / T
    A = np.zeros((n, n))
    A[0, 0], A[0, 1] = 1.0, T
    A[1] = T * u
    A[1, 1] += 1.0
    A[2] = k.k_i * T * e
    A[2, 2] += 1.0
    if with_d:
        A[3, 1] = 1.0
    return A


def vertical_closed_loop(k: AxisGains, T: float) -> Mat:
    """Closed-loop matrix of the vertical cascade ``z → v_z`` (state ``[z, v, I_v]``)."""
    return _two_level_closed_loop(k, T)


def yaw_closed_loop(k: AxisGains, T: float) -> Mat:
    """Closed-loop matrix of the yaw cascade ``ψ → r`` (state ``[ψ, r, I_r, r⁻]``)."""
    return _two_level_closed_loop(k, T)


def place(build: Callable[[NDArray[np.float64]], Mat], x0: Sequence[float],
          eigenvalues: Sequence[complex], T: float, what: str) -> NDArray[np.float64]:
    """Gains ``x`` with ``eig(build(x)) = eigenvalues``, starting from ``x0``.

    Matched on the s-plane polynomial of ``(A − I)/T`` (roots ≈ ``−w``, well conditioned; the z-plane
    polynomial's roots all crowd near 1, where a 1e-10 coefficient error moves them by 1e-3), with
    relative residuals, and verified on the eigenvalues themselves.

    Raises
    ------
    PlacementError
        The eigenvalues are not matched to 1e-9.
    """
    want = np.asarray(eigenvalues, dtype=complex)
    n = len(want)
    target = np.real(np.poly((want - 1.0) / T))[1:]
    scale = np.maximum(np.abs(target), 1e-12)

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return (np.real(np.poly((build(x) - np.eye(n)) / T))[1:] - target) / scale

    from scipy.optimize import least_squares  # lazy: scipy.optimize is slow to import

    sol = least_squares(residual, np.asarray(x0, dtype=float), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    got = np.sort_complex(np.linalg.eigvals(build(sol.x)))
    err = float(np.max(np.abs(got - np.sort_complex(want))))
    if err > 1e-9:
        raise PlacementError(f"{what}: no cascade gains give eigenvalues {[float(np.real(v)) for v in want]} "
                             f"(closest {err:.1e} away)")
    return sol.x


def _s_coeffs(eigenvalues: Sequence[complex], T: float) -> list[float]:
    """Continuous-equivalent s-polynomial coefficients ``c_n / T^n`` of ``Π(λ − λ_k)`` in ``(λ−1)/T``."""
    c = np.real(np.poly(np.asarray(eigenvalues, dtype=complex) - 1.0))
    return [float(c[i]) / T ** i for i in range(len(c))]


def _cascade_guess(eigenvalues: Sequence[complex], T: float) -> list[float]:
    """``K_n = c_n / c_{n−1}``: the integrator-free cascade with exactly these eigenvalues."""
    c = _s_coeffs(eigenvalues, T)
    return [c[i] / c[i - 1] for i in range(len(c) - 1, 0, -1)]   # outermost first


def _memo(name: str, args: tuple[object, ...], compute: Callable[[], list[float]]) -> tuple[float, ...]:
    """``compute()`` through the disk cache (:mod:`borea_sim._compiled.disk_cache`; a PID controller's three
    least-squares placements cost ~0.2 s, per campaign run before): exact floats, recomputed if absent."""
    from borea_sim._compiled.disk_cache import memo

    return tuple(memo(name, args, compute, sources=(__file__,),
                      check=lambda v: all(type(c) is float for c in v)))


def place_horizontal(control_eigs: Sequence[float], integrator_eigs: tuple[float, float],
                     d_eig: float | None, T: float, g: float) -> HorizontalGains:
    """Horizontal gains: EMC's 4 horizontal eigenvalues + velocity and rate integrator eigenvalues
    (+ the D-state's eigenvalue ``d_eig``, or no D term when ``None``). Memoised (in memory and on disk)."""
    return _place_horizontal(tuple(control_eigs), tuple(integrator_eigs), d_eig, T, g)


@lru_cache(maxsize=32)
def _place_horizontal(control_eigs: tuple[float, ...], integrator_eigs: tuple[float, ...],
                      d_eig: float | None, T: float, g: float) -> HorizontalGains:
    args = (control_eigs, integrator_eigs, d_eig, T, g)
    return HorizontalGains(*_memo("pid_horizontal", args, lambda: _solve_horizontal(*args)))


def _solve_horizontal(control_eigs: Sequence[float], integrator_eigs: tuple[float, ...],
                      d_eig: float | None, T: float, g: float) -> list[float]:
    k_x, k_v, k_q, k_w = _cascade_guess(control_eigs, T)
    eigs = [*control_eigs, *integrator_eigs] + ([] if d_eig is None else [d_eig])

    def build(x: NDArray[np.float64]) -> Mat:
        return horizontal_closed_loop(HorizontalGains(*x[:6], x[6] if d_eig is not None else 0.0), T, g)

    w_iv, w_iw = ((1.0 - e) / T for e in integrator_eigs)
    x0 = [k_x, k_v, k_v * w_iv, k_q, k_w, k_w * w_iw] + ([] if d_eig is None else [0.05])
    x = place(build, x0, eigs, T, "horizontal PID")
    return [*(float(v) for v in x[:6]), float(x[6]) if d_eig is not None else 0.0]


def _place_two_level(control_eigs: Sequence[float], integrator_eig: float, d_eig: float | None,
                     T: float, what: str) -> AxisGains:
    return _place_two_level_memo(tuple(control_eigs), integrator_eig, d_eig, T, what)


@lru_cache(maxsize=32)
def _place_two_level_memo(control_eigs: tuple[float, ...], integrator_eig: float, d_eig: float | None,
                          T: float, what: str) -> AxisGains:
    args = (control_eigs, integrator_eig, d_eig, T, what)
    return AxisGains(*_memo("pid_two_level", args, lambda: _solve_two_level(*args)))


def _solve_two_level(control_eigs: Sequence[float], integrator_eig: float, d_eig: float | None,
                     T: float, what: str) -> list[float]:
    k_o, k_p = _cascade_guess(control_eigs, T)
    eigs = [*control_eigs, integrator_eig] + ([] if d_eig is None else [d_eig])

    def build(x: NDArray[np.float64]) -> Mat:
        return _two_level_closed_loop(AxisGains(*x[:3], x[3] if d_eig is not None else 0.0), T)

    x0 = [k_o, k_p, k_p * (1.0 - integrator_eig) / T] + ([] if d_eig is None else [0.05])
    x = place(build, x0, eigs, T, what)
    return [*(float(v) for v in x[:3]), float(x[3]) if d_eig is not None else 0.0]


def place_vertical(control_eigs: Sequence[float], integrator_eig: float, T: float) -> AxisGains:
    """Vertical gains: EMC's 2 vertical eigenvalues + the velocity integrator's (no D: PX4's
    vertical velocity D acts on a noisy acceleration estimate and is off by default here too)."""
    return _place_two_level(control_eigs, integrator_eig, None, T, "vertical PID")


def place_yaw(control_eigs: Sequence[float], integrator_eig: float, d_eig: float | None,
              T: float) -> AxisGains:
    """Yaw gains: EMC's 2 spin eigenvalues + the yaw-rate integrator's (+ the D-state's)."""
    return _place_two_level(control_eigs, integrator_eig, d_eig, T, "yaw PID")
