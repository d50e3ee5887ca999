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
(:func:`borea_sim.pole_placement.lifted_predictor_gains`).
"""

from __future__ import annotations

from dataclasses import dataclass

from borea_sim.pole_placement import PredictorGains

__all__ = ["PositionPredictor", "PredictorState"]


@dataclass(slots=True)
class PredictorState:
    """Predictor state at one control step (model units)."""

    z: float = 0.0
    v: float = 0.0
    d: float = 0.0
    p: float = 0.0


class PositionPredictor:
    """Multi-rate, latency-compensating implementation of (24)/(26).

    Parameters
    ----------
    gains : PredictorGains
        Noise-estimator gains (lifted design for the measurement period).
    history_steps : int
        How many past steps a late measurement may reach back.
    """

    def __init__(self, gains: PredictorGains, history_steps: int = 16) -> None:
        if history_steps < 1:
            raise ValueError(f"history_steps must be >= 1, got {history_steps}")
        self.gains = gains
        self.history_steps = history_steps
        self.tick = 0
        self.state = PredictorState()
        # per past tick: (state at that tick, input applied at that tick, measurement error or None)
        self._hist: dict[int, tuple[PredictorState, float, float | None]] = {}
        self._pending: float | None = None  # model error measured at the current tick
        self.last_error = 0.0

    def reset(self, z: float, v: float = 0.0, d: float = 0.0, tick: int = 0) -> None:
        """Restart at ``tick`` with the given state and an empty history."""
        self.tick = tick
        self.state = PredictorState(z, v, d, 0.0)
        self._hist.clear()
        self._pending = None
        self.last_error = 0.0

    def _advance(self, s: PredictorState, u: float, e: float | None) -> PredictorState:
        g = self.gains
        if e is None:
            return PredictorState(s.z + s.v, s.v + s.d + u, s.d, s.p)
        return PredictorState(
            s.z + s.v,
            s.v + s.d + u + g.l0 * e + g.m0 * s.p,
            s.d + g.m1 * s.p,
            (1.0 - g.beta) * s.p + e,
        )

    def propagate(self, u: float) -> None:
        """Advance from the current step to the next with the input ``u`` of the current step."""
        e = self._pending
        self._hist[self.tick] = (self.state, u, e)
        self._hist.pop(self.tick - self.history_steps, None)
        self.state = self._advance(self.state, u, e)
        self._pending = None
        self.tick += 1

    def measure(self, tick: int, y: float) -> float | None:
        """Use a position measurement valid at ``tick`` (≤ current); returns the model error (23).

        A measurement older than the history, or a second one for a step already corrected, is
        ignored (returns None).
        """
        if tick > self.tick:
            raise ValueError(f"measurement from the future: tick {tick} > current {self.tick}")
        if tick == self.tick:
            if self._pending is not None:
                return None
            e = y - self.state.z
            self._pending = e
            self.last_error = e
            return e
        entry = self._hist.get(tick)
        if entry is None or entry[2] is not None:
            return None
        s, u, _ = entry
        e = y - s.z
        self._hist[tick] = (s, u, e)
        # replay from the corrected step to now
        state = self._advance(s, u, e)
        for k in range(tick + 1, self.tick):
            _, u_k, e_k = self._hist[k]
            self._hist[k] = (state, u_k, e_k)
            state = self._advance(state, u_k, e_k)
        self.state = state
        self.last_error = e
        return e
