"""`movingmass sweep`: a grid of offline closed-loop passages, results as CSV, JSON and figures."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from movingmass_ros import params
from movingmass_ros.analysis.sweep import Grid, SweepResult, sweep
from movingmass_ros.commands import summary
from movingmass_ros.commands.common import positive
from movingmass_ros.errors import ConfigError
from movingmass_ros.progress import Progress
from movingmass_ros.truth import overlay_of


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('sweep', help=summary('sweep'),
                       description='Simulate every combination of the loads, controllers, belief errors, --set '
                                   'values and noise seeds closed loop (as `movingmass simulate`), on --jobs '
                                   'processes. Writes OUT/sweep.csv (one row per passage, peaks in m and in %% of '
                                   'the no-control passage of the same load and seed), OUT/sweep.json and figures.')
    p.add_argument('--mass', type=positive, nargs='+', required=True, metavar='KG', help='masses of the load, kg')
    p.add_argument('--speed', type=positive, nargs='+', required=True, metavar='MPS', help='speeds, m/s')
    p.add_argument('--control', choices=params.CONTROLS, nargs='+', required=True, metavar='C',
                   help=f'controllers ({", ".join(params.CONTROLS)}); no control is always run as the reference')
    p.add_argument('--belief-mass-error', type=float, nargs='+', default=[0.0], metavar='F',
                   help='the controller believes the mass times (1 + F) (default 0; -0.2 = 20 %% light)')
    p.add_argument('--belief-speed-error', type=float, nargs='+', default=[0.0], metavar='F',
                   help='the light gates report the speed times (1 + F) (default 0)')
    p.add_argument('--set', action='append', default=[], metavar='NAME=V1,V2',
                   help='a parameter and its values (one value: an override; several: crossed; repeatable, '
                        'every combination is run), e.g. --set controller.preview_r_weight=0.1,0.2,0.5')
    p.add_argument('--truth-set', action='append', default=[], metavar='NAME=V1,V2',
                   help='a value of the simulated rig apart from the model (beam.*, shaker.*, sensors.*: the plant '
                        'alone, the controller designs on the model) and its values, crossed like --set; a column '
                        'truth.NAME each, e.g. --truth-set shaker.force_constant=2.3,4.6,13.8')
    p.add_argument('--seeds', type=int, default=1, metavar='N', help='noise seeds per passage (default 1)')
    p.add_argument('--noise', type=float, metavar='M', help='sensor noise std, m (default: simulation.sensor_noise_m)')
    p.add_argument('--jobs', type=int, default=os.cpu_count() or 1, metavar='N',
                   help='processes (default: the number of cores)')
    p.add_argument('--maps-cache', metavar='DIR',
                   help='keep the truth maps of each load in DIR (keyed by the truth model, the ticks and the load): '
                        'a study after the first skips their computation, the costliest fixed work of a passage')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run the passages on the workers of this Dask cluster (e.g. tcp://10.0.0.5:8786: `dask '
                        'scheduler`, then `dask worker ADDRESS` on machines that have this package), instead of '
                        '--jobs local processes; the same rows')
    p.add_argument('--out', required=True, metavar='DIR', help='directory of sweep.csv, sweep.json and the figures')
    p.add_argument('--no-figures', action='store_true', help='skip the figures (matplotlib)')
    p.add_argument('--params', metavar='FILE', help='ROS 2 parameter file (default: config/rig.yaml)')
    p.set_defaults(run=run)


def parse_set(text: str, option: str = '--set') -> tuple[str, tuple[Any, ...]]:
    """``NAME=V1,V2`` -> (NAME, (V1, V2)), each value checked against the parameter table (``option`` names
    the command-line option in the error).

    Raises:
        ConfigError: an unknown name, a malformed or bad value.
    """
    name, sep, values = text.partition('=')
    if not sep or not values:
        raise ConfigError(f'{option} {text}: expected NAME=V1,V2,...')
    parsed = tuple(params.parse_override(f'{name}={value}', option)[1] for value in values.split(','))
    return name, parsed


def grid_of(args: argparse.Namespace) -> Grid:
    """The sweep's grid from the options (each ``--set``/``--truth-set`` a column of values)."""
    sets = tuple(parse_set(text) for text in args.set)
    truths = tuple(parse_set(text, '--truth-set') for text in args.truth_set)
    for option, axes in (('--set', sets), ('--truth-set', truths)):
        names = [n for n, _v in axes]
        if len(set(names)) != len(names):
            raise ConfigError(f'{option} {names}: a parameter named twice')
    overlay_of({n: v[0] for n, v in truths}, '--truth-set')      # names the truth may set
    if args.jobs < 1:
        raise ConfigError(f'--jobs {args.jobs}: expected >= 1')
    return Grid(tuple(args.mass), tuple(args.speed), tuple(dict.fromkeys(args.control)),
                tuple(args.belief_mass_error), tuple(args.belief_speed_error), sets, args.seeds, args.noise, truths)


