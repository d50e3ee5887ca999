"""Linear robustness of the EMC tilt loop against attitude-gain and rotor-lag model error (docs/gnc.md §5.1).

The horizontal law and the attitude predictor (25) are designed on the discrete chain of (16),
``q⁺ = q + Ω``, ``Ω⁺ = Ω + u``. The vehicle is continuous: one tilt axis linearised at hover is
``ẍ = g θ``, ``θ̈ = ρ ω̃``, ``ω̃' = q_p (V − ω̃)`` with the voltage ``V`` held over the control step
(zero-order hold) and computed by the deadbeat inverse of (6) against the nominal rotor model
(pole ``q_m``). ``ω̃`` is the differential rotor speed in units of commanded angular acceleration, so
``ρ`` is the ratio of the plant's to the model's angular acceleration per command (thrust coefficient,
inertia, arm: ``ρ = (c_f,p / c_f,m)(J_m / J_p)``) and ``q_m / q_p`` the rotor time-constant scale. The
rate measurement is the gyro mean over the last step, ``(θ_k − θ_{k−1})/T``; the angle is the filter's.
:func:`tilt_loop_matrix` is the closed-loop transition matrix of that loop, state
``[x, ẋ, θ, θ̇, ω̃, q̂, Ω̂, d̂_q, ω̃_m, θ_{k−1}]`` (eq. R3); its spectral radius is the robustness figure
(eq. R4). Position and velocity are taken as known (the position loop is 3–5 rad/s, far below the
4 Hz mode this is about). :func:`pid_tilt_loop_matrix` is the same plant under the cascaded-PID
baseline (position P → velocity PI → attitude P → rate PI on the gyro mean), state
``[x, ẋ, θ, θ̇, ω̃, I_v, I_ω, ω̃_m, θ_{k−1}]`` (eq. R6).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sl
from numpy.typing import NDArray

from borea_sim.maths.pole_placement import attitude_predictor_gains, s_polynomial

__all__ = ["pid_tilt_loop_matrix", "spectral_radius", "tilt_loop_matrix", "tilt_loop_spectral_radius"]


def tilt_loop_matrix(control_eigenvalues: Sequence[float], attitude_eigenvalues: Sequence[float],
                     T: float, rotor_pole_per_s: float, gravity_m_s2: float, *,
                     gain_ratio: float = 1.0, rotor_time_constant_scale: float = 1.0) -> NDArray[np.float64]:
    """Closed-loop transition matrix over one control step (eq. R3; see the module docstring)."""
    k_w, k_q, c3, c4 = (float(c) for c in s_polynomial(control_eigenvalues))
    ag = attitude_predictor_gains(attitude_eigenvalues)
    q_m = rotor_pole_per_s
    q_p = rotor_pole_per_s / rotor_time_constant_scale
    d_m = math.exp(-q_m * T)
    n = 10
    eye = np.eye(n)
    x, xd, th, _thd, _w, qh, wh, dh, wm, thp = range(n)
    alpha = gravity_m_s2 * T * T
    # the law of docs/gnc.md §5 (model units, u = q̈ T²), at hover and on the regulation problem
    u = -(c4 / alpha) * eye[x] - (c3 / alpha) * T * eye[xd] - k_q * eye[qh] - k_w * eye[wh] - eye[dh]
    w_target = u / (T * T)
    volts = (w_target - d_m * eye[wm]) / (1.0 - d_m)          # deadbeat inverse of (6), nominal pole
    m = _zoh_plant(T, gravity_m_s2, gain_ratio, q_p)             # ZOH discretisation of the plant
    phi = np.zeros((n, n))
    phi[:5] = m[:5, :5] @ eye[:5] + m[:5, 5:] @ volts[None, :]
    e_q = eye[th] - eye[qh]
    e_w = (eye[th] - eye[thp]) - eye[wh]                         # gyro mean over the last step
    phi[qh] = eye[qh] + eye[wh]                                   # predictor (25)
    phi[wh] = eye[wh] + eye[dh] + u + ag.m0 * e_q + ag.l0 * e_w
    phi[dh] = eye[dh] + ag.m1 * e_q
    phi[wm] = w_target                                            # the inverse's rotor model
    phi[thp] = eye[th]
    return phi


def tilt_loop_spectral_radius(*args: float | Sequence[float], **kwargs: float) -> float:
    """``max |λ|`` of :func:`tilt_loop_matrix` (eq. R4): < 1 stable, the margin is ``1 − max |λ|``."""
    return float(np.max(np.abs(np.linalg.eigvals(tilt_loop_matrix(*args, **kwargs)))))  # type: ignore[arg-type]


def _zoh_plant(T: float, gravity_m_s2: float, gain_ratio: float, q_p: float) -> NDArray[np.float64]:
    """``exp`` of the augmented continuous plant ``[x, ẋ, θ, θ̇, ω̃ | V]`` over one step (ZOH)."""
    a = np.zeros((5, 5))
    b = np.zeros((5, 1))
    a[0, 1], a[1, 2], a[2, 3], a[3, 4], a[4, 4], b[4, 0] = 1.0, gravity_m_s2, 1.0, gain_ratio, -q_p, q_p
    return sl.expm(np.block([[a, b], [np.zeros((1, 6))]]) * T)


def pid_tilt_loop_matrix(gains: object, T: float, rotor_pole_per_s: float, gravity_m_s2: float, *,
                         rate_gain_scale: float = 1.0, gain_ratio: float = 1.0,
                         rotor_time_constant_scale: float = 1.0) -> NDArray[np.float64]:
    """Closed-loop transition matrix of one tilt axis under the PID baseline (eq. R6).

    ``gains``: :class:`borea_sim.design.pid_design.HorizontalGains` (``k_x, k_v, k_iv, k_q, k_w, k_iw``);
    the rate gain flown is ``rate_gain_scale · k_w`` (``control.pid.rate_gain_scale``).
    """
    g_ = gains
    n = 9
    eye = np.eye(n)
    x, xd, th, _thd, _w, iv, ir, wm, thp = range(n)
    d_m = math.exp(-rotor_pole_per_s * T)
    e_v = -g_.k_x * eye[x] - eye[xd]                                      # v_sp − v
    a_sp = g_.k_v * e_v + eye[iv]
    w_sp = g_.k_q * (a_sp / gravity_m_s2 - eye[th])                       # attitude P (small angles)
    e_w = w_sp - (eye[th] - eye[thp]) / T                                 # rate error on the gyro mean
    wdot = rate_gain_scale * g_.k_w * e_w + eye[ir]
    volts = (wdot - d_m * eye[wm]) / (1.0 - d_m)
    m = _zoh_plant(T, gravity_m_s2, gain_ratio, rotor_pole_per_s / rotor_time_constant_scale)
    phi = np.zeros((n, n))
    phi[:5] = m[:5, :5] @ eye[:5] + m[:5, 5:] @ volts[None, :]
    phi[iv] = eye[iv] + g_.k_iv * e_v * T
    phi[ir] = eye[ir] + g_.k_iw * e_w * T
    phi[wm] = wdot
    phi[thp] = eye[th]
    return phi


def spectral_radius(phi: NDArray[np.float64]) -> float:
    """``max |λ|`` of a transition matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(phi))))
