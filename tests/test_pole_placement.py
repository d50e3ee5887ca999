"""Closed-loop eigenvalues of every EMC loop equal the requested ones (predictors and control laws)."""

from __future__ import annotations

import numpy as np
import pytest

from borea_sim.gnc_params import load_gnc
from borea_sim.maths.embedded_model import horizontal_model, spin_model, vertical_model
from borea_sim.maths.pole_placement import (
    PolePlacementError,
    attitude_predictor_error_matrix,
    attitude_predictor_gains,
    chain2_closed_loop,
    chain2_feedback,
    chain4_closed_loop,
    chain4_feedback,
    lifted_predictor_gains,
    lifted_predictor_matrix,
    predictor_error_matrix,
    predictor_gains,
)


def _same(a, b, tol=1e-9):
    return np.allclose(np.sort_complex(np.asarray(a, complex)), np.sort_complex(np.asarray(b, complex)),
                       atol=tol)


GNC = load_gnc()


@pytest.mark.parametrize("eigs", [GNC.navigation.vertical_eigenvalues, (0.9, 0.8, 0.7, 0.6),
                                  (0.8 + 0.1j, 0.8 - 0.1j, 0.5, 0.3)])
def test_single_rate_predictor_eigenvalues(eigs):
    g = predictor_gains(eigs)
    assert _same(np.linalg.eigvals(predictor_error_matrix(g)), eigs)


@pytest.mark.parametrize("n", [1, 2, 5, 10])
def test_lifted_predictor_eigenvalues(n):
    eigs = GNC.navigation.horizontal_eigenvalues
    g = lifted_predictor_gains(eigs, n)
    assert _same(np.linalg.eigvals(lifted_predictor_matrix(g, n)), eigs, 1e-7)


def test_lifted_with_one_step_is_the_closed_form():
    eigs = (0.9, 0.8, 0.7, 0.6)
    assert lifted_predictor_gains(eigs, 1) == predictor_gains(eigs)


def test_attitude_predictor_eigenvalues():
    eigs = GNC.navigation.attitude_eigenvalues
    g = attitude_predictor_gains(eigs)
    assert _same(np.linalg.eigvals(attitude_predictor_error_matrix(g)), eigs)


def test_vertical_law_eigenvalues():
    eigs = GNC.control.vertical_eigenvalues
    assert _same(np.linalg.eigvals(chain2_closed_loop(*chain2_feedback(eigs))), eigs)


@pytest.mark.parametrize("alpha", [0.5 * 9.81 * 4e-4, 9.81 * 4e-4, 2.0 * 9.81 * 4e-4])
def test_horizontal_variable_gains_keep_eigenvalues_for_any_thrust(alpha):
    eigs = GNC.control.horizontal_eigenvalues
    k = chain4_feedback(eigs, alpha)
    assert _same(np.linalg.eigvals(chain4_closed_loop(k, alpha)), eigs)


def test_horizontal_law_matches_the_embedded_model_16():
    """The chain used by the law is exactly the controllable part of (16) with u in the Ω row."""
    alpha = 3.9e-3
    m = horizontal_model(alpha)
    eigs = GNC.control.horizontal_eigenvalues
    k = np.array(chain4_feedback(eigs, alpha))
    A = m.A[:4, :4] - m.B[:4] @ k[None, :]
    assert _same(np.linalg.eigvals(A), eigs)


def test_embedded_models_structure():
    v = vertical_model()
    assert v.observable() and not v.controllable()  # the disturbance state is not controllable
    assert np.allclose(v.step(np.array([1.0, 0.5, 0.1]), 0.2), [1.5, 0.8, 0.1])
    h = horizontal_model(4e-3)
    x = h.step(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), 0.0)
    assert x[1] == pytest.approx(4e-3)  # α q drives the velocity (eq. 16)
    assert spin_model().observable()


@pytest.mark.parametrize("bad", [(1.0, 0.5, 0.5, 0.5), (0.5, 0.5, 0.5), (0.5 + 0.1j, 0.5, 0.5, 0.5)])
def test_bad_eigenvalues_rejected(bad):
    with pytest.raises(PolePlacementError):
        predictor_gains(bad)


