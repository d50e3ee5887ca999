"""Vertical guidance: minimum-time altitude profile under acceleration and velocity limits (Fig. 2).

The time-optimal transfer of a double integrator from ``(z0, v0)`` to rest at ``z_f`` with
``|z̈| ≤ a_max`` and ``|ż| ≤ v_max`` is bang–(coast)–bang (Yanushevsky 2011): accelerate toward the
target, cruise at ``v_max`` if reached, brake at ``a_max`` to stop exactly on the target. The profile is
planned once per manoeuvre as a list of constant-acceleration segments and evaluated in closed form.

Evaluation is a numba kernel (:func:`profile_at`) on the profile packed once
(:attr:`MinimumTimeProfile.packed`: the segments with the state at the start of each).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim.layout import Layout
from borea_sim.maths.arrays import Vec

__all__ = ["MinimumTimeProfile", "Segment", "plan_minimum_time", "profile_at"]


#: :attr:`MinimumTimeProfile.packed`: start time, end time (``t0 + duration``), start state, target, then
#: per segment ``(duration, accel, z at its start, ż at its start)``.
#: :attr:`MinimumTimeProfile.packed`: this header, then per segment :data:`SEGMENT`
V = Layout("PackedProfile", t0=1, end=1, z0=1, v0=1, target=1)
#: one segment of a packed profile: duration, acceleration, start height and speed
SEGMENT = Layout("ProfileSegment", duration=1, accel=1, z=1, v=1)


@dataclass(frozen=True, slots=True)
class Segment:
    """Constant acceleration ``accel`` for ``duration`` seconds."""

    duration: float
    accel: float


@dataclass(frozen=True)
class MinimumTimeProfile:
    """A planned bang–coast–bang profile starting at ``t0`` from ``(z0, v0)``."""

    t0: float
    z0: float
    v0: float
    target: float
    segments: tuple[Segment, ...]

    @property
    def duration(self) -> float:
        return sum(s.duration for s in self.segments)

    @cached_property
    def packed(self) -> Vec:
        """The profile as :func:`profile_at` reads it (layout :data:`V` then :data:`SEGMENT`
        each; not to be modified)."""
        p = [self.t0, self.t0 + self.duration, self.z0, self.v0, self.target]
        z, v = self.z0, self.v0
        for s in self.segments:
            p += [s.duration, s.accel, z, v]
            z += v * s.duration + 0.5 * s.accel * s.duration ** 2
            v += s.accel * s.duration
        return np.array(p, dtype=float)

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Reference ``(z, ż, z̈)`` at time ``t`` (held at the target after the end)."""
        return profile_at(self.packed, t)  # type: ignore[no-any-return]


@njit
def profile_at(packed: Vec, t: float) -> tuple[float, float, float]:
    """:meth:`MinimumTimeProfile.evaluate` of a packed profile: ``(z, ż, z̈)`` at ``t``.

    Within segment ``k`` (start state ``z_k, ż_k``, acceleration ``a_k``):
    ``z = z_k + ż_k τ + a_k τ²/2``, ``ż = ż_k + a_k τ``, ``τ`` the time into the segment.
    """
    tau = t - packed[V.t0]
    if tau <= 0.0:
        return packed[V.z0], packed[V.v0], 0.0
    for k in range(V.size, packed.shape[0], SEGMENT.size):
        d, acc = packed[k + SEGMENT.duration], packed[k + SEGMENT.accel]
        z, v = packed[k + SEGMENT.z], packed[k + SEGMENT.v]
        if tau < d:
            return z + v * tau + 0.5 * acc * tau * tau, v + acc * tau, acc
        tau -= d
    return packed[V.target], 0.0, 0.0


def plan_minimum_time(t0: float, z0: float, v0: float, target: float, a_max: float,
                      v_max: float) -> MinimumTimeProfile:
    """Plan the minimum-time transfer to rest at ``target``.

    Parameters
    ----------
    t0, z0, v0 : start time, position and velocity (the navigation estimate at manoeuvre start).
    target : final altitude.
    a_max, v_max : positive acceleration and speed limits.

    Raises
    ------
    ValueError
        Non-positive limits or non-finite inputs.
    """
    for name, val in (("t0", t0), ("z0", z0), ("v0", v0), ("target", target)):
        if not math.isfinite(val):
            raise ValueError(f"plan_minimum_time: {name} must be finite, got {val!r}")
    if not (a_max > 0.0 and v_max > 0.0):
        raise ValueError("plan_minimum_time: a_max and v_max must be > 0")
    v0 = max(-v_max, min(v_max, v0))  # a start above the speed limit is first brought inside it
    dist = target - z0
    # direction of travel: toward the target unless braking now already overshoots it
    stop = v0 * abs(v0) / (2.0 * a_max)
    sigma = 1.0 if dist - stop > 0.0 else -1.0
    if abs(dist - stop) < 1e-12:
        sigma = 1.0 if v0 >= 0.0 else -1.0
    D = sigma * dist          # distance along sigma
    w0 = sigma * v0           # speed along sigma (may be negative: moving away)
    segs: list[Segment] = []
    if w0 < 0.0:              # first stop the motion away from the target
        t = -w0 / a_max
        segs.append(Segment(t, sigma * a_max))
        D -= -(w0 * w0) / (2.0 * a_max)
        w0 = 0.0
    # now 0 <= w0, and reaching rest at distance D (>= w0²/2a) is feasible
    peak_sq = a_max * D + 0.5 * w0 * w0
    peak = math.sqrt(max(peak_sq, w0 * w0))
    if peak <= v_max:
        t_acc = (peak - w0) / a_max
        t_dec = peak / a_max
        segs.append(Segment(t_acc, sigma * a_max))
        segs.append(Segment(t_dec, -sigma * a_max))
    else:
        t_acc = (v_max - w0) / a_max
        d_acc = (v_max * v_max - w0 * w0) / (2.0 * a_max)
        d_dec = v_max * v_max / (2.0 * a_max)
        t_coast = (D - d_acc - d_dec) / v_max
        segs.append(Segment(t_acc, sigma * a_max))
        segs.append(Segment(max(t_coast, 0.0), 0.0))
        segs.append(Segment(v_max / a_max, -sigma * a_max))
    segs = [s for s in segs if s.duration > 0.0]
    return MinimumTimeProfile(t0, z0, v0, target, tuple(segs))
