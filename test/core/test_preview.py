"""Preview control: the LQ recursion against the stacked least-squares solution, the Kalman filter
against the batch least-squares estimate, the delayed maps against the plant, and the targets."""

import numpy as np
import pytest

from movingmass_ros.core.beam import BeamModel, Load
from movingmass_ros.core.delayed import delayed_maps
from movingmass_ros.core.kalman import LoadKalmanFilter
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.preview import PreviewDesign, _augment
from movingmass_ros.core.simulate import Belief, simulate


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


def test_the_riccati_gains_give_the_stacked_least_squares_optimum_feedforward_included(cfg, design):
    """Over a 24-tick horizon with a load entering: u_j = -K_j xi_j equals the input sequence that
    minimises the same cost written as one least-squares problem in (u_0 .. u_23), the rate term
    r_d (u_j - u_{j-1})^2 as rows of differences (u_{-1} the voltage before the horizon)."""
    assert design.r_rate > 0.0                     # the cross term of the recursion is exercised
    load = Load(0.5, 0.55, 0.1)
    t = 0.05 + cfg.controller.period_s * np.arange(24)
    maps = design.maps([load], t)
    gains = design.riccati(maps)
    A, B = _augment(maps)
    J, D = B.shape
    N = design.model.n_states
    Q = np.zeros((D, D))
    Q[:N, :N] = design.Q
    F = np.zeros((D, D))
    F[:N + 1, :N + 1] = design.P_empty
    xi0 = np.zeros(D)
    xi0[-1] = 1.0                                  # at rest: what the gains do is the feedforward
    xi0[0] = -2e-4                                 # and a small initial deflection of mode 1
    xi0[N] = 0.3                                   # and a voltage before the horizon (V)
    # xi_j = S_j xi0 + sum_i T_ji u_i
    S, T = [np.eye(D)], [np.zeros((D, J))]
    for j in range(J):
        S.append(A[j] @ S[-1])
        Tj = A[j] @ T[-1]
        Tj[:, j] += B[j]
        T.append(Tj)
    # cost = sum_j |Q^1/2 xi_j|^2 + r u_j^2 + |F^1/2 xi_J|^2, as one least-squares problem in u
    rows, rhs = [], []
    for j in range(J + 1):
        W = np.linalg.cholesky(F + 1e-30 * np.eye(D) if j == J else Q + 1e-30 * np.eye(D)).T
        rows.append(W @ T[j])
        rhs.append(-W @ S[j] @ xi0)
    rows.append(np.sqrt(design.r) * np.eye(J))
    rhs.append(np.zeros(J))
    rows.append(np.sqrt(design.r_rate) * (np.eye(J) - np.eye(J, k=-1)))
    rhs.append(np.sqrt(design.r_rate) * np.eye(J)[:, 0] * xi0[N])
    u_ls = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    xi, u_lq = xi0.copy(), []
    for j in range(J):
        u_lq.append(-gains[j] @ xi)
        xi = A[j] @ xi + B[j] * u_lq[-1]
    np.testing.assert_allclose(u_lq, u_ls, rtol=1e-6, atol=1e-9 * np.abs(u_ls).max())
    assert np.abs(u_ls).max() > 0.1                 # a real feedforward (V), not a trivial zero


def test_the_kalman_filter_gives_the_batch_least_squares_estimate(cfg, design):
    """The filter's estimate at the last tick equals the minimiser of the batch cost (prior, process
    noise on the velocities and modal forces, measurement noise) over the same 30 samples."""
    kf = LoadKalmanFilter(cfg)
    n, N = kf.n, kf.N
    load = Load(0.4, 0.6, 0.02)
    t = cfg.controller.period_s * np.arange(30)
    maps = design.maps([load], t)
    rng = np.random.default_rng(3)
    u = rng.normal(0.0, 0.5, t.size)
    y = rng.normal(0.0, 1e-4, (t.size, 3))
    valid = np.ones((t.size, 3), dtype=bool)
    valid[7, 1] = False                             # a sensor missing in one sample
    for k in range(t.size):
        if k > 0:
            kf.predict(maps, u[k - 2] if k > 1 else 0.0, u[k - 1], k - 1)
        kf.update(y[k], valid[k])
    # the batch problem in theta = [chi_0, w_0 .. w_{K-2}], w_k on qdot and delta only
    D = N + n
    noisy = np.r_[n:2 * n, N:D]
    P0 = LoadKalmanFilter(cfg).P
    sig = np.sqrt(np.diag(kf.Qn)[noisy])
    K = t.size
    dim = D + (K - 1) * noisy.size
    Fm = [np.block([[maps.Phi[k], maps.E[k]], [np.zeros((n, N)), np.eye(n)]]) for k in range(K)]
    Lchi = [np.hstack([np.eye(D), np.zeros((D, dim - D))])]
    c = [np.zeros(D)]
    for k in range(K - 1):
        drive = np.zeros(D)
        drive[:N] = maps.G0[k] * (u[k - 1] if k > 0 else 0.0) + maps.G1[k] * u[k] + maps.g[k]
        L = Fm[k] @ Lchi[-1]
        L[noisy, D + k * noisy.size + np.arange(noisy.size)] += 1.0
        Lchi.append(L)
        c.append(Fm[k] @ c[-1] + drive)
    rows = [np.hstack([np.diag(1 / np.sqrt(np.diag(P0))), np.zeros((D, dim - D))]),
            np.hstack([np.zeros(((K - 1) * noisy.size, D)), np.diag(np.tile(1 / sig, K - 1))])]
    rhs = [np.zeros(D), np.zeros((K - 1) * noisy.size)]
    for k in range(K):
        C = kf.C[valid[k]]
        rows.append(C @ Lchi[k] / np.sqrt(kf.R))
        rhs.append((y[k][valid[k]] - C @ c[k]) / np.sqrt(kf.R))
    theta = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
    chi_batch = Lchi[-1] @ theta + c[-1]
    scale = np.abs(chi_batch) + np.sqrt(np.diag(kf.P))
    assert np.all(np.abs(kf.chi - chi_batch) <= 1e-6 * scale)


