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

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import hypot, py_max, py_min
from borea_sim.control.base import ESTIMATE, REFERENCE, pack_estimate, pack_reference
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import local_to_paper_xy
from borea_sim.maths.pole_placement import _check_eigenvalues, s_polynomial
from borea_sim.signals import GuidanceState, NavEstimate

__all__ = ["H", "HorizontalLaw", "horizontal_command"]

#: The horizontal law's constants (:attr:`HorizontalLaw.constants`): the closed-loop polynomial
#: ``c_1 … c_4``, ``sin`` of the tilt limit, whether the total tilt is bounded (1/0), ``sin`` of the
#: tilt-error bound (NaN: none, W9), gravity and the collective cap ``a_c`` of (A3) for the thrust-headroom
#: tilt limit (W11; ``inf``: none).
H = Layout("HorizontalLawConstants", c=4, q_max=1, limit_total_tilt=1, dq_max=1, g=1, a_cap=1)

#: One paper axis (eq. 11) as the axis law reads it: the reference (position, velocity, acceleration,
#: jerk, snap) and the estimate (position, velocity, acceleration disturbance, tilt, tilt rate, tilt
#: disturbance).
Axis = tuple[float, float, float, float, float]
AxisEstimate = tuple[float, float, float, float, float, float]
Gains = tuple[float, float, float, float]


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

    Thrust headroom (W11): the configured limit is (A4) for the *model's* thrust. When the vertical
    disturbance estimate ``x̂_dz`` shows the rotors deliver less (heavy airframe, sagging battery), the
    collective cap ``a_c`` of (A3) balances the weight only up to ``cos ϑ = (g − x̂_dz)/a_c``; the tilt
    demand is bounded by that too, so the horizontal demand gives way before the vertical (inactive
    while ``x̂_dz > a_c cos ϑ_max − g``, i.e. always in the nominal envelope).
    """

    def __init__(self, eigenvalues: Sequence[float], max_tilt_rad: float,
                 limit_total_tilt: bool = True, max_tilt_error_rad: float | None = None,
                 gravity_m_s2: float = 9.80665, collective_cap_m_s2: float = math.inf) -> None:
        _check_eigenvalues(eigenvalues, 4, "horizontal control")
        self.c = tuple(float(v) for v in s_polynomial(eigenvalues))
        self.q_max = math.sin(max_tilt_rad)
        self.limit_total_tilt = limit_total_tilt
        self.dq_max = None if max_tilt_error_rad is None else math.sin(max_tilt_error_rad)
        self.g = gravity_m_s2
        self.a_cap = collective_cap_m_s2   #: a_c of (A3) for W11 (inf: no thrust-headroom bound)
        #: True when the last command was bounded by the tilt limit (diagnostics)
        self.tilt_limited = False
        #: the constants of :func:`horizontal_command` (:data:`H`), fixed at construction
        self.constants = np.zeros(H.size)
        self.constants[:] = (*self.c, self.q_max, 1.0 if limit_total_tilt else 0.0,
                             math.nan if self.dq_max is None else self.dq_max, gravity_m_s2,
                             collective_cap_m_s2)
        self._ref = np.zeros(REFERENCE.size)
        self._est = np.zeros(ESTIMATE.size)

    def gains(self, alpha: float) -> tuple[float, float, float, float]:
        """``(k_x, k_v, k_q, k_Ω)`` for ``α = a T²`` (same as ``chain4_feedback``, precomputed poly)."""
        c1, c2, c3, c4 = self.c
        return c4 / alpha, c3 / alpha, c2, c1

    def command(self, ref: GuidanceState, nav: NavEstimate, a: float, T: float) -> tuple[float, float]:
        """Tilt accelerations ``(q̈_x, q̈_y)`` in 1/s² for the thrust acceleration ``a``
        (:func:`horizontal_command`)."""
        ux, uy, limited = horizontal_command(self.constants, a, T, pack_reference(ref, self._ref),
                                             pack_estimate(nav, self._est))
        self.tilt_limited = bool(limited)
        return ux, uy


@njit
def _axis_demand(k: Gains, q_max: float, a: float, T: float, r: Axis, e: AxisEstimate) -> tuple[float, float]:
    """``(q_t, q_d)`` of one paper axis: the reference tilt ``q_t = (a_r − x̂_d)/a`` within the tilt
    limit and the tilt demand ``q_d = q_t + (k_x δ_x + k_v δ_v)/k_q``."""
    kx, kv, kq, _ = k
    x_r, v_r, a_r, _, _ = r
    x_h, v_h, d_h, _, _, _ = e
    q_t = py_max(-q_max, py_min(q_max, (a_r - d_h) / a))
    return q_t, q_t + (kx * (x_r - x_h) + kv * (v_r - v_h) * T) / kq


@njit
def _axis_law(k: Gains, a: float, T: float, r: Axis, e: AxisEstimate, q_t: float) -> float:
    """Eq. (16) of one paper axis in model units, with the reference's snap and jerk as feed-forward:
    ``u = q̈_r T² + k_x δ_x + k_v δ_v + k_q δ_q + k_Ω δ_Ω − x̂_q T²``."""
    kx, kv, kq, kw = k
    x_r, v_r, _, j_r, s_r = r
    x_h, v_h, _, q, w, d = e
    return (s_r / a * T * T  # type: ignore[no-any-return]
            + kx * (x_r - x_h)
            + kv * (v_r - v_h) * T
            + kq * (q_t - q)
            + kw * (j_r / a - w) * T
            - d * T * T)


@njit
def horizontal_command(h: Vec, a: float, T: float, ref: Vec, est: Vec) -> tuple[float, float, bool]:
    """The horizontal law of :class:`HorizontalLaw`: ``(q̈_x, q̈_y, limited)``.

    ``h`` the constants (:data:`H`: the closed-loop polynomial, gains ``k_x = c_4/α``, ``k_v = c_3/α``,
    ``k_q = c_2``, ``k_Ω = c_1``, ``α = a T²`` of (17); ``dq_max`` NaN: no bound on the tilt error, W9);
    ``ref`` (:data:`~borea_sim.control.base.REFERENCE`) and ``est``
    (:data:`~borea_sim.control.base.ESTIMATE`) in L, whose paper axes are formed here by eq. (11)
    (:func:`~borea_sim.maths.frames.local_to_paper_xy`); tilt, tilt rate and tilt disturbance are on the
    paper axes already.
    """
    R, E = REFERENCE, ESTIMATE
    alpha = a * T * T
    k = (h[H.c + 3] / alpha, h[H.c + 2] / alpha, h[H.c + 1], h[H.c])   # (k_x, k_v, k_q, k_Ω)
    _, _, kq, kw = k
    q_max, dq_max = h[H.q_max], h[H.dq_max]
    # W11: the tilt at which the collective cap still balances the weight and the vertical disturbance
    c_w = (h[H.g] - est[E.accel_disturbance + 2]) / h[H.a_cap]
    if c_w > 0.0 and math.isfinite(c_w):
        q_max = py_min(q_max, math.sqrt(py_max(0.0, 1.0 - c_w * c_w)))
    # eq. (11): the paper axes of the reference and the estimate
    xr, yr = local_to_paper_xy(ref[R.position], ref[R.position + 1])
    xv, yv = local_to_paper_xy(ref[R.velocity], ref[R.velocity + 1])
    xa, ya = local_to_paper_xy(ref[R.acceleration], ref[R.acceleration + 1])
    xj, yj = local_to_paper_xy(ref[R.jerk_xy], ref[R.jerk_xy + 1])
    xs, ys = local_to_paper_xy(ref[R.snap_xy], ref[R.snap_xy + 1])
    xh, yh = local_to_paper_xy(est[E.position], est[E.position + 1])
    xvh, yvh = local_to_paper_xy(est[E.velocity], est[E.velocity + 1])
    xdh, ydh = local_to_paper_xy(est[E.accel_disturbance], est[E.accel_disturbance + 1])
    tilt_x, tilt_y = est[E.tilt], est[E.tilt + 1]
    rate_x, rate_y = est[E.tilt_rate], est[E.tilt_rate + 1]
    dist_x, dist_y = est[E.tilt_disturbance], est[E.tilt_disturbance + 1]
    r_x, e_x = (xr, xv, xa, xj, xs), (xh, xvh, xdh, tilt_x, rate_x, dist_x)
    r_y, e_y = (yr, yv, ya, yj, ys), (yh, yvh, ydh, tilt_y, rate_y, dist_y)
    q_tx, q_dx = _axis_demand(k, q_max, a, T, r_x, e_x)
    q_ty, q_dy = _axis_demand(k, q_max, a, T, r_y, e_y)
    # bound on the tilt demand (vector: |q| = sin of the total tilt)
    scale = 1.0
    n = hypot(q_dx, q_dy)
    limited = h[H.limit_total_tilt] != 0.0 and n > q_max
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
        ux = _axis_law(k, a, T, r_x, e_x, q_tx)
        uy = _axis_law(k, a, T, r_y, e_y, q_ty)
    return ux / TT, uy / TT, limited
