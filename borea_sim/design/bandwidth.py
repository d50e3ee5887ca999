"""Position-predictor bandwidth from the fix accuracy the receiver reports (docs/gnc.md §3.5).

The predictors (24)/(26) are placed by eigenvalues (``config/gnc.yaml``), designed for an RTK fix. A
position fix of per-axis σ_y turns into a velocity-estimate error: the lifted error dynamics at the fix
epochs driven by white fix noise (eqs. C2–C7 of :mod:`borea_sim.design.covariance`, here with the
fix noise alone)

    ε(k+1) = Φ ε(k) + Γ n(k),      P = Φ P Φᵀ + Γ Γᵀ σ_y²                                   (B1)

give the steady-state velocity-error standard deviation σ_v (period-averaged). The receiver reports its
accuracy, not its spectrum, so the rule takes the worst case: the whole reported σ is white. It keeps
the shape of the configured eigenvalues and scales their bandwidth, ``λ_i → λ_i^s`` (``ω_i → s ω_i``):

    s = min(1, (σ_v,max / σ_v(1))^(2/3))                                                    (B2)

since the velocity-error variance of a fixed-shape estimator of bandwidth ω fed by white noise grows
as ω³ (continuous-time limit; (B1) is solved again at ``s`` and reported). ``s = 1`` keeps the
configured eigenvalues exactly (an RTK fix: σ_v(1) is far below the bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from borea_sim.design.covariance import position_error_covariance
from borea_sim.maths.arrays import Mat
from borea_sim.maths.pole_placement import PredictorGains, lifted_predictor_gains, velocity_aided_gains

__all__ = ["PredictorDesign", "VelocityAidedDesign", "aided_gains", "design_for_fix", "velocity_aided_design",
           "velocity_error_std"]


@dataclass(frozen=True, slots=True)
class PredictorDesign:
    """The gains chosen for one fix accuracy and what they give."""

    eigenvalues: tuple[float, ...]
    gains: PredictorGains
    scale: float                   #: s of (B2), 1 = the configured eigenvalues
    velocity_error_std_m_s: float  #: σ_v of (B1) at the reported σ (all white)


def velocity_error_std(gains: PredictorGains, n_steps: int, fix_std_m: float, dt_s: float) -> float:
    """σ_v (m/s) of (B1): the period-averaged velocity error of the lifted predictor fed by white fix
    noise of σ ``fix_std_m`` (no correlated GNSS error, no unmodelled acceleration)."""
    p = position_error_covariance(gains, n_steps, dt_s, white_std_m=fix_std_m, gm_std_m=0.0, gm_tau_s=1.0,
                                  accel_std_m_s2=0.0, accel_tau_s=1.0)
    return math.sqrt(max(float(p[1, 1]), 0.0))


def design_for_fix(eigenvalues: tuple[float, ...], n_steps: int, dt_s: float, fix_std_m: float,
                   max_velocity_error_std_m_s: float) -> PredictorDesign:
    """Gains of (24)/(26) for a fix of reported per-axis σ ``fix_std_m``: rule (B2)."""
    eig = tuple(float(x) for x in eigenvalues)
    g1 = lifted_predictor_gains(eig, n_steps)
    sv1 = velocity_error_std(g1, n_steps, fix_std_m, dt_s)
    if sv1 <= max_velocity_error_std_m_s:
        return PredictorDesign(eig, g1, 1.0, sv1)
    s = (max_velocity_error_std_m_s / sv1) ** (2.0 / 3.0)
    eig_s = tuple(x ** s for x in eig)
    gs = lifted_predictor_gains(eig_s, n_steps)
    return PredictorDesign(eig_s, gs, s, velocity_error_std(gs, n_steps, fix_std_m, dt_s))


@dataclass(frozen=True, slots=True)
class VelocityAidedDesign:
    """The velocity-aided gains chosen for one fix and Doppler accuracy (docs/gnc.md §3.9, D4–D6)."""

    lz: float
    kv: float
    kd: float
    position_eigenvalue: float
    velocity_error_std_m_s: float  #: σ_v of (D4) from the reported Doppler σ (white)


def _discrete_lyapunov(A: Mat, Q: Mat) -> Mat:
    """``P = A P Aᵀ + Q`` by the vectorised solve ``(I − A⊗A) vec P = vec Q`` (scipy's direct method for
    small systems; hand-written because importing scipy.linalg costs a ``borea sim`` more than this 4×4)."""
    n = A.shape[0]
    return np.linalg.solve(np.eye(n * n) - np.kron(A, A), Q.reshape(-1)).reshape(n, n)


def velocity_aided_design(velocity_eigenvalues: tuple[float, float], n_steps: int, dt_s: float,
                          fix_std_m: float, velocity_std_m_s: float,
                          min_position_rad_s: float) -> VelocityAidedDesign:
    """Gains of the velocity-aided correction for a fix of reported per-axis σ ``fix_std_m`` and a Doppler
    velocity of σ ``velocity_std_m_s`` (docs/gnc.md §3.9):

    * the ``[v, d]`` chain at ``velocity_eigenvalues`` (lifted, closed form D3); its velocity-error σ_v
      from the white Doppler noise, ``P = Φ P Φᵀ + G Gᵀ (σ_dop T)²`` (D4);
    * the position, corrected by its own error only, is a random walk driven by that velocity error
      (``q = σ_v T_fix`` per fix) seen in white fix noise σ_y: the steady-state Kalman gain
      ``l = (ρ √(ρ² + 4) − ρ²)/2``, ``ρ = q/σ_y`` (D5), no slower than ``min_position_rad_s`` (D6).
    """
    T_fix = n_steps * dt_s
    _, kv, kd = velocity_aided_gains(velocity_eigenvalues, 0.5, n_steps)
    N = n_steps
    phi = np.array([[1.0 - kv - (N - 1) * kd, float(N)], [-kd, 1.0]])
    G = np.array([[kv + (N - 1) * kd], [kd]])
    sig = velocity_std_m_s * dt_s  # m/step
    P = _discrete_lyapunov(phi, G @ G.T * sig * sig)
    sv = math.sqrt(max(float(P[0, 0]), 0.0)) / dt_s
    rho = sv * T_fix / max(fix_std_m, 1e-9)
    gain = 0.5 * (rho * math.sqrt(rho * rho + 4.0) - rho * rho)
    gain = min(1.0, max(gain, 1.0 - math.exp(-min_position_rad_s * T_fix)))
    lam_z = 1.0 - gain
    lz, kv, kd = velocity_aided_gains(velocity_eigenvalues, lam_z, n_steps)
    return VelocityAidedDesign(lz, kv, kd, lam_z, sv)


def aided_gains(design: PredictorDesign, gains: PredictorGains, velocity_eigenvalues: tuple[float, float],
                n_steps: int, dt_s: float, fix_std_m: float, velocity_std_m_s: float,
                min_position_rad_s: float, only_if_slowed: bool = False
                ) -> tuple[PredictorGains, VelocityAidedDesign | None]:
    """The gains a channel flies with a Doppler velocity of σ ``velocity_std_m_s`` (docs/gnc.md §3.9):
    ``gains`` (the position-only design ``design``) plus the velocity-aided ones where those estimate the
    velocity better (σ_v of D4 below σ_v of B1) and, with ``only_if_slowed``, only where (B2) had to slow
    the position-only design (s < 1); unchanged (and None) otherwise or without a velocity."""
    if not (math.isfinite(velocity_std_m_s) and velocity_std_m_s > 0.0):
        return gains, None
    if only_if_slowed and design.scale >= 1.0:
        return gains, None
    va = velocity_aided_design(velocity_eigenvalues, n_steps, dt_s, fix_std_m, velocity_std_m_s,
                               min_position_rad_s)
    if not va.velocity_error_std_m_s < design.velocity_error_std_m_s:
        return gains, None
    from dataclasses import replace

    return replace(gains, lz=va.lz, kv=va.kv, kd=va.kd), va