def test_predictors_run_the_embedded_models():
    """The scalar predictors (24)-(26) are the embedded models (15)-(16) closed by their noise estimators:
    one step of each equals ``A x + B u + L e (+ M p)`` built from borea_sim.maths.embedded_model."""
    from borea_sim.maths.embedded_model import attitude_model, position_model
    from borea_sim.maths.pole_placement import AttitudePredictorGains, PredictorGains
    from borea_sim.navigation.attitude_predictor import AttitudePredictor
    from borea_sim.navigation.position_predictor import PositionPredictor

    rng = np.random.default_rng(3)
    pg = PredictorGains(beta=0.3, l0=0.4, m0=0.05, m1=0.01)
    pos, m = PositionPredictor(pg), position_model()
    x = np.array([0.7, -0.2, 0.05])
    pos.reset(*x)
    p = 0.0
    for _ in range(20):
        u, y = rng.normal(), rng.normal()
        e = pos.measure(pos.tick, y)
        pos.propagate(u)
        x, p = (m.A @ x + m.B[:, 0] * u + np.array([0.0, pg.l0, 0.0]) * e + np.array([0.0, pg.m0, pg.m1]) * p,
                (1.0 - pg.beta) * p + e)
        np.testing.assert_allclose([pos.state.z, pos.state.v, pos.state.d, pos.state.p], [*x, p], atol=1e-12)
    ag = AttitudePredictorGains(l0=0.5, m0=0.1, m1=0.02)
    att, a = AttitudePredictor(ag), attitude_model()
    x = np.array([0.01, 0.002, 0.0])
    att.reset(*x)
    L = np.array([[0.0, 0.0], [ag.m0, ag.l0], [ag.m1, 0.0]])
    for _ in range(20):
        u, yq, yw = rng.normal(size=3) * 1e-3
        e = np.array(att.measure(yq, yw))
        att.propagate(u)
        x = a.A @ x + a.B[:, 0] * u + L @ e
        np.testing.assert_allclose([att.q, att.w, att.d], x, atol=1e-15)


@pytest.mark.parametrize("n", [1, 5, 10])
def test_velocity_aided_gains_place_the_lifted_eigenvalues(n):
    """(D3): the closed-form gains put the lifted error matrix of the velocity-aided predictor (D1), rebuilt
    step by step from the embedded model, exactly on the requested eigenvalues."""
    from borea_sim.maths.pole_placement import velocity_aided_error_matrix, velocity_aided_gains

    lam_v, lam_z = [0.7408, 0.6065], 0.9
    lz, kv, kd = velocity_aided_gains(lam_v, lam_z, n)
    got = np.sort(np.linalg.eigvals(velocity_aided_error_matrix(lz, kv, kd, n)).real)
    assert got == pytest.approx(np.sort([*lam_v, lam_z]), abs=1e-12)
    with pytest.raises(PolePlacementError):
        velocity_aided_gains([1.01, 0.5], lam_z, n)


def test_velocity_aided_design_follows_the_accuracies():
    """(D4–D6): the position eigenvalue is fast for an RTK fix (mm) and at its floor for a standalone fix
    (metres); the velocity-error σ scales with the Doppler σ and is below the position-only design's."""
    from borea_sim.design.bandwidth import design_for_fix, velocity_aided_design
    from borea_sim.gnc_params import load_gnc

    nav = load_gnc().navigation
    eig, w_min = tuple(nav.velocity_aided_eigenvalues), nav.velocity_aided_min_position_rad_s
    rtk = velocity_aided_design(eig, 5, 0.02, 0.0093, 0.042, w_min)
    gnss = velocity_aided_design(eig, 5, 0.02, 2.12, 0.042, w_min)
    assert rtk.position_eigenvalue < 0.9 < gnss.position_eigenvalue
    assert gnss.position_eigenvalue == pytest.approx(np.exp(-w_min * 0.1))
    assert velocity_aided_design(eig, 5, 0.02, 2.12, 0.084, w_min).velocity_error_std_m_s == pytest.approx(
        2.0 * gnss.velocity_error_std_m_s)
    position_only = design_for_fix(tuple(nav.horizontal_eigenvalues), 5, 0.02, 2.12,
                                   nav.max_velocity_error_std_m_s)
    assert gnss.velocity_error_std_m_s < 0.1 * position_only.velocity_error_std_m_s