def columns(result: SweepResult) -> list[str]:
    """The CSV header: every input, then the peaks per sensor and over the beam in m and %, then the rest."""
    peaks = [f'peak_{x}_m' for x in result.positions] + ['peak_beam_m']
    pct = [f'peak_{x}_pct' for x in result.positions] + ['peak_beam_pct']
    return (['mass_kg', 'speed_m_s', 'control', 'belief_mass_error', 'belief_speed_error', *result.set_names,
             *(f'truth.{n}' for n in result.truth_names), 'seed', 'noise_m', *peaks, *pct, 'peak_voltage_v',
             'control_energy_v2s', 'saturation_time_s', 'stable'])


def flat_row(row: dict[str, Any], result: SweepResult) -> dict[str, Any]:
    """A sweep row with its per-sensor peaks as columns of their own (the CSV's form)."""
    out = {k: v for k, v in row.items() if k not in ('peak_m', 'peak_pct')}
    out.update({f'peak_{x}_m': v for x, v in zip(result.positions, row['peak_m'], strict=True)})
    out.update({f'peak_{x}_pct': v for x, v in zip(result.positions, row['peak_pct'], strict=True)})
    return out


def write(result: SweepResult, out: Path) -> dict[str, Path]:
    """sweep.csv, sweep.json and the figures under ``out``; the files by name."""
    out.mkdir(parents=True, exist_ok=True)
    rows = [flat_row(r, result) for r in result.rows]
    with (out / 'sweep.csv').open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=columns(result))
        writer.writeheader()
        writer.writerows(rows)
    summary = {'passages': result.meta['passages'], 'simulated_s': result.simulated_s, 'wall_s': result.wall_s,
               'rtf': result.rtf, 'jobs': result.meta['jobs'], 'scheduler': result.meta['scheduler'],
               'rows': [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
                        for r in rows]}
    (out / 'sweep.json').write_text(json.dumps(summary, indent=1) + '\n')
    return {'csv': out / 'sweep.csv', 'json': out / 'sweep.json'}


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    cfg = params.load(args.params)
    grid = grid_of(args)
    result = sweep(cfg, grid, args.jobs, Progress('sweep'), scheduler=args.scheduler, maps_cache=args.maps_cache or '')
    out = Path(args.out)
    paths = write(result, out)
    if not args.no_figures:
        from movingmass_ros.analysis.plots import plot_sweep  # matplotlib only when figures are asked for

        paths.update(plot_sweep(result.rows, out))
    worst = max((r['peak_beam_pct'] for r in result.rows if r['control'] != 'none'), default=math.nan)
    where = f'the cluster at {args.scheduler}' if args.scheduler else f'{result.meta["jobs"]} processes'
    print(f'{result.meta["passages"]} passages ({len(result.rows)} rows), {result.simulated_s:.1f} s simulated in '
          f'{result.wall_s:.1f} s on {where} (rtf {result.rtf:.0f}); worst controlled peak '
          f'over the beam {worst:.1f} % of no control')
    for name, path in paths.items():
        print(f'  {name}: {path}')
    return 0
