"""NED/FRD (MAVLink) ↔ ENU/FLU (ROS REP-103, Borea L and B) conversions — the only place they happen.

Local frames: NED ``(north, east, down)`` and ENU ``(east, north, up)``:

    v_ENU = (v_NED[1], v_NED[0], -v_NED[2]),   v_NED = (v_ENU[1], v_ENU[0], -v_ENU[2])

i.e. ``v_ENU = P v_NED`` with ``P = [[0,1,0],[1,0,0],[0,0,-1]]`` (a proper rotation, det +1: 180° about
the horizontal axis ``(1,1,0)/√2``; ``P = P^T = P^-1``).

Body frames: FRD ``(forward, right, down)`` and FLU ``(forward, left, up)``:

    v_FLU = (v_FRD[0], -v_FRD[1], -v_FRD[2])  (``F = diag(1,-1,-1)``, 180° about x; ``F = F^-1``)

Attitude: with ``R_ned_frd`` (body FRD → NED) the Borea ``R_LB`` (body FLU → ENU) is
``R_LB = P R_ned_frd F``; as quaternions ``q_LB = q_P ⊗ q_ned_frd ⊗ q_F`` with
``q_P = (0, 1/√2, 1/√2, 0)`` and ``q_F = (0, 1, 0, 0)`` (all ``(w, x, y, z)``, body-to-local, the
MAVLink ``q1..q4`` order of ATTITUDE_QUATERNION).

Example: an IMU at rest, level, reads specific force FRD ``(0, 0, -g)`` → FLU ``(0, 0, +g)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from borea_sim.maths.arrays import Vec
from borea_sim.maths.frames import quat_multiply, quat_normalize

__all__ = [
    "F_FLU_FRD",
    "P_ENU_NED",
    "enu_to_ned",
    "flu_to_frd",
    "frd_to_flu",
    "ned_to_enu",
    "quat_enu_flu_to_ned_frd",
    "quat_ned_frd_to_enu_flu",
]


P_ENU_NED: Vec = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FLU_FRD: Vec = np.diag([1.0, -1.0, -1.0])
_S = 1.0 / math.sqrt(2.0)
_Q_P = np.array([0.0, _S, _S, 0.0])   # rotation NED → ENU (as a body-to-local map: P)
_Q_F = np.array([0.0, 1.0, 0.0, 0.0])  # rotation FLU → FRD (F), its own inverse


def _vec3(v: ArrayLike, name: str) -> Vec:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name}: expected shape (3,), got {a.shape}")
    return a


def ned_to_enu(v_ned: ArrayLike) -> Vec:
    """Local vector NED → ENU: ``(n, e, d) → (e, n, -d)``."""
    v = _vec3(v_ned, "v_ned")
    return np.array([v[1], v[0], -v[2]])


def enu_to_ned(v_enu: ArrayLike) -> Vec:
    """Local vector ENU → NED: ``(e, n, u) → (n, e, -u)``."""
    v = _vec3(v_enu, "v_enu")
    return np.array([v[1], v[0], -v[2]])


def frd_to_flu(v_frd: ArrayLike) -> Vec:
    """Body vector FRD → FLU: ``(x, y, z) → (x, -y, -z)``."""
    v = _vec3(v_frd, "v_frd")
    return np.array([v[0], -v[1], -v[2]])


def flu_to_frd(v_flu: ArrayLike) -> Vec:
    """Body vector FLU → FRD: ``(x, y, z) → (x, -y, -z)``."""
    v = _vec3(v_flu, "v_flu")
    return np.array([v[0], -v[1], -v[2]])


def _quat4(q: ArrayLike, name: str) -> Vec:
    a = np.asarray(q, dtype=float)
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a finite (4,) quaternion (w, x, y, z), got {a!r}")
    return a


def quat_ned_frd_to_enu_flu(q_ned_frd: ArrayLike) -> Vec:
    """Attitude FRD→NED (MAVLink) → FLU→ENU (Borea ``quat_LB``): ``q_P ⊗ q ⊗ q_F``, w ≥ 0."""
    q = _quat4(q_ned_frd, "q_ned_frd")
    return quat_normalize(quat_multiply(quat_multiply(_Q_P, q), _Q_F))


def quat_enu_flu_to_ned_frd(q_enu_flu: ArrayLike) -> Vec:
    """Attitude FLU→ENU (Borea ``quat_LB``) → FRD→NED (MAVLink): ``q_P* ⊗ q ⊗ q_F*``, w ≥ 0."""
    q = _quat4(q_enu_flu, "q_enu_flu")
    q_p_conj = _Q_P * np.array([1.0, -1.0, -1.0, -1.0])
    q_f_conj = _Q_F * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_normalize(quat_multiply(quat_multiply(q_p_conj, q), q_f_conj))
