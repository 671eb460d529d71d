"""`movingmass table`: the paper's Tables 1 and 2 recomputed with the offline simulator."""

from __future__ import annotations

import argparse
from typing import Any

from movingmass_ros.analysis.tables import format_table, paper_percent
from movingmass_ros.commands import summary
from movingmass_ros.commands.common import (
    add_config_arguments,
    add_controller_arguments,
    controller_info,
    effective_params,
    load_config,
    positive,
    to_json,
)
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.simulate import gains_for, simulate
from movingmass_ros.params import CONTROLS, RigConfig
from movingmass_ros.progress import Progress


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('table', help=summary('table'),
                       description='Relative maximum deflection at the evaluation sensor (0.25 m) for no control, '
                                   'time-invariant, time-varying and preview control, for the masses and speeds of '
                                   'loads.masses_kg and loads.speeds_m_s, beside the paper\'s numbers.')
    add_controller_arguments(p)
    p.add_argument('--gain-mass', type=positive, metavar='KG', dest='column_gain_mass',
                   help='add a column: the time-varying law with the gain designed for this mass for every load '
                        '(scheduled against one gain, paper Figs 14-15)')
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(run=run)


def compute(cfg: RigConfig, progress: Progress | None = None,
            gain_mass_kg: float | None = None) -> list[dict[str, Any]]:
    """Rows (speed, mass, peaks and relative peaks per controller, the paper's values); with
    ``gain_mass_kg`` also ``tv_fixed``: the time-varying law with that mass's gain for every load."""
    key = f'{cfg.sensors.evaluation_position_m:g}'
    preview = PreviewDesign(cfg)                      # the empty-beam law is solved once for every load
    rows = []
    cases = [(v, m) for v in cfg.loads.speeds_m_s for m in cfg.loads.masses_kg]
    for i, (v, m) in enumerate(cases, start=1):
        scenario = Scenario.single(cfg, m, v)
        plant = SampledPlant(cfg, scenario)           # shared by the controllers
        schedule = gains_for(cfg, scenario.loads, 'exact')
        peaks, truth, volts = {}, {}, {}
        runs = [(c, cfg, schedule, c) for c in CONTROLS]
        if gain_mass_kg is not None:
            fixed = cfg.updated({'controller.gain_mass_kg': gain_mass_kg})
            runs.append(('tv_fixed', fixed, gains_for(fixed, scenario.loads, 'exact'), 'tv'))
        for name, run_cfg, run_schedule, control in runs:
            met = simulate(run_cfg, scenario, control, schedule=run_schedule, plant=plant, preview=preview).metrics()
            peaks[name] = met['peak_deflection'][key]
            truth[name] = met['peak_deflection_truth'][key]
            volts[name] = met['peak_voltage']
        rows.append({
            'speed_m_s': v, 'mass_kg': m, 'peak_m': peaks, 'peak_truth_m': truth, 'peak_voltage_v': volts,
            'relative_percent': {c: 100.0 * (peaks[c] / peaks['none']) for c in peaks},
            'relative_truth_percent': {c: 100.0 * (truth[c] / truth['none']) for c in truth},
            'paper_percent': paper_percent(v, m),
        })
        if progress is not None:
            progress(i, len(cases), f'(m = {m} kg, v = {v} m/s)')
    return rows


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    cfg = load_config(args)
    rows = compute(cfg, Progress('table', enabled=not args.quiet), args.column_gain_mass)
    if args.json:
        print(to_json({'rows': rows, 'evaluation_position_m': cfg.sensors.evaluation_position_m,
                       'params': effective_params(cfg), 'controller': controller_info(cfg, 'exact'),
                       'gain_mass_kg': args.column_gain_mass}))
    else:
        print(format_table(rows, cfg.sensors.evaluation_position_m, gain_mass_kg=args.column_gain_mass))
    return 0
