"""make demo: the main job on the simulated rig, as a ROS 2 graph in lockstep, under the paper's loads.

One series (`movingmass series --sim`): every mass and speed of loads.masses_kg x loads.speeds_m_s
(the paper's Tables 1-2), each passed once with no control, time-invariant, time-varying and preview
control, all in one start of the graph (one process per node); the recorder writes each passage's
bag. The report (table, deflection, voltage, gains, poles, summary.csv) is written from the bags; the
table and the report's path are printed at the end.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from movingmass_ros import params
from movingmass_ros.analysis.tables import format_table
from movingmass_ros.params import CONTROLS
from movingmass_ros.progress import Progress
from movingmass_ros.run.series import run_sim_series
from movingmass_ros.series import SeriesPlan, default_series_id

SCHEDULE_CACHE = 'build/schedule_cache'
"""Gain schedules keyed by the configuration's hash: the first demo designs it, the next ones read it."""
MAPS_CACHE = 'build/maps_cache'
"""The simulated plant's truth maps of the loads, likewise (runtime/maps_cache.py)."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='make demo', description=__doc__.split('\n\n')[1])
    parser.add_argument('--runs-root', default='runs', metavar='DIR',
                        help='bags go to DIR/demo_<UTC time>/ (default: runs/)')
    parser.add_argument('--report', default='report', metavar='DIR', help='report directory (default: report/)')
    args = parser.parse_args(argv)
    cfg = params.load()
    plan = SeriesPlan.grid(cfg.loads.masses_kg, cfg.loads.speeds_m_s, CONTROLS, 1,
                           default_series_id().replace('series_', 'demo_'), note='make demo')
    result, report = run_sim_series(cfg, plan, Path(args.runs_root), schedule_cache=SCHEDULE_CACHE,
                                    maps_cache=MAPS_CACHE, report_dir=Path(args.report), progress=Progress('demo'),
                                    report_progress=Progress('report'))
    print(f'\nThe simulated rig as a ROS 2 graph (6 nodes, lockstep, {cfg.controller.design} design): '
          f'{len(result["passages"])} passages in one start of the graph, recorded in {result["runs_root"]}/ '
          f'({result["wall_s"]:.0f} s)\n')
    print(format_table(report.rows, report.position_m, source='bags'))
    print(f'\nreplay reproduces the recorded commands of {result["reproduced"]} of {len(report.runs)} passages')
    print(f'report: {report.markdown} ({len(report.figures)} figures)')
    return 0 if result['reproduced'] == len(report.runs) else 1


if __name__ == '__main__':
    sys.exit(main())
