"""make demo: the simulated rig, as a ROS 2 graph in lockstep, under the paper's loads.

For every mass and speed of loads.masses_kg x loads.speeds_m_s (the paper's Tables 1-2) and each of
no control, time-invariant and time-varying control, `movingmass sim-run` passes one load across the
simulated rig; the table of relative peak deflections at 0.25 m is printed at the end.
"""

from __future__ import annotations

import sys

from movingmass_ros import params
from movingmass_ros.commands.sim_run import run_graph
from movingmass_ros.commands.table import PAPER
from movingmass_ros.core.plant import Scenario
from movingmass_ros.progress import Progress

CONTROLS = {'none': 'off', 'ti': 'ti', 'tv': 'tv'}


def main() -> int:
    cfg = params.load()
    key = f'{cfg.sensors.evaluation_position_m:g}'
    cases = [(v, m) for v in cfg.loads.speeds_m_s for m in cfg.loads.masses_kg]
    progress = Progress('demo')
    rows = []
    for i, (v, m) in enumerate(cases):
        peaks = {}
        for control, mode in CONTROLS.items():
            run = run_graph(cfg.updated({'controller.mode': mode}), Scenario.single(cfg, m, v))
            peaks[control] = run['peak_deflection'][key]
            progress(3 * i + len(peaks), 3 * len(cases), f'({m} kg, {v} m/s, {control}: {run["ticks"]} ticks, '
                                                         f'{run["missed_ticks"]} missed)')
        rows.append((v, m, peaks))
    print(f'\nThe simulated rig as a ROS 2 graph (5 nodes, lockstep, {cfg.controller.design} design): relative peak '
          f'deflection at {key} m, percent of no control (model / paper)\n')
    print('| v (m/s) | m (kg) | no control (mm) | TI | TI paper | TV | TV paper |')
    print('|---:|---:|---:|---:|---:|---:|---:|')
    for v, m, p in rows:
        ti, tv = PAPER.get(v, {}).get(m, (float('nan'), float('nan')))
        print(f'| {v:g} | {m:g} | {p["none"] * 1e3:.3f} | {100 * p["ti"] / p["none"]:.1f} | {ti:.1f} | '
              f'{100 * p["tv"] / p["none"]:.1f} | {tv:.1f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
