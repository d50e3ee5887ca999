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

The state lives in two flat arrays, ``float64`` (layout :data:`POS`: state, pending error, gains, then one
history row (:data:`SLOT`) per slot of a ring of ``history_steps``) and ``int64`` (:data:`POS_I`: tick,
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
from borea_sim.layout import Layout
from borea_sim.maths.pole_placement import PredictorGains

__all__ = ["POS", "POS_I", "SLOT", "PositionPredictor", "PredictorState", "position_measure",
           "position_propagate", "position_reset", "position_sizes", "velocity_measure"]

# float64 layout: state, pending model error, last model error, gains, pending velocity model error, the
# velocity-aided gains, then the history ring
POS = Layout("PositionPredictorState", z=1, v=1, d=1, p=1, pend=1, last=1, beta=1, l0=1, m0=1, m1=1,
             pend_v=1, l_z=1, k_v=1, k_d=1)
#: one history slot of the ring after :data:`POS`: the stored state, the input and both model errors
SLOT = Layout("HistorySlot", z=1, v=1, d=1, p=1, u=1, e=1, e_v=1)
# int64 layout: current tick, pending flags (position, velocity), then the ring's ticks, has-error and
# has-velocity-error flags
POS_I = Layout("PositionPredictorTicks", tick=1, has_pend=1, has_pend_v=1)
_NO_TICK = np.iinfo(np.int64).min  # an empty history slot


def position_sizes(history_steps: int) -> tuple[int, int]:
    """Lengths of the float64 and int64 state arrays of a predictor with ``history_steps``."""
    return POS.size + SLOT.size * history_steps, POS_I.size + 3 * history_steps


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
    x[POS.z] = z
    x[POS.v] = v
    x[POS.d] = d
    x[POS.p] = 0.0
    x[POS.pend] = 0.0
    x[POS.last] = 0.0
    x[POS.pend_v] = 0.0
    xi[POS_I.tick] = tick
    xi[POS_I.has_pend] = 0
    xi[POS_I.has_pend_v] = 0
    for k in range(POS_I.size, xi.size):
        xi[k] = _NO_TICK


@njit
def _advance(x: NDArray[np.float64], z: float, v: float, d: float, p: float, u: float, has_e: bool,
             e: float, has_ev: bool, ev: float) -> None:
    """The state ``x[POS.z:POS.p+1]`` becomes one step of (24)/(26) from the state ``(z, v, d, p)`` with
    input ``u`` and, if ``has_e``, the model error ``e`` (23) of that step; with a velocity model error
    ``ev`` (``has_ev``: a GNSS velocity of that step) the velocity-aided correction instead (docs/gnc.md
    §3.9, D1: ``v̂``, ``d̂`` from ``ev``, ``ẑ`` from ``e``; the filter ``p`` restarts at 0)."""
    if has_ev:
        x[POS.z] = z + v + x[POS.l_z] * e if has_e else z + v
        x[POS.v] = v + d + u + x[POS.k_v] * ev
        x[POS.d] = d + x[POS.k_d] * ev
        x[POS.p] = 0.0
    elif has_e:
        x[POS.z] = z + v
        x[POS.v] = v + d + u + x[POS.l0] * e + x[POS.m0] * p
        x[POS.d] = d + x[POS.m1] * p
        x[POS.p] = (1.0 - x[POS.beta]) * p + e
    else:
        x[POS.z] = z + v
        x[POS.v] = v + d + u
        x[POS.d] = d
        x[POS.p] = p


@njit
def _store(x: NDArray[np.float64], row: int) -> None:
    """Copy the current state into the history row at ``x[row:row+4]``."""
    x[row + SLOT.z] = x[POS.z]
    x[row + SLOT.v] = x[POS.v]
    x[row + SLOT.d] = x[POS.d]
    x[row + SLOT.p] = x[POS.p]


@njit
def position_propagate(x: NDArray[np.float64], xi: NDArray[np.int64], u: float) -> None:
    """Advance from the current step to the next with the input ``u`` of the current step (and the
    model errors measured at it, if any), keeping the step in the history."""
    h = (xi.size - POS_I.size) // 3
    tick = xi[POS_I.tick]
    slot = tick % h
    row = POS.size + SLOT.size * slot
    has_e = xi[POS_I.has_pend] != 0
    has_ev = xi[POS_I.has_pend_v] != 0
    e = x[POS.pend]
    ev = x[POS.pend_v]
    _store(x, row)
    x[row + SLOT.u] = u
    x[row + SLOT.e] = e if has_e else 0.0
    x[row + SLOT.e_v] = ev if has_ev else 0.0
    xi[POS_I.size + slot] = tick
    xi[POS_I.size + h + slot] = 1 if has_e else 0
    xi[POS_I.size + 2 * h + slot] = 1 if has_ev else 0
    _advance(x, x[POS.z], x[POS.v], x[POS.d], x[POS.p], u, has_e, e, has_ev, ev)
    xi[POS_I.has_pend] = 0
    xi[POS_I.has_pend_v] = 0
    x[POS.pend] = 0.0
    x[POS.pend_v] = 0.0
    xi[POS_I.tick] = tick + 1


@njit
def _replay(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, cur: int) -> None:
    """Redo the step at ``tick`` from its stored state with its (new) model errors, then every later
    stored step up to ``cur`` (exact for this linear predictor)."""
    h = (xi.size - POS_I.size) // 3
    slot = tick % h
    row = POS.size + SLOT.size * slot
    _advance(x, x[row + SLOT.z], x[row + SLOT.v], x[row + SLOT.d], x[row + SLOT.p], x[row + SLOT.u],
             xi[POS_I.size + h + slot] != 0, x[row + SLOT.e], xi[POS_I.size + 2 * h + slot] != 0,
             x[row + SLOT.e_v])
    for k in range(tick + 1, cur):  # replay from the corrected step to now
        sk = k % h
        rk = POS.size + SLOT.size * sk
        _store(x, rk)
        _advance(x, x[POS.z], x[POS.v], x[POS.d], x[POS.p], x[rk + SLOT.u], xi[POS_I.size + h + sk] != 0,
                 x[rk + SLOT.e], xi[POS_I.size + 2 * h + sk] != 0, x[rk + SLOT.e_v])


@njit
def position_measure(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, y: float
                     ) -> tuple[bool, float]:
    """A position measurement ``y`` valid at ``tick`` (≤ the current one): ``(True, e)`` with the model
    error ``e`` (23), or ``(False, 0.0)`` when it is ignored (older than the history, or a second one for
    a step already corrected). A late one rewinds to its step and replays the stored inputs."""
    cur = xi[POS_I.tick]
    if tick == cur:
        if xi[POS_I.has_pend] != 0:
            return False, 0.0
        e = y - x[POS.z]
        x[POS.pend] = e
        xi[POS_I.has_pend] = 1
        x[POS.last] = e
        return True, e
    h = (xi.size - POS_I.size) // 3
    slot = tick % h
    if tick > cur or xi[POS_I.size + slot] != tick or xi[POS_I.size + h + slot] != 0:
        return False, 0.0
    row = POS.size + SLOT.size * slot
    e = y - x[row + SLOT.z]
    x[row + SLOT.e] = e
    xi[POS_I.size + h + slot] = 1
    _replay(x, xi, tick, cur)
    x[POS.last] = e
    return True, e


@njit
def velocity_measure(x: NDArray[np.float64], xi: NDArray[np.int64], tick: int, yv: float
                     ) -> tuple[bool, float]:
    """A velocity measurement ``yv`` (m/step) valid at ``tick`` (≤ the current one): ``(True, e_v)`` with
    its model error ``e_v = yv − v̂``, used by the velocity-aided correction of that step; ``(False, 0.0)``
    when ignored (as :func:`position_measure`). A late one rewinds and replays."""
    cur = xi[POS_I.tick]
    if tick == cur:
        if xi[POS_I.has_pend_v] != 0:
            return False, 0.0
        ev = yv - x[POS.v]
        x[POS.pend_v] = ev
        xi[POS_I.has_pend_v] = 1
        return True, ev
    h = (xi.size - POS_I.size) // 3
    slot = tick % h
    if tick > cur or xi[POS_I.size + slot] != tick or xi[POS_I.size + 2 * h + slot] != 0:
        return False, 0.0
    row = POS.size + SLOT.size * slot
    ev = yv - x[row + SLOT.v]
    x[row + SLOT.e_v] = ev
    xi[POS_I.size + 2 * h + slot] = 1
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
        x[POS.beta], x[POS.l0], x[POS.m0], x[POS.m1] = g.beta, g.l0, g.m0, g.m1
        x[POS.l_z], x[POS.k_v], x[POS.k_d] = g.lz, g.kv, g.kd

    @property
    def tick(self) -> int:
        """The current step."""
        return self._i.item(POS_I.tick)  # type: ignore[no-any-return]

    @property
    def state(self) -> PredictorState:
        """The state at the current step (a copy)."""
        z, v, d, p = self._x[POS.z:POS.p + 1].tolist()
        return PredictorState(z, v, d, p)

    @state.setter
    def state(self, s: PredictorState) -> None:
        self._x[POS.z:POS.p + 1] = (s.z, s.v, s.d, s.p)

    @property
    def last_error(self) -> float:
        """The model error (23) of the last measurement used (0 after a reset)."""
        return self._x.item(POS.last)  # type: ignore[no-any-return]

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