def test_the_design_maps_with_delay_agree_with_the_plants_two_part_ticks(cfg):
    """core.delayed composes its own pieces; core.plant builds the two parts with core.ltv: the same maps."""
    c = cfg.updated({'simulation.n_modes': 3})
    load = Load(0.509, 0.55, 0.2)
    sc = Scenario((load,), 1.5)
    plant = SampledPlant(c, sc)
    model = BeamModel.truth_model(c)
    maps = delayed_maps(model, [load], plant.t, c.controller.period_s, c.controller.delay_s, c.simulation.max_step_s)
    rng = np.random.default_rng(0)
    for k in (0, 20, 40, 60, 99):
        x = rng.normal(0, 1e-3, model.n_states)
        u_prev, u = rng.normal(0, 1, 2)
        direct = maps.Phi[k] @ x + maps.G0[k] * u_prev + maps.G1[k] * u + maps.g[k]
        np.testing.assert_allclose(plant.step(k, x, u, u_prev), direct, rtol=1e-9, atol=1e-12)
    # a constant voltage makes the delay irrelevant: the plant without delay gives the same tick
    undelayed = SampledPlant(c.updated({'controller.delay_s': 0.0}), sc)
    x = rng.normal(0, 1e-3, model.n_states)
    np.testing.assert_allclose(plant.step(40, x, 1.3, 1.3), undelayed.step(40, x, 1.3), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(('mass', 'speed', 'belief', 'beta'), [
    (0.509, 0.3, Belief(0.8, 1.05), 1.0),         # the hardest belief corner of the sweep
    (0.261, 0.55, Belief(1.0, 1.0), 0.8),         # the actuator 20 % weaker than the model
], ids=['0.509kg-0.3mps-belief-0.8m-1.05v', '0.261kg-0.55mps-beta-0.8'])
def test_preview_meets_the_targets(cfg, design, mass, speed, belief, beta):
    """8-mode truth, 1 um noise, 5 ms delay: <= 10 % of no control at 0.25 m, <= 25 % at every sensor,
    <= 35 % over the beam, |u| <= 3.2 V without saturation, the beam at rest 1 s after exit."""
    assert cfg.controller.delay_s == 0.005 and cfg.simulation.n_modes == 8
    sc = Scenario.single(cfg, mass, speed)
    truth = SampledPlant(cfg.updated({'shaker.input_gain': beta * cfg.shaker.input_gain}), sc)
    none = simulate(cfg, sc, 'none', plant=truth, noise_m=1e-6).metrics()
    run = simulate(cfg, sc, 'preview', plant=truth, noise_m=1e-6, belief=belief, preview=design)
    got = run.metrics()
    pct = {x: 100 * got['peak_deflection_truth'][x] / none['peak_deflection_truth'][x]
           for x in ('0.15', '0.25', '0.35')}
    assert pct['0.25'] <= 10.0, pct
    assert max(pct.values()) <= 25.0, pct
    assert 100 * got['peak_deflection_beam'] / none['peak_deflection_beam'] <= 35.0
    assert got['peak_voltage'] <= 3.2 and got['saturation_time'] == 0.0
    exit_s = sc.loads[0].exit_s(cfg.beam.length_m)
    assert np.abs(run.w_true[run.t > exit_s + 0.9]).max() <= 0.01 * none['peak_deflection_truth']['0.25']


def test_the_voltage_weights_weigh_force_so_a_weaker_shaker_gets_the_same_loop_at_more_voltage(cfg):
    """Designed on a shaker half as strong (its model exact: the rig identified), 0.261 kg at 0.6 m/s: the
    deflections are the nominal design's and the voltage twice its (before, the weights set for the nominal
    shaker held it back: 19.0 % at 0.25 m at 2.20 V)."""
    from movingmass_ros.core.plant import Scenario
    from movingmass_ros.core.simulate import simulate

    half = cfg.updated({'shaker.force_constant': 0.5 * cfg.shaker.force_constant})
    runs = {}
    for name, c in (('nominal', cfg), ('half', half)):
        scenario = Scenario.single(c, 0.261, 0.6)
        none = simulate(c, scenario, 'none', noise_m=1e-6, seed=1).metrics()['peak_deflection_truth']
        got = simulate(c, scenario, 'preview', noise_m=1e-6, seed=1).metrics()
        runs[name] = (100 * got['peak_deflection_truth']['0.25'] / none['0.25'], got['peak_voltage'])
    (pct, volts), (pct_half, volts_half) = runs['nominal'], runs['half']
    assert pct_half <= 10.0 and abs(pct_half - pct) < 0.5, runs
    assert volts_half == pytest.approx(2 * volts, rel=0.05), runs
