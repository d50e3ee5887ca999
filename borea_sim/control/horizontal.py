"""Horizontal control law with variable gains (the law the paper does not report; docs/gnc.md).

Per paper axis (eq. 11) the controllable part of (16) is ``x → v → q → Ω`` with the link ``α(i)``:

    δ_x = x_r − x̂
    δ_v = (v_r − v̂) T
    δ_q = q_r − x̂_d/a − q̂,      q_r = a_r / a          (reference tilt from the reference acceleration)
    δ_Ω = (q̇_r − Ω̂) T,          q̇_r = j_r / a
    u   = q̈_r T² + k_x δ_x + k_v δ_v + k_q δ_q + k_Ω δ_Ω − x̂_q T²      (model units)

The *disturbance allocation*: the acceleration disturbance ``x_d`` enters the velocity row, not the
command row, so it cannot be cancelled by ``u`` directly. It is assigned to the tilt error instead —
the tilt reference is shifted by ``−x̂_d/a`` so that ``a q + x_d = a q_r`` in steady state — while the
angular disturbance ``x_q`` (matched) is subtracted from the command. The gains follow from the fixed
closed-loop eigenvalues at each step (``k_x = c_4/α``, ``k_v = c_3/α``, ``k_q = c_2``, ``k_Ω = c_1``,
:func:`borea_sim.maths.pole_placement.chain4_feedback`), so the tracking-error eigenvalues do not move with
the thrust. The tilt target is bounded by the configured tilt limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import hypot, py_max, py_min
from borea_sim.maths.pole_placement import _check_eigenvalues, s_polynomial
from borea_sim.signals import GuidanceState, NavEstimate

__all__ = ["HorizontalLaw", "horizontal_command"]


class HorizontalLaw:
    """Variable-gain horizontal state feedback for both paper axes.

    Tilt limit (docs/gnc.md §8, eq. W8): the law is written as a cascade, ``u = k_q (q_d − q̂) + …``
    with the *tilt demand* ``q_d = q_t + (k_x δ_x + k_v δ_v)/k_q``; algebraically the same law. Since
    ``|q| = sin ϑ`` (ϑ the total tilt), bounding the vector ``q_d`` to ``sin ϑ_max`` bounds the tilt the
    position loop can ask for, whatever the wind: beyond the envelope the vehicle holds the tilt limit
    and drifts instead of tilting further into a flip. ``max_tilt_error_rad`` also bounds the tilt
    error ``|q_d − q̂|`` (W9), i.e. the angular acceleration ``k_q |q_d − q̂| / T²`` one step can demand, to
    what the rotors deliver: a take-off into a strong wind steps ``q_d`` by the whole drag tilt at once.
    While a bound is active the reference's jerk/snap feed-forward is dropped (W10): it describes the
    reference tilt trajectory, not the clipped demand, and would carry the tilt past the demand limit.
    While no bound is active the command is computed by the original expression, term for term.
    """

    def __init__(self, eigenvalues: Sequence[float], max_tilt_rad: float,
                 limit_total_tilt: bool = True, max_tilt_error_rad: float | None = None) -> None:
        _check_eigenvalues(eigenvalues, 4, "horizontal control")
        self.c = tuple(float(v) for v in s_polynomial(eigenvalues))
        self.q_max = math.sin(max_tilt_rad)
        self.limit_total_tilt = limit_total_tilt
        self.dq_max = None if max_tilt_error_rad is None else math.sin(max_tilt_error_rad)
        #: True when the last command was bounded by the tilt limit (diagnostics)
        self.tilt_limited = False

    def gains(self, alpha: float) -> tuple[float, float, float, float]:
        """``(k_x, k_v, k_q, k_Ω)`` for ``α = a T²`` (same as ``chain4_feedback``, precomputed poly)."""
        c1, c2, c3, c4 = self.c
        return c4 / alpha, c3 / alpha, c2, c1

    def command(self, ref: GuidanceState, nav: NavEstimate, a: float, T: float) -> tuple[float, float]:
        """Tilt accelerations ``(q̈_x, q̈_y)`` in 1/s² for the thrust acceleration ``a``
        (:func:`horizontal_command`)."""
        c1, c2, c3, c4 = self.c
        rp, rv, ra = ref.position_m, ref.velocity_m_s, ref.acceleration_m_s2
        rj, rs = ref.jerk_m_s3, ref.snap_m_s4
        np_, nv, nd = nav.position_m, nav.velocity_m_s, nav.accel_disturbance_m_s2
        tq, tr, td = nav.tilt, nav.tilt_rate_1_s, nav.tilt_disturbance_1_s2
        ux, uy, limited = horizontal_command(
            c1, c2, c3, c4, self.q_max, self.limit_total_tilt,
            math.nan if self.dq_max is None else self.dq_max, a, T,
            rp[0], rp[1], rv[0], rv[1], ra[0], ra[1], rj[0], rj[1], rs[0], rs[1],
            np_[0], np_[1], nv[0], nv[1], nd[0], nd[1], tq[0], tq[1], tr[0], tr[1], td[0], td[1])
        self.tilt_limited = bool(limited)
        return ux, uy


@njit
def _axis_demand(sg: float, kx: float, kv: float, kq: float, q_max: float, a: float, T: float, x_r: float,
                 v_r: float, a_r: float, x_h: float, v_h: float, d_h: float) -> tuple[float, float]:
    """``(q_t, q_d)`` of one paper axis; inputs in L, ``sg`` the sign of eq. (11) for this axis."""
    q_t = py_max(-q_max, py_min(q_max, (sg * a_r - sg * d_h) / a))
    return q_t, q_t + (kx * (sg * x_r - sg * x_h) + kv * (sg * v_r - sg * v_h) * T) / kq


@njit
def _axis_law(sg: float, kx: float, kv: float, kq: float, kw: float, a: float, T: float, x_r: float,
              v_r: float, j_r: float, s_r: float, x_h: float, v_h: float, q_t: float, q: float, w: float,
              d: float) -> float:
    """Eq. (16) of one paper axis in model units, with the reference's snap and jerk as feed-forward;
    inputs in L, ``sg`` the sign of eq. (11) for this axis."""
    return (sg * s_r / a * T * T  # type: ignore[no-any-return]
            + kx * (sg * x_r - sg * x_h)
            + kv * (sg * v_r - sg * v_h) * T
            + kq * (q_t - q)
            + kw * (sg * j_r / a - w) * T
            - d * T * T)


@njit
def horizontal_command(c1: float, c2: float, c3: float, c4: float, q_max: float, limit_total_tilt: bool,
                       dq_max: float, a: float, T: float,
                       ref_x: float, ref_y: float, ref_vx: float, ref_vy: float, ref_ax: float, ref_ay: float,
                       ref_jx: float, ref_jy: float, ref_sx: float, ref_sy: float,
                       est_x: float, est_y: float, est_vx: float, est_vy: float, est_dx: float, est_dy: float,
                       tilt_x: float, tilt_y: float, rate_x: float, rate_y: float, dist_x: float,
                       dist_y: float) -> tuple[float, float, bool]:
    """The horizontal law of :class:`HorizontalLaw` on floats: ``(q̈_x, q̈_y, limited)``.

    ``c1..c4`` the closed-loop polynomial (gains ``k_x = c_4/α``, ``k_v = c_3/α``, ``k_q = c_2``,
    ``k_Ω = c_1``, ``α = a T²`` of (17)); reference and estimate in L (the paper axes are formed here by
    eq. (11): ``x = −r_y``, ``y = r_x``); tilt, tilt rate and tilt disturbance on the paper axes.
    ``dq_max`` NaN: no bound on the tilt error (W9).
    """
    alpha = a * T * T
    kx, kv, kq, kw = c4 / alpha, c3 / alpha, c2, c1
    # paper x = -r_y (L index 1, sign -1); paper y = r_x (L index 0, sign +1)
    sx, sy = -1.0, 1.0
    q_tx, q_dx = _axis_demand(sx, kx, kv, kq, q_max, a, T, ref_y, ref_vy, ref_ay, est_y, est_vy, est_dy)
    q_ty, q_dy = _axis_demand(sy, kx, kv, kq, q_max, a, T, ref_x, ref_vx, ref_ax, est_x, est_vx, est_dx)
    # bound on the tilt demand (vector: |q| = sin of the total tilt)
    scale = 1.0
    n = hypot(q_dx, q_dy)
    limited = limit_total_tilt and n > q_max
    if limited:
        scale = q_max / n
    dqx, dqy = scale * q_dx - tilt_x, scale * q_dy - tilt_y
    if not math.isnan(dq_max):
        ne = hypot(dqx, dqy)
        if ne > dq_max:
            dqx, dqy = dqx * dq_max / ne, dqy * dq_max / ne
            limited = True
    TT = T * T
    if limited:
        # the clipped demand is not the reference: its jerk/snap feed-forward would carry the
        # tilt past the demand limit (0.6 deg in a clipped manoeuvre, docs/gnc.md §8 "Demand
        # and safety limits"), so only the tilt-error and rate damping terms act (W10)
        ux = kq * dqx - kw * rate_x * T - dist_x * T * T
        uy = kq * dqy - kw * rate_y * T - dist_y * T * T
    else:
        ux = _axis_law(sx, kx, kv, kq, kw, a, T, ref_y, ref_vy, ref_jy, ref_sy, est_y, est_vy, q_tx, tilt_x,
                       rate_x, dist_x)
        uy = _axis_law(sy, kx, kv, kq, kw, a, T, ref_x, ref_vx, ref_jx, ref_sx, est_x, est_vx, q_ty, tilt_y,
                       rate_y, dist_y)
    return ux / TT, uy / TT, limited
