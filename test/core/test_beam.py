"""Beam model against beam theory and an independent moving-mass formulation."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from movingmass_ros.core.beam import BeamModel, Load, event_times
from movingmass_ros.core.ltv import sampled_maps


def _bare(cfg, n):
    """The beam without the shaker's spring and damper."""
    return BeamModel(cfg.beam, replace(cfg.shaker, stiffness_n_m=0.0, damping_n_s_m=0.0), n)


def test_modal_integrals_are_the_analytic_ones(cfg):
    model = BeamModel(cfg.beam, cfg.shaker, 6)
    L, rhoA, EI = cfg.beam.length_m, cfg.beam.mass_per_length_kg_m, cfg.beam.flexural_rigidity_n_m2
    i = np.arange(1, 7)
    np.testing.assert_allclose(model.M, np.diag(np.full(6, rhoA * L / 2)), atol=1e-13)
    K_exact = np.diag(EI * (i * np.pi / L) ** 4 * L / 2)
    np.testing.assert_allclose(model.K, K_exact, rtol=1e-12, atol=1e-14 * K_exact.max())


def test_natural_frequencies_without_shaker(cfg):
    model = _bare(cfg, 5)
    L, rhoA, EI = cfg.beam.length_m, cfg.beam.mass_per_length_kg_m, cfg.beam.flexural_rigidity_n_m2
    exact = (np.arange(1, 6) * np.pi / L) ** 2 * np.sqrt(EI / rhoA)
    np.testing.assert_allclose(model.natural_frequencies(with_shaker=False), exact, rtol=1e-12)
    assert exact[0] / (2 * np.pi) == pytest.approx(20.39, abs=0.01)  # Hz, the rig's first mode


def _spring_supported_frequencies(L, a, EI, rhoA, k, count):
    """Exact frequencies of a simply supported beam on a point spring at a (transfer conditions)."""
    b = L - a

    def det(beta):
        s1, c1, sh1, ch1 = np.sin(beta * a), np.cos(beta * a), np.sinh(beta * a), np.cosh(beta * a)
        s2, c2, sh2, ch2 = np.sin(beta * b), np.cos(beta * b), np.sinh(beta * b), np.cosh(beta * b)
        M = np.array([
            [s1, sh1, -s2, -sh2],                                     # w continuous
            [c1, ch1, c2, ch2],                                       # w' continuous
            [-s1, sh1, s2, -sh2],                                     # w'' continuous
            [EI * beta**3 * c1 + k * s1, -EI * beta**3 * ch1 + k * sh1,
             EI * beta**3 * c2, -EI * beta**3 * ch2],                 # EI (w2''' - w1''') = -k w(a)
        ])
        return np.linalg.det(M) / (np.cosh(beta * L) * max(1.0, EI * beta**3))

    grid = np.linspace(0.3 * np.pi / L, (count + 0.6) * np.pi / L, 20000)
    vals = [det(g) for g in grid]
    roots = [brentq(det, grid[i], grid[i + 1]) for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0]
    return np.array(roots[:count]) ** 2 * np.sqrt(EI / rhoA)


def test_natural_frequencies_with_shaker_spring_converge_to_exact_beam(cfg):
    L, rhoA, EI = cfg.beam.length_m, cfg.beam.mass_per_length_kg_m, cfg.beam.flexural_rigidity_n_m2
    a, k = cfg.shaker.position_m, cfg.shaker.stiffness_n_m
    exact = _spring_supported_frequencies(L, a, EI, rhoA, k, 3)
    model = BeamModel(cfg.beam, replace(cfg.shaker, damping_n_s_m=0.0), 60)
    np.testing.assert_allclose(model.natural_frequencies()[:3], exact, rtol=2e-3)
    assert exact[0] > (np.pi / L) ** 2 * np.sqrt(EI / rhoA) * 1.05  # the spring stiffens mode 1 noticeably


def _influence(x, a, L, EI):
    """Static deflection at x under a unit upward point force at a (beam theory)."""
    if x > a:
        x, a = L - x, L - a
    b = L - a
    return b * x * (L**2 - b**2 - x**2) / (6 * L * EI)


@pytest.mark.parametrize('with_spring', [False, True])
def test_static_deflection_under_a_point_load(cfg, with_spring):
    n, P, a = 60, 9.81 * 0.509, 0.27
    L, EI = cfg.beam.length_m, cfg.beam.flexural_rigidity_n_m2
    model = BeamModel(cfg.beam, cfg.shaker, n) if with_spring else _bare(cfg, n)
    K = model.K + (model.K_a if with_spring else 0.0)
    q = np.linalg.solve(K, -P * model.psi(a))
    x = np.array([0.15, 0.25, 0.35, 0.5])
    expected = np.array([-P * _influence(xi, a, L, EI) for xi in x])
    if with_spring:
        k, xa = cfg.shaker.stiffness_n_m, cfg.shaker.position_m
        w_a = -P * _influence(xa, a, L, EI) / (1 + k * _influence(xa, xa, L, EI))
        expected = expected - np.array([_influence(xi, xa, L, EI) for xi in x]) * k * w_a
    np.testing.assert_allclose(model.psi(x) @ q, expected, rtol=2e-4)


