"""Paper Fig. 16 through the node graph: `python bench/speed_sweep.py [--design continuous|discrete]`.

For speeds 0.22-0.95 m/s, a 0.509 kg load crosses the simulated rig in lockstep (all nodes in one
process). The gain k1 the controller node applied, from the schedule at 0.55 m/s time-stretched to
the speed the light gates measured, is compared with k1 designed for that exact speed. Prints a
Markdown table of the relative error and writes docs/img/speed-sweep-<design>.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from movingmass_ros import params
from movingmass_ros.analysis.plots import plot_stretch
from movingmass_ros.core.design import Design
from movingmass_ros.core.plant import Scenario
from movingmass_ros.run.graph import run_graph

SPEEDS = (0.22, 0.3, 0.4, 0.55, 0.7, 0.8, 0.95)
IMG = Path(__file__).resolve().parents[1] / 'docs' / 'img'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--design', choices=('continuous', 'discrete'), default='continuous')
    args = parser.parse_args()
    cfg = params.load().updated({'controller.mode': 'tv', 'controller.design': args.design})
    d = Design(cfg)
    tau = np.linspace(0.0, 1.0, cfg.controller.schedule_points)
    L = cfg.beam.length_m
    curves = {}
    print('| speed (m/s) | ticks on the beam | max relative k1 error, first 95 % of the passage | first 90 % |')
    print('|---:|---:|---:|---:|')
    for v in SPEEDS:
        run = run_graph(cfg, Scenario.single(cfg, 0.509, v), single_process=True, trace=True)
        tr = run['trace']
        tv = [i for i, m in enumerate(tr['mode']) if m == 'tv']
        x = np.array([tr['load_position'][i] for i in tv])
        applied = np.array([tr['gain'][i][0] for i in tv])
        exact = (d.tv(0.509, v, tau) * d.mask)[:, 0]
        expected = np.interp(x / L, tau, exact)
        errors = []
        for part in (0.95, 0.90):
            body = x < part * L
            errors.append(np.abs(applied[body] - expected[body]).max() / np.abs(expected[body]).max())
        print(f'| {v} | {len(tv)} | {errors[0]:.3f} | {errors[1]:.3f} |')
        curves[v] = (x, applied, tau * L, exact)
    path = plot_stretch(curves, IMG / f'speed-sweep-{args.design}.png',
                        title=f'k1 for 0.509 kg: applied by the controller node (schedule at 0.55 m/s, stretched) '
                              f'and designed for the speed ({args.design} design)')
    print(f'\n{path}')


if __name__ == '__main__':
    main()
