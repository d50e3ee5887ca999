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
:func:`borea_sim.pole_placement.chain4_feedback`), so the tracking-error eigenvalues do not move with
the thrust. The tilt target is bounded by the configured tilt limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from borea_sim.pole_placement import _check_eigenvalues, s_polynomial
from borea_sim.signals import GuidanceState, NavEstimate

__all__ = ["HorizontalLaw"]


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
        """Tilt accelerations ``(q̈_x, q̈_y)`` in 1/s² for the thrust acceleration ``a``."""
        kx, kv, kq, kw = self.gains(a * T * T)
        terms = []
        q_d = []
        for axis in (0, 1):
            # paper x = -r_y (L index 1, sign -1); paper y = r_x (L index 0, sign +1)
            li, sg = (1, -1.0) if axis == 0 else (0, 1.0)
            x_r = sg * ref.position_m[li]
            v_r = sg * ref.velocity_m_s[li]
            a_r = sg * ref.acceleration_m_s2[li]
            j_r = sg * ref.jerk_m_s3[li]
            s_r = sg * ref.snap_m_s4[li]
            x_h = sg * nav.position_m[li]
            v_h = sg * nav.velocity_m_s[li]
            d_h = sg * nav.accel_disturbance_m_s2[li]
            q_t = max(-self.q_max, min(self.q_max, (a_r - d_h) / a))
            terms.append((s_r, x_r - x_h, v_r - v_h, q_t, j_r))
            q_d.append(q_t + (kx * (x_r - x_h) + kv * (v_r - v_h) * T) / kq)
        # bound on the tilt demand (vector: |q| = sin of the total tilt)
        scale = 1.0
        n = math.hypot(q_d[0], q_d[1])
        limited = self.limit_total_tilt and n > self.q_max
        if limited:
            scale = self.q_max / n
        dq = (scale * q_d[0] - nav.tilt[0], scale * q_d[1] - nav.tilt[1])
        if self.dq_max is not None:
            ne = math.hypot(dq[0], dq[1])
            if ne > self.dq_max:
                dq = (dq[0] * self.dq_max / ne, dq[1] * self.dq_max / ne)
                limited = True
        self.tilt_limited = limited
        out = []
        for axis in (0, 1):
            s_r, ex, ev, q_t, j_r = terms[axis]
            rate = kw * (j_r / a - nav.tilt_rate_1_s[axis]) * T
            dist = nav.tilt_disturbance_1_s2[axis] * T * T
            if limited:
                # the clipped demand is not the reference: its jerk/snap feed-forward would carry the
                # tilt past the demand limit (0.6 deg in a clipped manoeuvre, docs/gnc.md §8 "Demand
                # and safety limits"), so only the tilt-error and rate damping terms act (W10)
                u = kq * dq[axis] - kw * nav.tilt_rate_1_s[axis] * T - dist
            else:
                u = (s_r / a * T * T
                     + kx * ex
                     + kv * ev * T
                     + kq * (q_t - nav.tilt[axis])
                     + rate
                     - dist)
            out.append(u / (T * T))
        return out[0], out[1]
