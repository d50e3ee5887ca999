"""Frames and attitude parametrisations, written down once.

Conventions (used everywhere in the product, REP-103/105):

* Local frame **L** = ENU, origin O at the landing point, ``l3`` to zenith (paper section 2).
* Body frame **B** = FLU, ``b3`` the thrust/symmetry axis.
* Quaternions are ``(w, x, y, z)``, unit norm, and rotate **body to L**: ``v_L = q ⊗ v_B ⊗ q*``;
  this is also the ROS ``orientation`` of an Odometry/Imu message (x, y, z, w field order there).
* Euler angles are the paper's **123 sequence** ``theta = (phi, theta, psi)``:
  ``R_LB = X(phi) Y(theta) Z(psi)`` (eq. 1), with the elementary rotations below. The third row printed
  in eq. (1) has sign typos; this module uses the exact product of the elementary rotations.
* The paper's horizontal coordinates (eq. 11): ``x = -r_y``, ``y = r_x``.
"""

from __future__ import annotations

import math

import numpy as np

from borea_sim._compiled.jit import njit
from borea_sim._compiled.pymath import py_max, py_min
from borea_sim.maths.arrays import Vec

__all__ = [
    "euler123_of",
    "euler123_rates_matrix",
    "euler123_to_matrix",
    "euler123_to_quat",
    "local_to_paper_xy",
    "matrix_to_euler123",
    "matrix_to_quat",
    "paper_xy_to_local",
    "quat_matrix_entries",
    "quat_multiply",
    "quat_normalize",
    "quat_to_euler123",
    "quat_to_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
]


def rot_x(a: float) -> Vec:
    """Elementary rotation X(a) about the first axis (active, right-handed)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> Vec:
    """Elementary rotation Y(a) about the second axis."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> Vec:
    """Elementary rotation Z(a) about the third axis."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler123_to_matrix(phi: float, theta: float, psi: float) -> Vec:
    """``R_LB = X(phi) Y(theta) Z(psi)`` — eq. (1)."""
    return rot_x(phi) @ rot_y(theta) @ rot_z(psi)


def matrix_to_euler123(R: Vec) -> tuple[float, float, float]:
    """Inverse of :func:`euler123_to_matrix` for ``|theta| < 90°``.

    From eq. (1): ``R[0,2] = sin(theta)``, ``R[1,2] = -sin(phi)cos(theta)``,
    ``R[2,2] = cos(phi)cos(theta)``, ``R[0,0] = cos(theta)cos(psi)``, ``R[0,1] = -cos(theta)sin(psi)``.
    """
    s_theta = min(1.0, max(-1.0, float(R[0, 2])))
    theta = math.asin(s_theta)
    phi = math.atan2(-float(R[1, 2]), float(R[2, 2]))
    psi = math.atan2(-float(R[0, 1]), float(R[0, 0]))
    return phi, theta, psi


def quat_normalize(q: Vec) -> Vec:
    """Unit quaternion with non-negative scalar part."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if n == 0.0:
        raise ValueError("zero quaternion")
    q = q / n
    return -q if q[0] < 0.0 else q


def quat_multiply(a: Vec, b: Vec) -> Vec:
    """Hamilton product ``a ⊗ b`` of ``(w, x, y, z)`` quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def quat_to_matrix(q: Vec) -> Vec:
    """Rotation matrix ``R_LB`` of a body-to-L unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@njit
def quat_matrix_entries(w: float, x: float, y: float, z: float) -> tuple[float, float, float, float, float,
                                                                         float, float, float, float]:
    """The nine entries of :func:`quat_to_matrix`, row by row, for the numba kernels (plant, magnetometer)."""
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


def matrix_to_quat(R: Vec) -> Vec:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method)."""
    tr = float(R[0, 0] + R[1, 1] + R[2, 2])
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    return quat_normalize(q)


def euler123_to_quat(phi: float, theta: float, psi: float) -> Vec:
    """Body-to-L quaternion of the 123 Euler angles (eq. 1)."""
    return matrix_to_quat(euler123_to_matrix(phi, theta, psi))


def quat_to_euler123(q: Vec) -> tuple[float, float, float]:
    """123 Euler angles ``(phi, theta, psi)`` of a body-to-L quaternion.

    Same as ``matrix_to_euler123(quat_to_matrix(q))``, with only the five matrix entries it needs.
    """
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    s_theta = min(1.0, max(-1.0, float(2 * (x * z + w * y))))
    return (math.atan2(-float(2 * (y * z - w * x)), float(1 - 2 * (x * x + y * y))), math.asin(s_theta),
            math.atan2(-float(2 * (x * y - w * z)), float(1 - 2 * (y * y + z * z))))


@njit
def euler123_of(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """:func:`quat_to_euler123` of ``(w, x, y, z)`` as floats, for the numba kernels (control): the same
    expressions, the ``sin θ`` clamp with the builtins' ``min``/``max`` semantics (NaN → −1)."""
    s_theta = py_min(1.0, py_max(-1.0, 2.0 * (x * z + w * y)))
    return (math.atan2(-(2.0 * (y * z - w * x)), 1.0 - 2.0 * (x * x + y * y)), math.asin(s_theta),
            math.atan2(-(2.0 * (x * y - w * z)), 1.0 - 2.0 * (y * y + z * z)))


def euler123_rates_matrix(theta: float, psi: float) -> Vec:
    """``A(theta) Z(psi)`` of eq. (5): body rate ``omega`` → Euler rates ``d(phi, theta, psi)/dt``."""
    A = np.array([[1.0 / math.cos(theta), 0.0, 0.0], [0.0, 1.0, 0.0], [-math.tan(theta), 0.0, 1.0]])
    return A @ rot_z(psi)


@njit
def local_to_paper_xy(r_x: float, r_y: float) -> tuple[float, float]:
    """Eq. (11): the paper's horizontal coordinates ``(x, y) = (-r_y, r_x)`` (a kernel: the control laws
    form their paper axes with it)."""
    return -r_y, r_x


@njit
def paper_xy_to_local(x: float, y: float) -> tuple[float, float]:
    """Inverse of eq. (11): ``(r_x, r_y) = (y, -x)`` (a kernel: navigation writes its estimate in L by it)."""
    return y, -x
