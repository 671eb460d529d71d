"""The truth plant integrated by scipy's solve_ivp, tick by tick: what a user would otherwise run.

`IvpPlant` has the interface `core.simulate.simulate` steps (``t``, ``n_ticks``, ``model``, ``C_sensors``,
``step``, ``between_samples``), so the same closed loop (sensors, filter, law) runs on it as on
`core.plant.SampledPlant`'s exact maps. Each tick is two solves (the previous voltage until the command
delay has passed, then the tick's own), with the Jacobian A(t) given to the solver, the states kept at the
same 1 ms points as the maps' pieces (``simulation.max_step_s``), so that the peaks between samples are
measured alike. `bench/run.py` compares the two on the sweep's passages at equal accuracy
(``sweep.vs_solve_ivp``); `python bench/ivp_plant.py [--rtol R] [--atol A]` runs one preview passage on both
and prints the difference of their deflections and the CPU time of each.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

from movingmass_ros import params
from movingmass_ros.core.beam import BeamModel
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.simulate import SimResult, simulate


class IvpPlant:
    """The truth of ``cfg`` over ``scenario``, integrated by ``method`` at ``rtol`` and ``atol`` (in the state's
    units; default ``rtol`` x 1e-6: the deflections are ~1 mm)."""

    def __init__(self, cfg: params.RigConfig, scenario: Scenario, method: str = 'LSODA', rtol: float = 1e-6,
                 atol: float | None = None) -> None:
        self.model = BeamModel.truth_model(cfg)
        self.loads = scenario.loads
        self.period = cfg.controller.period_s
        self.delay = cfg.controller.delay_s
        self.step_s = cfg.simulation.max_step_s
        self.t = self.period * np.arange(SampledPlant.tick_count(cfg, scenario))
        self.C_sensors = self.model.output_matrix(cfg.sensors.positions_m)
        self.method, self.rtol, self.atol = method, rtol, rtol * 1e-6 if atol is None else atol
        self.B = self.model.B
        self.fine_t: list[np.ndarray] = []
        self.fine_x: list[np.ndarray] = []

    @property
    def n_ticks(self) -> int:
        return int(self.t.size)

    def _matrices(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        A, b = self.model.state_matrices(self.loads, np.array([t]))
        return A[0], b[0]

    def _solve(self, t0: float, t1: float, x: np.ndarray, u: float) -> np.ndarray:
        """The state at t1 from x at t0 with the voltage u held; the states at the 1 ms points within kept."""
        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            A, b = self._matrices(t)
            return A @ y + self.B * u + b

        pieces = max(1, int(np.ceil((t1 - t0) / self.step_s - 1e-9)))
        t_eval = t0 + (t1 - t0) * np.arange(1, pieces + 1) / pieces
        sol = solve_ivp(rhs, (t0, t1), x, method=self.method, t_eval=t_eval, rtol=self.rtol, atol=self.atol,
                        jac=lambda t, _y: self._matrices(t)[0])
        if not sol.success:
            raise RuntimeError(f'solve_ivp ({self.method}) over [{t0}, {t1}] s: {sol.message}')
        self.fine_t.append(sol.t)
        self.fine_x.append(sol.y.T)
        result: np.ndarray = sol.y[:, -1]
        return result

    def step(self, k: int, x: np.ndarray, u: float, u_prev: float = 0.0) -> np.ndarray:
        """The state at t_{k+1}: the voltage of tick k - 1 until t_k + delay, then that of tick k."""
        t0 = float(self.t[k])
        if self.delay > 0.0:
            x = self._solve(t0, t0 + self.delay, x, u_prev)
            t0 += self.delay
        return self._solve(t0, float(self.t[k]) + self.period, x, u)

    def between_samples(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The states kept while stepping (the run's own; ``x`` and ``u`` are those it stepped with), and the
        first tick's start."""
        return (np.concatenate([[self.t[0]], *self.fine_t]),
                np.concatenate([x[:1], *self.fine_x]))


def difference(result: SimResult, reference: SimResult) -> float:
    """The largest difference of ``result``'s deflection at the sensors from ``reference``'s, at the reference's
    points between samples (``result``'s interpolated to them), as a fraction of the reference's peak."""
    at = np.stack([np.interp(reference.t_fine, result.t_fine, w) for w in result.w_fine.T], axis=1)
    return float(np.abs(at - reference.w_fine).max() / np.abs(reference.w_fine).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--mass', type=float, default=0.371, help='the load, kg (default 0.371)')
    parser.add_argument('--speed', type=float, default=0.3, help='its speed, m/s (default 0.3)')
    parser.add_argument('--rtol', type=float, default=1e-2, help="solve_ivp's rtol (default 1e-2)")
    parser.add_argument('--atol', type=float, default=1e-6, help="solve_ivp's atol, state units (default 1e-6)")
    args = parser.parse_args()
    cfg = params.load()
    scenario = Scenario.single(cfg, args.mass, args.speed)
    runs = {}
    for name, make in (('maps', lambda: SampledPlant(cfg, scenario)),
                       ('LSODA', lambda: IvpPlant(cfg, scenario, rtol=args.rtol, atol=args.atol))):
        t0 = time.process_time()
        runs[name] = simulate(cfg, scenario, 'preview', plant=make(), noise_m=0.0)
        print(f'{name}: {time.process_time() - t0:.2f} s of CPU for {scenario.duration_s:.2f} s simulated')
    print(f'largest difference at the sensors {difference(runs["LSODA"], runs["maps"]):.1e} of the peak')


if __name__ == '__main__':
    main()
