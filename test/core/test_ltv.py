"""The sampled maps of the time-varying plant against analytic and independent solutions."""

from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from movingmass_ros.core.beam import BeamModel, Load, event_times
from movingmass_ros.core.ltv import sampled_maps, split_pieces


def _maps(model, loads, t0, t1, step):
    return sampled_maps(lambda t: model.state_matrices(loads, t), model.B, t0, t1, step,
                        event_times(loads, model.length))


def test_pieces_respect_breaks_and_step():
    a, b, owner = split_pieces(np.array([0.0, 0.015]), np.array([0.015, 0.030]), 0.004, np.array([0.01]))
    assert np.all(b - a <= 0.004 + 1e-15)
    assert 0.01 in a and 0.01 in b
    np.testing.assert_array_equal(np.bincount(owner), [5, 4])  # [0, 0.01] in 3, [0.01, 0.015] in 2; then 4


def test_time_invariant_maps_are_the_zero_order_hold(cfg):
    model = BeamModel(cfg.beam, cfg.shaker, 3)
    A, B, T = model.unloaded_A(), model.B, 0.015
    maps = _maps(model, (), np.array([0.0]), np.array([T]), 0.001)
    aug = np.zeros((8, 8))
    aug[:7, :7], aug[:7, 7] = A, B
    E = expm(aug * T)
    np.testing.assert_allclose(maps.Phi[0], E[:7, :7], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(maps.Gamma[0], E[:7, 7], rtol=1e-10, atol=1e-14)


def test_moving_force_matches_fryba(cfg):
    """A mass too light to matter carrying a constant force F: the undamped modal response is Fryba's
    closed form q_i = -2F/(rho A L) / (w_i^2 - W_i^2) (sin W_i t - W_i / w_i sin w_i t), W_i = i pi v / L."""
    F, v = 5.0, 0.7
    beam = replace(cfg.beam, damping_ratio=0.0, gravity_m_s2=F / 1e-9)
    shaker = replace(cfg.shaker, stiffness_n_m=0.0, damping_n_s_m=0.0, powered=False, passive_stiffness_n_m=0.0)
    model = BeamModel(beam, shaker, 4)
    load = Load(1e-9, v, 0.0)
    t = np.linspace(0.0, load.exit_s(beam.length_m), 201)
    maps = _maps(model, (load,), t[:-1], t[1:], 0.001)
    x, q = np.zeros(model.n_states), [np.zeros(4)]
    for k in range(t.size - 1):
        x = maps.Phi[k] @ x + maps.g[k]
        q.append(x[:4])
    i = np.arange(1, 5)
    w = (i * np.pi / beam.length_m) ** 2 * np.sqrt(beam.flexural_rigidity_n_m2 / beam.mass_per_length_kg_m)
    W = i * np.pi * v / beam.length_m
    tt = t[:, None]
    amplitude = -2 * F / (beam.mass_per_length_kg_m * beam.length_m) / (w**2 - W**2)
    exact = amplitude * (np.sin(W * tt) - W / w * np.sin(w * tt))
    np.testing.assert_allclose(np.array(q), exact, atol=1e-6 * np.abs(exact).max())


def test_loaded_maps_converge_to_a_tight_ode_solution(cfg):
    """Piece exponentials vs a tight explicit Runge-Kutta solve of the same time-varying system, input held
    per tick."""
    model = BeamModel(cfg.beam, cfg.shaker, 3)
    load = Load(0.509, 0.55, 0.0)
    T, K = 0.015, 20
    t0 = 0.3 + T * np.arange(K)
    u = np.where(np.arange(K) % 5 < 2, 1.0, -0.5)
    maps = _maps(model, (load,), t0, t0 + T, 0.001)

    def rhs(t, x, k):
        A, b = model.state_matrices((load,), np.array([t]))
        return A[0] @ x + model.B * u[k] + b[0]

    x = ref = np.zeros(model.n_states)
    worst = 0.0
    for k in range(K):   # DOP853 (explicit, 8th order): Radau to 4e-14 on a tick here, in 1/20 of the time
        ref = solve_ivp(rhs, (t0[k], t0[k] + T), ref, method='DOP853', rtol=1e-11, atol=1e-15, args=(k,)).y[:, -1]
        x = maps.Phi[k] @ x + maps.Gamma[k] * u[k] + maps.g[k]
        worst = max(worst, np.abs(x[:3] - ref[:3]).max())
    assert worst < 1e-4 * np.abs(ref[:3]).max() + 1e-12  # measured 6e-5 at 1 ms pieces (docs/model.md)
