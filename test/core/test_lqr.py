"""Time-invariant LQR and the exact sampled cost against independent computations."""

import control
import numpy as np
import pytest
from scipy.linalg import expm

from movingmass_ros.core.design import Design, pieces_per_period
from movingmass_ros.core.lqr import dlqr, lqr, riccati_step, sampled_cost


@pytest.fixture
def design(cfg):
    return Design(cfg.updated({'controller.design': 'continuous'}))


def test_continuous_gain_equals_python_control(design):
    ours = lqr(design.model.unloaded_A(), design.B, design.Q, design.R)
    K, S, _E = control.lqr(design.model.unloaded_A(), design.B[:, None], design.Q, design.R)
    np.testing.assert_allclose(ours.K, np.asarray(K).ravel(), rtol=1e-8)
    np.testing.assert_allclose(ours.P, S, rtol=1e-8, atol=1e-12 * np.abs(S).max())
    assert np.all(ours.E.real < 0)


def test_scalar_integrator_closed_form():
    """dx/dt = u, J = int q x^2 + r u^2: P = sqrt(q r), K = sqrt(q / r)."""
    res = lqr(np.zeros((1, 1)), np.ones(1), np.array([[4.0]]), 0.25)
    assert res.P[0, 0] == pytest.approx(1.0) and res.K[0] == pytest.approx(4.0)


def test_sampled_cost_matches_quadrature(design):
    A, B, Q, R, T = design.model.unloaded_A(), design.B, design.Q, design.R, 0.015
    sc = sampled_cost(lambda t: np.broadcast_to(A, (np.size(t), *A.shape)), B, Q, R, 0.0, T, pieces_per_period(T))
    N = B.size
    Axi = np.zeros((N + 1, N + 1))
    Axi[:N, :N], Axi[:N, N] = A, B
    Wc = np.zeros((N + 1, N + 1))
    Wc[:N, :N], Wc[N, N] = Q, R
    s = np.linspace(0.0, T, 30001)
    E = expm(Axi * s[1] - Axi * s[0])
    Es, W = np.eye(N + 1), np.zeros((N + 1, N + 1))
    vals = []
    for _ in s:
        vals.append(Es.T @ Wc @ Es)
        Es = E @ Es
    W = np.trapezoid(np.array(vals), s, axis=0)
    E_T = expm(Axi * T)
    np.testing.assert_allclose(sc.Phi, E_T[:N, :N], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sc.Gamma, E_T[:N, N], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(sc.Wxx, W[:N, :N], rtol=1e-6, atol=1e-8 * np.abs(W).max())
    np.testing.assert_allclose(sc.Wxu, W[:N, N], rtol=1e-6, atol=1e-8 * np.abs(W).max())
    assert sc.Wuu == pytest.approx(W[N, N], rel=1e-6)


def test_sampled_gain_equals_python_control_dlqr_with_cross_term(design):
    A, T = design.model.unloaded_A(), 0.015
    sc = sampled_cost(lambda t: np.broadcast_to(A, (np.size(t), *A.shape)), design.B, design.Q, design.R, 0.0, T,
                      pieces_per_period(T))
    ours = dlqr(sc)
    K, _S, _E = control.dlqr(sc.Phi, sc.Gamma[:, None], sc.Wxx, np.array([[sc.Wuu]]), sc.Wxu[:, None])
    np.testing.assert_allclose(ours.K, np.asarray(K).ravel(), rtol=1e-6, atol=1e-9 * np.abs(ours.K).max())
    assert np.abs(ours.E).max() < 1.0
    # ... and the finite-horizon recursion, run long enough, settles on it
    P = np.zeros_like(ours.P)
    for _ in range(400):
        Kf, P = riccati_step(sc, P)
    np.testing.assert_allclose(Kf, ours.K, rtol=1e-8, atol=1e-10 * np.abs(ours.K).max())
