"""`movingmass table`: the paper's Tables 1 and 2 recomputed with the offline simulator."""

from __future__ import annotations

import argparse
from typing import Any

from movingmass_ros.commands.common import (
    add_config_arguments,
    add_controller_arguments,
    controller_info,
    effective_params,
    load_config,
    to_json,
)
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.simulate import gains_for, simulate
from movingmass_ros.params import RigConfig
from movingmass_ros.progress import Progress

# Relative maximum deflection at x_s2 = 0.25 m in percent (paper Tables 1 and 2): (time-invariant, time-varying)
PAPER: dict[float, dict[float, tuple[float, float]]] = {
    0.3: {0.261: (96.9, 88.0), 0.371: (97.7, 85.7), 0.509: (96.6, 83.2)},
    0.55: {0.261: (99.2, 87.2), 0.371: (97.1, 83.0), 0.509: (92.0, 82.1)},
}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('table', help="recompute the paper's Tables 1-2 (relative peak deflection)",
                       description='Relative maximum deflection at the evaluation sensor (0.25 m) for no control, '
                                   'time-invariant and time-varying control, for the masses and speeds of '
                                   'loads.masses_kg and loads.speeds_m_s, beside the paper\'s numbers.')
    add_controller_arguments(p)
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(run=run)


def compute(cfg: RigConfig, progress: Progress | None = None) -> list[dict[str, Any]]:
    """Rows (speed, mass, peaks and relative peaks per controller, the paper's values)."""
    key = f'{cfg.sensors.evaluation_position_m:g}'
    rows = []
    cases = [(v, m) for v in cfg.loads.speeds_m_s for m in cfg.loads.masses_kg]
    for i, (v, m) in enumerate(cases, start=1):
        scenario = Scenario.single(cfg, m, v)
        plant = SampledPlant(cfg, scenario)           # shared by the three controllers
        schedule = gains_for(cfg, scenario.loads, 'exact')
        peaks, truth, volts = {}, {}, {}
        for control in ('none', 'ti', 'tv'):
            met = simulate(cfg, scenario, control, schedule=schedule, plant=plant).metrics()
            peaks[control] = met['peak_deflection'][key]
            truth[control] = met['peak_deflection_truth'][key]
            volts[control] = met['peak_voltage']
        paper = PAPER.get(v, {}).get(m)
        rows.append({
            'speed_m_s': v, 'mass_kg': m, 'peak_m': peaks, 'peak_truth_m': truth, 'peak_voltage_v': volts,
            'relative_percent': {c: 100.0 * peaks[c] / peaks['none'] for c in peaks},
            'relative_truth_percent': {c: 100.0 * truth[c] / truth['none'] for c in truth},
            'paper_percent': {'none': 100.0, 'ti': paper[0], 'tv': paper[1]} if paper else None,
        })
        if progress is not None:
            progress(i, len(cases), f'(m = {m} kg, v = {v} m/s)')
    return rows


def format_table(rows: list[dict[str, Any]], position: float) -> str:
    """The rows as a Markdown table, one line per load, model beside paper."""
    lines = [f'Relative maximum deflection at x = {position:g} m in percent of no control '
             '(model: sensor samples every period / paper)',
             '',
             '| v (m/s) | m (kg) | no control: peak (mm) | TI model | TI paper | TV model | TV paper |',
             '|---:|---:|---:|---:|---:|---:|---:|']
    for r in rows:
        rel, paper = r['relative_percent'], r['paper_percent'] or {'ti': float('nan'), 'tv': float('nan')}
        lines.append(f"| {r['speed_m_s']:g} | {r['mass_kg']:g} | {r['peak_m']['none'] * 1e3:.3f} | "
                     f"{rel['ti']:.1f} | {paper['ti']:.1f} | {rel['tv']:.1f} | {paper['tv']:.1f} |")
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args)
    rows = compute(cfg, Progress('table', enabled=not args.quiet))
    if args.json:
        print(to_json({'rows': rows, 'evaluation_position_m': cfg.sensors.evaluation_position_m,
                       'params': effective_params(cfg), 'controller': controller_info(cfg, 'exact')}))
    else:
        print(format_table(rows, cfg.sensors.evaluation_position_m))
    return 0
