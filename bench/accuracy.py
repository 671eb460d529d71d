"""Accuracy of the numerics, as reported in docs/model.md: `python bench/accuracy.py` (about 2 minutes).

1. The truth plant's piece exponentials (commutator-free Magnus, 8 modes) against the same method at
   a 0.1 ms step, for several steps: error of the deflection at the sensors and cost per simulated second.
2. The continuous Riccati sweep against LSODA (rtol 1e-12) on the Riccati ODE itself: gain error and time.
3. Time-stretching (paper Fig. 16): k1 of the schedule (grid speed 0.55 m/s) stretched to v, against
   k1 designed for v, both designs.
Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from movingmass_ros import params
from movingmass_ros.core.beam import Load
from movingmass_ros.core.design import Design
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.schedule import GainSchedule


def _plant_trace(cfg: params.RigConfig, scenario: Scenario, step: float) -> tuple[np.ndarray, float]:
    """Sensor deflections of a run with a switching input, and the map cost per simulated second."""
    u = np.where(np.arange(400) % 7 < 3, 1.0, -0.5)
    c = cfg.updated({'simulation.max_step_s': step})
    t0 = time.perf_counter()
    plant = SampledPlant(c, scenario)
    dt = time.perf_counter() - t0
    x, out = np.zeros(plant.model.n_states), []
    for k in range(plant.n_ticks):
        x = plant.step(k, x, u[k % u.size], u[(k - 1) % u.size] if k > 0 else 0.0)
        out.append(plant.C_sensors @ x)
    return np.array(out), dt / scenario.duration_s


def plant_convergence(cfg: params.RigConfig) -> None:
    print('### Truth plant: step of the piece exponentials (8 modes, 0.509 kg, input switching every tick)\n')
    print('| v (m/s) | step (ms) | max error / peak deflection | time per simulated second (s) |')
    print('|---:|---:|---:|---:|')
    for v in (0.3, 1.0):
        scenario = Scenario.single(cfg, 0.509, v)
        ref, _ = _plant_trace(cfg, scenario, 0.0001)
        for step in (0.005, 0.003, 0.0015, 0.001, 0.0005):
            w, cost = _plant_trace(cfg, scenario, step)
            print(f'| {v} | {step * 1e3:g} | {np.abs(w - ref).max() / np.abs(ref).max():.1e} | {cost:.3f} |')
    print()


def riccati_ivp(d: Design, load: tuple[Load, ...], t_f: float, tau: np.ndarray, method: str = 'LSODA',
                rtol: float = 1e-12, atol: float = 1e-16) -> tuple[np.ndarray, float]:
    """Gains from solve_ivp on the Riccati ODE in x coordinates at the normalised times ``tau``, and the
    seconds it took (NaN gains when the solver fails)."""
    w, N = d.weights(), d.model.n_states
    S = np.outer(d.B, d.B) / w.R

    def rhs(t: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(N, N)
        A = d.model.state_matrices(load, np.array([t]))[0][0]
        return (-(A.T @ P + P @ A - P @ S @ P + w.Q)).ravel()

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (t_f, 0.0), w.F.ravel(), method=method, rtol=rtol, atol=atol, t_eval=tau[::-1] * t_f)
    dt = time.perf_counter() - t0
    if sol.status != 0:
        return np.full((tau.size, N), np.nan), dt
    return (d.B @ sol.y.T[::-1].reshape(-1, N, N)) / w.R, dt


def riccati_accuracy(cfg: params.RigConfig) -> None:
    print('### Continuous Riccati sweep against LSODA (rtol 1e-12), 0.509 kg\n')
    print('| z weight | v (m/s) | grid points | max relative gain error | time (s) | reference time (s) |')
    print('|---:|---:|---:|---:|---:|---:|')
    for zw in (cfg.controller.z_weight, 0.0):
        c = cfg.updated({'controller.design': 'continuous', 'controller.z_weight': zw})
        d = Design(c)
        for v in (0.3, 0.55):
            load = (Load(0.509, v, 0.0),)
            t_f = c.beam.length_m / v
            check = np.linspace(0.0, 1.0, 201)  # on every grid below
            K_ref, t_ref = riccati_ivp(d, load, t_f, check)
            for points in (1001, 2001):
                tau = np.linspace(0.0, 1.0, points)
                t0 = time.perf_counter()
                K = d.tv(0.509, v, tau)
                dt = time.perf_counter() - t0
                sub = K[:: (points - 1) // 200]
                err = (np.abs(sub - K_ref).max(axis=0) / np.abs(K_ref).max(axis=0)).max()
                print(f'| {zw:g} | {v} | {points} | {err:.1e} | {dt:.3f} | {t_ref:.1f} |')
    print()


def stretch_tracking(cfg: params.RigConfig) -> None:
    print('### Time-stretched k1 (schedule at 0.55 m/s) against k1 designed for the speed, 0.509 kg\n')
    print('max |difference| / max |k1| over the passage before the terminal 5 %\n')
    speeds = (0.22, 0.3, 0.4, 0.55, 0.7, 0.8, 0.95)
    print('| design | ' + ' | '.join(f'{v} m/s' for v in speeds) + ' |')
    print('|---|' + '---:|' * len(speeds))
    for design in ('discrete', 'continuous'):
        c = cfg.updated({'controller.design': design})
        d = Design(c)
        schedule = GainSchedule.build(c, masses=[0.509])
        tau = schedule.tau
        body = tau < 0.95
        row = []
        for v in speeds:
            exact = (d.tv(0.509, v, tau) * d.mask)[body, 0]
            stretched = np.array([schedule.gain(0.509, v, t)[0] for t in tau[body]])
            row.append(np.abs(stretched - exact).max() / np.abs(exact).max())
        print(f'| {design} | ' + ' | '.join(f'{e:.3f}' for e in row) + ' |')
    print()


def main(argv: list[str] | None = None) -> None:
    argparse.ArgumentParser(description=(__doc__ or '').split('\n\n')[0]).parse_args(argv)
    cfg = params.load()
    plant_convergence(cfg)
    riccati_accuracy(cfg)
    stretch_tracking(cfg)


if __name__ == '__main__':
    main()
