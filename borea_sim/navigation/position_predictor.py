"""Position state predictors (24) (vertical) and (26) (one horizontal axis), multi-rate.

Both share one structure: the embedded model ``[ẑ, v̂, ẑ_d]`` (units: m, m/step, m/step²) driven by a
known input (``u_z`` in (24), ``α q̂`` in (26)) and a noise estimator with a dynamic filter ``p``:

    e(i)    = y(i) − ẑ(i)                                   (23)
    p(i+1)  = (1 − β) p(i) + e(i)
    ẑ(i+1)  = ẑ(i) + v̂(i)
    v̂(i+1)  = v̂(i) + ẑ_d(i) + u(i) + l0 e(i) + m0 p(i)
    ẑ_d(i+1) = ẑ_d(i) + m1 p(i)

(the first row of (24) as printed multiplies ``v̂`` by −1; the model error ``e = y − ẑ`` is meant.)

Position measurements (GNSS at 10 Hz, ultrasound) are slower than the control step and arrive late.
The predictor keeps a short history of its states and inputs; a measurement valid at an earlier step
rewinds to that step, applies the noise estimator there and replays the stored inputs (exact for this
linear predictor, so latency does not change the closed-loop eigenvalues). Between measurements the
noise estimator is silent and ``p`` is frozen; the gains come from the lifted eigenvalue design
(:func:`borea_sim.maths.pole_placement.lifted_predictor_gains`).

With a GNSS (Doppler) velocity ``y_v`` of the same step the correction is the velocity-aided one
(docs/gnc.md §3.9, D1; gains :func:`borea_sim.maths.pole_placement.velocity_aided_gains`):

    e_v(i)   = y_v(i) − v̂(i)
    ẑ(i+1)  = ẑ(i) + v̂(i) + lz e(i)
    v̂(i+1)  = v̂(i) + ẑ_d(i) + u(i) + kv e_v(i)
    ẑ_d(i+1) = ẑ_d(i) + kd e_v(i)

(the position corrects only the position: the receiver's position error is correlated over minutes, its
Doppler velocity is not biased by it).

The state lives in two flat arrays, ``float64`` (layout ``P_*``: state, pending error, gains, then one
history row ``(z, v, d, p, u, e)`` per slot of a ring of ``history_steps``) and ``int64`` (``I_*``: tick,
pending flag, the tick held by each history slot and whether it carries a model error), so the
navigation kernel (:mod:`borea_sim.navigation.fusion`) runs :func:`position_propagate` on them
directly; :class:`PositionPredictor` is the Python view of one such pair. (No kernel passes another
a constant int or bool: numba would type it as a literal, and an ahead-of-time export made from that
signature, ``borea_sim._compiled.aot``, would keep the constant.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from borea_sim._compiled.jit import njit
from borea_sim.maths.pole_placement import PredictorGains

__all__ = ["PositionPredictor", "PredictorState", "position_measure", "position_propagate", "position_reset",
           "position_sizes", "velocity_measure"]

# float64 layout: state, pending model error, last model error, gains, pending velocity model error, the
# velocity-aided gains, then the history ring
P_Z, P_V, P_D, P_P, P_PEND, P_LAST, P_BETA, P_L0, P_M0, P_M1 = range(10)
P_PENDV, P_LZ, P_KV, P_KD = 10, 11, 12, 13
P_HIST = 14
P_ROW = 7  # z, v, d, p, u, e, e_v of one history slot
# int64 layout: current tick, pending flags (position, velocity), then the ring's ticks, has-error and
# has-velocity-error flags
I_TICK, I_HAS_PEND, I_HAS_PENDV = 0, 1, 2
I_SLOT = 3
_NO_TICK = np.iinfo(np.int64).min  # an empty history slot


def position_sizes(history_steps: int) -> tuple[int, int]:
    """Lengths of the float64 and int64 state arrays of a predictor with ``history_steps``."""
    return P_HIST + P_ROW * history_steps, I_SLOT + 3 * history_steps


@dataclass(slots=True)
class PredictorState:
    """Predictor state at one control step (model units)."""

    z: float = 0.0
    v: float = 0.0
    d: float = 0.0
    p: float = 0.0


@njit
def position_reset(x: NDArray[np.float64], xi: NDArray[np.int64], z: float, v: float, d: float,
                   tick: int) -> None:
    """Restart at ``tick`` with the state ``(z, v, d, p = 0)`` and an empty history."""
    x[P_Z] = z
    x[P_V] = v
    x[P_D] = d
    x[P_P] = 0.0
    x[P_PEND] = 0.0
    x[P_LAST] = 0.0
    x[P_PENDV] = 0.0
    xi[I_TICK] = tick
    xi[I_HAS_PEND] = 0
    xi[I_HAS_PENDV] = 0
    for k in range(I_SLOT, xi.size):
        xi[k] = _NO_TICK


@njit
def _advance(x: NDArray[np.float64], z: float, v: float, d: float, p: float, u: float, has_e: bool,
             e: float, has_ev: bool, ev: float) -> None:
    """The state ``x[P_Z:P_P+1]`` becomes one step of (24)/(26) from the state ``(z, v, d, p)`` with
    input ``u`` and, if ``has_e``, the model error ``e`` (23) of that step; with a velocity model error
    ``ev`` (``has_ev``: a GNSS velocity of that step) the velocity-aided correction instead (docs/gnc.md
    §3.9, D1: ``v̂``, ``d̂`` from ``ev``, ``ẑ`` from ``e``; the filter ``p`` restarts at 0)."""
    if has_ev:
        x[P_Z] = z + v + x[P_LZ] * e if has_e else z + v
        x[P_V] = v + d + u + x[P_KV] * ev
        x[P_D] = d + x[P_KD] * ev
        x[P_P] = 0.0
    elif has_e:
        x[P_Z] = z + v
        x[P_V] = v + d + u + x[P_L0] * e + x[P_M0] * p
        x[P_D] = d + x[P_M1] * p
        x[P_P] = (1.0 - x[P_BETA]) * p + e
    else:
        x[P_Z] = z + v
        x[P_V] = v + d + u
        x[P_D] = d
        x[P_P] = p


@njit
def _store(x: NDArray[np.float64], row: int) -> None:
    """Copy the current state into the history row at ``x[row:row+4]``."""
    x[row] = x[P_Z]
    x[row + 1] = x[P_V]
    x[row + 2] = x[P_D]
    x[row + 3] = x[P_P]


@njit
def position_propagate(x: NDArray[np.float64], xi: NDArray[np.int64], u: float) -> None:
    """Advance from the current step to the next with the input ``u`` of the current step (and the
    model errors measured at it, if any), keeping the step in the history."""
    h = (xi.size - I_SLOT) // 3
    tick = xi[I_TICK]
    slot = tick % h
    row = P_HIST + P_ROW * slot
    has_e = xi[I_HAS_PEND] != 0
    has_ev = xi[I_HAS_PENDV] != 0
    e = x[P_PEND]
    ev = x[P_PENDV]
    _store(x, row)
    x[row + 4] = u
    x[row + 5] = e if has_e else 0.0
    x[row + 6] = ev if has_ev else 0.0
    xi[I_SLOT + slot] = tick
    xi[I_SLOT + h + slot] = 1 if has_e else 0
    xi[I_SLOT + 2 * h + slot] = 1 if has_ev else 0
    _advance(x, x[P_Z], x[P_V], x[P_D], x[P_P], u, has_e, e, has_ev, ev)
    xi[I_HAS_PEND] = 0
    xi[I_HAS_PENDV] = 0
    x[P_PEND] = 0.0
    x[P_PENDV] = 0.0
    xi[I_TICK] = tick + 1


@njit
def _replay(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, cur: int) -> None:
    """Redo the step at ``tick`` from its stored state with its (new) model errors, then every later
    stored step up to ``cur`` (exact for this linear predictor)."""
    h = (xi.size - I_SLOT) // 3
    slot = tick % h
    row = P_HIST + P_ROW * slot
    _advance(x, x[row], x[row + 1], x[row + 2], x[row + 3], x[row + 4], xi[I_SLOT + h + slot] != 0,
             x[row + 5], xi[I_SLOT + 2 * h + slot] != 0, x[row + 6])
    for k in range(tick + 1, cur):  # replay from the corrected step to now
        sk = k % h
        rk = P_HIST + P_ROW * sk
        _store(x, rk)
        _advance(x, x[P_Z], x[P_V], x[P_D], x[P_P], x[rk + 4], xi[I_SLOT + h + sk] != 0, x[rk + 5],
                 xi[I_SLOT + 2 * h + sk] != 0, x[rk + 6])


@njit
def position_measure(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, y: float
                     ) -> tuple[bool, float]:
    """A position measurement ``y`` valid at ``tick`` (≤ the current one): ``(True, e)`` with the model
    error ``e`` (23), or ``(False, 0.0)`` when it is ignored (older than the history, or a second one for
    a step already corrected). A late one rewinds to its step and replays the stored inputs."""
    cur = xi[I_TICK]
    if tick == cur:
        if xi[I_HAS_PEND] != 0:
            return False, 0.0
        e = y - x[P_Z]
        x[P_PEND] = e
        xi[I_HAS_PEND] = 1
        x[P_LAST] = e
        return True, e
    h = (xi.size - I_SLOT) // 3
    slot = tick % h
    if tick > cur or xi[I_SLOT + slot] != tick or xi[I_SLOT + h + slot] != 0:
        return False, 0.0
    row = P_HIST + P_ROW * slot
    e = y - x[row]
    x[row + 5] = e
    xi[I_SLOT + h + slot] = 1
    _replay(x, xi, tick, cur)
    x[P_LAST] = e
    return True, e


@njit
def velocity_measure(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, yv: float
                     ) -> tuple[bool, float]:
    """A velocity measurement ``yv`` (m/step) valid at ``tick`` (≤ the current one): ``(True, e_v)`` with
    its model error ``e_v = yv − v̂``, used by the velocity-aided correction of that step; ``(False, 0.0)``
    when ignored (as :func:`position_measure`). A late one rewinds and replays."""
    cur = xi[I_TICK]
    if tick == cur:
        if xi[I_HAS_PENDV] != 0:
            return False, 0.0
        ev = yv - x[P_V]
        x[P_PENDV] = ev
        xi[I_HAS_PENDV] = 1
        return True, ev
    h = (xi.size - I_SLOT) // 3
    slot = tick % h
    if tick > cur or xi[I_SLOT + slot] != tick or xi[I_SLOT + 2 * h + slot] != 0:
        return False, 0.0
    row = P_HIST + P_ROW * slot
    ev = yv - x[row + 1]
    x[row + 6] = ev
    xi[I_SLOT + 2 * h + slot] = 1
    _replay(x, xi, tick, cur)
    return True, ev


class PositionPredictor:
    """Multi-rate, latency-compensating implementation of (24)/(26).

    Parameters
    ----------
    gains : PredictorGains
        Noise-estimator gains (lifted design for the measurement period).
    history_steps : int
        How many past steps a late measurement may reach back.
    state, istate : optional
        The float64 and int64 arrays (lengths :func:`position_sizes`) to keep the state in (views into
        the navigation's state vectors); new ones by default.
    """

    def __init__(self, gains: PredictorGains, history_steps: int = 16,
                 state: NDArray[np.float64] | None = None, istate: NDArray[np.int64] | None = None) -> None:
        if history_steps < 1:
            raise ValueError(f"history_steps must be >= 1, got {history_steps}")
        nf, ni = position_sizes(history_steps)
        self._x = np.zeros(nf) if state is None else state
        self._i = np.zeros(ni, dtype=np.int64) if istate is None else istate
        if self._x.shape != (nf,) or self._x.dtype != np.float64 or self._i.shape != (ni,) \
                or self._i.dtype != np.int64:
            raise ValueError(f"state/istate must be float64 ({nf},) and int64 ({ni},) arrays")
        self._history_steps = history_steps
        self.gains = gains
        self.reset(0.0)

    @property
    def history_steps(self) -> int:
        return self._history_steps

    @property
    def gains(self) -> PredictorGains:
        return self._gains

    @gains.setter
    def gains(self, g: PredictorGains) -> None:
        self._gains = g
        x = self._x
        x[P_BETA], x[P_L0], x[P_M0], x[P_M1] = g.beta, g.l0, g.m0, g.m1
        x[P_LZ], x[P_KV], x[P_KD] = g.lz, g.kv, g.kd

    @property
    def tick(self) -> int:
        """The current step."""
        return self._i.item(I_TICK)  # type: ignore[no-any-return]

    @property
    def state(self) -> PredictorState:
        """The state at the current step (a copy)."""
        z, v, d, p = self._x[P_Z:P_P + 1].tolist()
        return PredictorState(z, v, d, p)

    @state.setter
    def state(self, s: PredictorState) -> None:
        self._x[P_Z:P_P + 1] = (s.z, s.v, s.d, s.p)

    @property
    def last_error(self) -> float:
        """The model error (23) of the last measurement used (0 after a reset)."""
        return self._x.item(P_LAST)  # type: ignore[no-any-return]

    def reset(self, z: float, v: float = 0.0, d: float = 0.0, tick: int = 0) -> None:
        """Restart at ``tick`` with the given state and an empty history."""
        position_reset(self._x, self._i, float(z), float(v), float(d), int(tick))

    def propagate(self, u: float) -> None:
        """Advance from the current step to the next with the input ``u`` of the current step."""
        position_propagate(self._x, self._i, float(u))

    def measure(self, tick: int, y: float) -> float | None:
        """Use a position measurement valid at ``tick`` (≤ current); returns the model error (23).

        A measurement older than the history, or a second one for a step already corrected, is
        ignored (returns None).
        """
        if tick > self.tick:
            raise ValueError(f"measurement from the future: tick {tick} > current {self.tick}")
        used, e = position_measure(self._x, self._i, int(tick), float(y))
        return e if used else None

    def measure_velocity(self, tick: int, yv: float) -> float | None:
        """Use a velocity measurement valid at ``tick`` (≤ current; m/step); returns its model error, or
        None when ignored (see :meth:`measure`). Corrects only with velocity-aided gains (``kv``)."""
        if tick > self.tick:
            raise ValueError(f"measurement from the future: tick {tick} > current {self.tick}")
        used, ev = velocity_measure(self._x, self._i, int(tick), float(yv))
        return ev if used else None
