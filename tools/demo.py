"""make demo: the main job on the simulated rig, as a ROS 2 graph in lockstep, under the paper's loads.

For every mass and speed of loads.masses_kg x loads.speeds_m_s (the paper's Tables 1-2) and each of
no control, time-invariant, time-varying and preview control, `movingmass sim-run` passes one load across the
simulated rig (one process per node) and the recorder writes the run's bag. `movingmass report`
then reads the bags back and writes the report (table, deflection, voltage, gains, poles); the
table and the report's path are printed at the end.
"""

from __future__ import annotations

import argparse
import sys
from datetime import datetime, timezone
from pathlib import Path

from movingmass_ros import params
from movingmass_ros.analysis.report import build_report
from movingmass_ros.analysis.tables import format_table
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.simulate import CONTROLS
from movingmass_ros.progress import Progress
from movingmass_ros.run.graph import run_graph

SCHEDULE_CACHE = 'build/schedule_cache'
"""Gain schedules keyed by the configuration's hash: the first run designs it, the other 23 read it."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='make demo', description=__doc__.split('\n\n')[1])
    parser.add_argument('--runs-root', default='runs', metavar='DIR',
                        help='bags go to DIR/demo_<UTC time>/ (default: runs/)')
    parser.add_argument('--report', default='report', metavar='DIR', help='report directory (default: report/)')
    args = parser.parse_args(argv)
    cfg = params.load()
    root = Path(args.runs_root) / datetime.now(timezone.utc).strftime('demo_%Y%m%dT%H%M%SZ')
    cases = [(v, m) for v in cfg.loads.speeds_m_s for m in cfg.loads.masses_kg]
    progress = Progress('demo')
    failed = []
    for i, (v, m) in enumerate(cases):
        for j, control in enumerate(CONTROLS, start=1):
            run = run_graph(cfg.updated({'controller.mode': control}), Scenario.single(cfg, m, v), record_root=root,
                            settings={'controller': {'schedule_cache': SCHEDULE_CACHE}})
            if run['recorder_error'] or not run['bag']:
                failed.append(f'{m} kg, {v} m/s, {control}: {run["recorder_error"] or "no bag"}')
            progress(len(CONTROLS) * i + j, len(CONTROLS) * len(cases), f'({m} kg, {v} m/s, {control}: '
                                                                          f'{run["ticks"]} ticks, '
                                                f'{run["missed_ticks"]} missed)')
    if failed:
        print('demo: recording failed for ' + '; '.join(failed), file=sys.stderr)
        return 1
    report = build_report([root], Path(args.report), Progress('report'))
    print(f'\nThe simulated rig as a ROS 2 graph (6 nodes, lockstep, {cfg.controller.design} design), '
          f'{len(CONTROLS) * len(cases)} runs recorded in {root}/\n')
    print(format_table(report.rows, report.position_m, source='bags'))
    reproduced = sum(r['reproduced'] for r in report.runs)
    print(f'\nreplay reproduces the recorded commands of {reproduced} of {len(report.runs)} runs')
    print(f'report: {report.markdown} ({len(report.figures)} figures)')
    return 0 if reproduced == len(report.runs) else 1


if __name__ == '__main__':
    sys.exit(main())
