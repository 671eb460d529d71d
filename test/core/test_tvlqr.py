"""Time-varying LQR: the Riccati sweep against a tight ODE solve, and its limits."""

import numpy as np
from scipy.integrate import solve_ivp

from movingmass_ros.core.beam import Load
from movingmass_ros.core.design import Design, pieces_per_period
from movingmass_ros.core.lqr import dlqr, lqr, riccati_step, sampled_cost
from movingmass_ros.core.tvlqr import riccati_continuous, riccati_discrete


def _const(A):
    return lambda t: np.broadcast_to(A, (np.size(t), *A.shape))


def test_continuous_sweep_matches_a_tight_reference_solve(cfg):
    """Relative gain error <= 1e-6 against LSODA at rtol 1e-12 on the Riccati ODE itself (x coordinates)."""
    d = Design(cfg.updated({'controller.design': 'continuous'}))
    w, N = d.weights(), d.model.n_states
    load = (Load(0.509, 1.0, 0.0),)
    t_f = 0.6
    S = np.outer(d.B, d.B) / w.R

    def rhs(t, p):
        P = p.reshape(N, N)
        A = d.model.state_matrices(load, np.array([t]))[0][0]
        return (-(A.T @ P + P @ A - P @ S @ P + w.Q)).ravel()

    tau = np.linspace(0.0, 1.0, cfg.controller.schedule_points)
    check = tau[::20]
    sol = solve_ivp(rhs, (t_f, 0.0), w.F.ravel(), method='LSODA', rtol=1e-12, atol=1e-16, t_eval=check[::-1] * t_f)
    K_ref = (d.B @ sol.y.T[::-1].reshape(-1, N, N)) / w.R
    K = d.tv(0.509, 1.0, tau)[::20]
    err = np.abs(K - K_ref).max(axis=0) / np.abs(K_ref).max(axis=0)
    assert err.max() <= 1e-6, err


def test_time_varying_gain_tends_to_the_are_gain_far_from_tf(cfg):
    d = Design(cfg.updated({'controller.design': 'continuous'}))
    A0 = d.model.unloaded_A()
    t = np.linspace(0.0, 3.0, 3001)
    gain = riccati_continuous(_const(A0), d.B, lambda s: np.broadcast_to(d.Q, (np.size(s), *d.Q.shape)), d.R, d.Q, t)
    ref = lqr(A0, d.B, d.Q, d.R).K
    np.testing.assert_allclose(gain.K[0], ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())
    assert np.abs(gain.K[-1] - d.B @ d.Q / d.R).max() < 1e-12  # k(t_f) = R^-1 B^T F


def test_discrete_finite_horizon_tends_to_the_dare_gain(cfg):
    d = Design(cfg)
    A0 = d.model.unloaded_A()
    T = cfg.controller.period_s
    gain = riccati_discrete(_const(A0), d.B, d.Q, d.R, d.Q, 2.0, T, pieces_per_period(T))
    ref = dlqr(sampled_cost(_const(A0), d.B, d.Q, d.R, 0.0, T, pieces_per_period(T))).K
    np.testing.assert_allclose(gain.K[0], ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_last_partial_period_is_the_exact_one_step_problem(cfg):
    """A period starting 6 ms before t_f: hold and cost end at t_f, then the terminal weight."""
    d = Design(cfg)
    load = (Load(0.509, 0.55, 0.0),)
    t_f, T, m = 0.6 / 0.55, cfg.controller.period_s, pieces_per_period(cfg.controller.period_s)
    A_fn = lambda t: d.model.state_matrices(load, t)[0]  # noqa: E731
    gain = riccati_discrete(A_fn, d.B, d.Q, d.R, d.Q, t_f, T, m)
    h = T / m
    j = round(0.006 / h)
    start = t_f - j * h
    one_step = sampled_cost(A_fn, d.B, d.Q, d.R, start, j * h, j)
    K_ref, _ = riccati_step(one_step, d.Q)
    i = int(np.argmin(np.abs(gain.t - start)))
    np.testing.assert_allclose(gain.K[i], K_ref, rtol=1e-9, atol=1e-12 * np.abs(K_ref).max())


def test_discrete_gains_converge_to_continuous_as_the_period_shrinks(cfg):
    """The sampled optimum approaches the continuous one once the period is short against the fastest
    time scale of the optimal loop. With the paper's R that is the Hamiltonian's ~1e5 1/s: only periods
    of microseconds get close, which is why the 15 ms designs differ so much (docs/model.md)."""
    k_cont = Design(cfg.updated({'controller.design': 'continuous'})).ti().K
    errors = []
    for T in (1e-4, 1e-5, 2e-6):
        k = Design(cfg.updated({'controller.period_s': T, 'simulation.max_step_s': min(T, 0.001),
                                'controller.delay_s': 0.0})).ti().K
        errors.append(np.abs(k - k_cont).max() / np.abs(k_cont).max())
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.15, errors  # first order in T: 0.82, 0.33, 0.09

    # Time-varying, where the fast scale is alpha = 1e4 1/s (no z weight): 0.5 ms .. 30 us periods.
    slow = cfg.updated({'controller.z_weight': 0.0})
    tau = np.linspace(0.0, 1.0, 301)
    inner = slice(0, 270)  # the terminal layer is resolved only as T -> 0
    cont = Design(slow.updated({'controller.design': 'continuous'})).tv(0.509, 2.0, tau)[inner]
    errors = []
    for T in (5e-4, 1.25e-4, 3.125e-5):
        d = Design(slow.updated({'controller.period_s': T, 'simulation.max_step_s': T, 'controller.delay_s': 0.0}))
        errors.append(np.abs(d.tv(0.509, 2.0, tau)[inner] - cont).max() / np.abs(cont).max())
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.3 * errors[0], errors


def test_terminal_weight_makes_the_continuous_gain_rise_before_tf(cfg):
    """F = Q: in the last 20-30 ms the continuous gain rises far above its value on the passage;
    the sampled design's gain for the same instants stays bounded."""
    tau = np.linspace(0.0, 1.0, cfg.controller.schedule_points)
    t = tau * 0.6 / 0.55
    mask = Design(cfg).mask
    cont = Design(cfg.updated({'controller.design': 'continuous'})).tv(0.509, 0.55, tau) * mask
    disc = Design(cfg).tv(0.509, 0.55, tau) * mask
    end = t > t[-1] - 0.03
    mid = (t > 0.2) & (t < t[-1] - 0.1)
    rise = np.abs(cont[end, 0]).max() / np.abs(cont[mid, 0]).max()
    assert rise > 5.0, rise  # measured ~30x on k1 (docs/model.md)
    assert np.abs(disc[end, 0]).max() / np.abs(disc[mid, 0]).max() < rise / 3
