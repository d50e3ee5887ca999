"""The discrete embedded models of the paper, eqs. (15)–(17), as state-space objects.

States are in the paper's units: metres for positions, *metres per control step* for velocities and
*metres per step²* for accelerations (``v·T``, ``a·T²``); tilt ``q`` is dimensionless, ``Ω = q̇·T``.
``α(i) = a(i)·T²`` (17) where ``a`` is the thrust acceleration ``Σ f_k / m``.

Eq. (16) as printed puts ``u_x`` into the ``x_d`` row; the command is an angular acceleration and enters
the ``Ω`` row (the feedback-linearised dynamics (13): ``Ω̇ = u``). This module uses the corrected form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from borea_sim.maths.arrays import Mat

__all__ = ["StateSpace", "alpha_from_thrust", "attitude_model", "horizontal_model", "position_model",
           "spin_model", "vertical_model"]


@dataclass(frozen=True)
class StateSpace:
    """``x(i+1) = A x(i) + B u(i) + G w(i)``, ``y(i) = C x(i)``; ``names`` label the states."""

    A: Mat
    B: Mat
    G: Mat
    C: Mat
    names: tuple[str, ...]

    def step(self, x: Mat, u: float, w: Mat | None = None) -> Mat:
        """One step of the model (noise ``w`` optional)."""
        out = self.A @ x + self.B[:, 0] * u
        if w is not None:
            out = out + self.G @ w
        return out

    def controllable(self) -> bool:
        """Rank test of the pair (A, B) restricted to the controllable states (disturbances excluded)."""
        n = self.A.shape[0]
        ctrb = np.hstack([np.linalg.matrix_power(self.A, k) @ self.B for k in range(n)])
        return bool(np.linalg.matrix_rank(ctrb) == n)

    def observable(self) -> bool:
        """Rank test of the pair (A, C): the noise estimator can stabilise the predictor."""
        n = self.A.shape[0]
        obsv = np.vstack([self.C @ np.linalg.matrix_power(self.A, k) for k in range(n)])
        return bool(np.linalg.matrix_rank(obsv) == n)


def vertical_model() -> StateSpace:
    """Eq. (15): ``[z, v_z, z_d]`` driven by ``u_z`` and noise ``[w_1z, w_2z]``; ``y = z``."""
    A = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    G = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0]])
    return StateSpace(A, B, G, C, ("z", "v_z", "z_d"))


def horizontal_model(alpha: float) -> StateSpace:
    """Eq. (16) for one horizontal axis: ``[x, v_x, q_x, Ω_x, x_d, x_q]``; ``y = (x, q, Ω)``."""
    A = np.array([
        [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, alpha, 0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    ])
    B = np.array([[0.0], [0.0], [0.0], [1.0], [0.0], [0.0]])
    G = np.zeros((6, 4))
    G[1, 0] = G[3, 1] = G[4, 2] = G[5, 3] = 1.0
    C = np.zeros((3, 6))
    C[0, 0] = C[1, 2] = C[2, 3] = 1.0
    return StateSpace(A, B, G, C, ("x", "v_x", "q_x", "Omega_x", "x_d", "x_q"))


def _sub(m: StateSpace, states: tuple[int, ...], inputs_row: int | None,
         names: tuple[str, ...]) -> StateSpace:
    """The subsystem of ``m`` on ``states``; its input is the column of ``m.B`` (or the unit vector on
    row ``inputs_row`` of the subsystem when the sub-block is driven by a coupling term of ``m``)."""
    idx = np.array(states)
    A = m.A[np.ix_(idx, idx)]
    if inputs_row is None:
        B = m.B[idx, :]
    else:
        B = np.zeros((len(idx), 1))
        B[inputs_row, 0] = 1.0
    return StateSpace(A, B, np.eye(len(idx))[:, 1:], np.eye(len(idx))[:1, :], names)


def position_model() -> StateSpace:
    """The position part of (16) (and all of (15)): ``[x, v_x, x_d]``, driven in the velocity row by the
    known input (``u_z`` in (15), ``α q̂`` in (16)); ``y = x``. The model of the predictors (24)/(26)."""
    return _sub(horizontal_model(1.0), (0, 1, 4), 1, ("x", "v_x", "x_d"))


def attitude_model() -> StateSpace:
    """The attitude part of (16): ``[q_x, Ω_x, x_q]`` driven by ``u_x`` in the ``Ω`` row; ``y = q``. The
    model of the attitude predictor (25) (the rate ``Ω`` is measured too: its second output)."""
    m = _sub(horizontal_model(1.0), (2, 3, 5), None, ("q_x", "Omega_x", "x_q"))
    return StateSpace(m.A, m.B, m.G, np.eye(3)[:2, :], m.names)


def spin_model() -> StateSpace:
    """Spin (yaw) embedded model, same form as the attitude part of (16): ``[ψ, r, ψ_d]``."""
    A = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    G = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return StateSpace(A, B, G, C, ("psi", "r", "psi_d"))


def alpha_from_thrust(thrust_accel_m_s2: float, control_dt_s: float) -> float:
    """Eq. (17): ``α = a T²``."""
    return thrust_accel_m_s2 * control_dt_s * control_dt_s