def test_loads_off_the_beam_contribute_nothing(cfg):
    model = BeamModel(cfg.beam, cfg.shaker, 3)
    load = Load(0.5, 0.5, 1.0)
    A_off, b_off = model.state_matrices([load], np.array([0.5, 3.0]))
    np.testing.assert_allclose(A_off, np.broadcast_to(model.unloaded_A(), A_off.shape))
    assert not b_off.any()
    # ... and the matrices are continuous at entry and exit, where psi vanishes
    eps = 1e-9
    A_in = model.state_matrices([load], np.array([1.0 + eps, load.exit_s(0.6) - eps]))[0]
    np.testing.assert_allclose(A_in, A_off, atol=1e-4)


def _penalty_contact(model, load, t_end, k_contact):
    """The moving mass as its own degree of freedom on a stiff contact spring: no dM, dD, dK terms.
    The contact is critically damped (on the relative velocity y' - d/dt(psi^T q)): undamped it rings at
    sqrt(k/m) = 2e4 rad/s for the whole passage and the solver must follow it (30 s here; damped 8 s, and
    the two references agree to 8e-9 of the peak: the damper acts only on the relative motion, which
    vanishes in the permanent-contact limit)."""
    n, m, v, g = model.n, load.mass_kg, load.speed_m_s, model.beam.gravity_m_s2
    c_contact = 2.0 * np.sqrt(k_contact * m)
    Minv = np.linalg.inv(model.M)
    Kb, Db = model.K + model.K_a, model.D + model.D_a

    def rhs(t, s):
        q, qd, y, yd = s[:n], s[n:2 * n], s[2 * n], s[2 * n + 1]
        x = load.position(t)
        on = 0 <= x <= model.length
        psi, dpsi = (model.psi(x), model.dpsi(x)) if on else (np.zeros(n), np.zeros(n))
        # contact force on the beam, up when the mass sits below the beam line (spring and damper)
        f = k_contact * (y - psi @ q) + c_contact * (yd - psi @ qd - v * dpsi @ q)
        qdd = Minv @ (-Kb @ q - Db @ qd + psi * f)
        ydd = -g - f / m
        return np.concatenate([qd, qdd, [yd, ydd]])

    s0 = np.zeros(2 * n + 2)
    s0[2 * n] = -m * g / k_contact  # resting on the contact spring
    return solve_ivp(rhs, (load.entry_s, t_end), s0, method='Radau', rtol=1e-9, atol=1e-12, dense_output=True)


def test_moving_mass_terms_match_an_independent_contact_model(cfg):
    """dD = 2 m v psi psi'^T and dK = m v^2 psi psi''^T (lost in the paper's text) are what a mass
    kept on the beam by a stiff contact spring produces: the permanent-contact model with them matches
    the penalty model, and dropping either term makes it visibly worse."""
    model = BeamModel(cfg.beam, cfg.shaker, 3)
    load = Load(0.509, 2.0, 0.0)
    t = np.linspace(0.0, load.exit_s(0.6), 61)[1:]
    ref = _penalty_contact(model, load, t[-1], 2e8).sol(t)[:3].T

    def ours(drop=None):
        orig = model.load_matrices

        def patched(loads, ts):
            Mt, Dt, Kt, f = orig(loads, ts)
            if drop == 'dD':
                Dt = np.broadcast_to(model.D + model.D_a, Dt.shape)
            if drop == 'dK':
                Kt = np.broadcast_to(model.K + model.K_a, Kt.shape)
            return Mt, Dt, Kt, f

        model.load_matrices = patched
        try:
            grid = np.concatenate([[0.0], t])
            maps = sampled_maps(lambda s: model.state_matrices([load], s), model.B, grid[:-1], grid[1:], 1e-4,
                                event_times([load], 0.6))
            x, out = np.zeros(model.n_states), []
            for k in range(t.size):
                x = maps.Phi[k] @ x + maps.g[k]
                out.append(x[:3])
            return np.array(out)
        finally:
            model.load_matrices = orig

    scale = np.abs(ref).max()
    err = np.abs(ours() - ref).max() / scale
    err_no_dD = np.abs(ours('dD') - ref).max() / scale
    err_no_dK = np.abs(ours('dK') - ref).max() / scale
    # measured: 2.3e-7 with both terms, 1.7e-2 without dD, 2.0e-2 without dK
    assert err < 1e-5
    assert err < 0.01 * err_no_dD and err < 0.01 * err_no_dK, (err, err_no_dD, err_no_dK)
