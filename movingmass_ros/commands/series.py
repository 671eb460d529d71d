"""`movingmass series`: a series of passages (masses x speeds x controllers x repeats) while the graph
stays up, every passage its own bag with its step, then the report (movingmass_ros.series)."""

from __future__ import annotations

import argparse
from pathlib import Path

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import (
    add_config_arguments,
    add_live_argument,
    add_truth_arguments,
    live_settings,
    load_config,
    positive,
    to_json,
    truth_of,
)
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import CONTROLS
from movingmass_ros.progress import Progress
from movingmass_ros.series import SeriesPlan, load_plan


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('series', help=summary('series'),
                       description='Run a series: every mass x speed, each repeat once per controller. With --sim the '
                                   'simulated rig runs the whole plan in one start of the graph; without it, on the '
                                   'rig, the command publishes the plan to the running graph, says which ball to roll '
                                   'next and waits for the light gates. The controller runs each passage\'s control '
                                   '(no control between passages), the recorder writes each passage\'s bag with its '
                                   'step (series id, repeat, note); at the end the report is written.')
    p.add_argument('--sim', action='store_true', help='run the plan on the simulated rig (starts the graph once)')
    p.add_argument('--clock', choices=('lockstep', 'realtime'),
                   help='--sim: lockstep (deterministic, as fast as the graph answers; the default) or realtime. '
                        'Without --sim: lockstep if the graph runs on /clock (a sim.launch.py in lockstep), else '
                        'realtime (the default: the rig\'s system clock)')
    p.add_argument('--plan', metavar='FILE', help='YAML plan (format: movingmass_ros/series.py), instead of '
                                                  '--mass/--speed/--control/--repeats')
    p.add_argument('--mass', type=positive, nargs='+', metavar='KG', help='masses, kg')
    p.add_argument('--speed', type=positive, nargs='+', metavar='MPS', help='speeds, m/s')
    p.add_argument('--control', nargs='+', choices=CONTROLS, metavar='C',
                   help=f'controllers ({", ".join(CONTROLS)})')
    p.add_argument('--repeats', type=int, default=1, metavar='N', help='passages per mass, speed and controller '
                                                                       '(default 1)')
    p.add_argument('--note', default='', help='the operator\'s note, in every bag of the series')
    p.add_argument('--series-id', default='', metavar='ID', help='name of the series (default: series_<UTC time>)')
    p.add_argument('--noise', type=float, metavar='M', help='--sim: sensor noise std, m (default: '
                                                            'simulation.sensor_noise_m); each passage draws its own')
    p.add_argument('--seed', type=int, metavar='N', help='--sim: seed of the noise (default: simulation.seed)')
    p.add_argument('--runs-root', default='runs', metavar='DIR',
                   help='--sim: the bags go to DIR/<series id>/, the report to DIR/<series id>/report/ '
                        '(default: runs/)')
    p.add_argument('--schedule-cache', metavar='DIR', help='--sim: the controller\'s gain-schedule cache')
    p.add_argument('--maps-cache', metavar='DIR', help='--sim: the simulated plant\'s truth maps\' cache')
    add_live_argument(p)
    p.add_argument('--announce', type=positive, nargs='?', const=3.0, metavar='S',
                   help='at the rig, without the light gates: the command announces each passage itself (as '
                        '`movingmass announce`), the ball to enter the beam S s after it says so (default 3 s)')
    add_config_arguments(p)
    add_truth_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(run=run)


def plan_of(args: argparse.Namespace) -> SeriesPlan:
    """The plan of --plan, or of --mass/--speed/--control/--repeats.

    Raises:
        ConfigError: both or neither given, or a bad value.
    """
    grid = (args.mass, args.speed, args.control)
    if args.plan:
        if any(grid):
            raise ConfigError('give either --plan or --mass, --speed and --control')
        return load_plan(args.plan)
    if not all(grid):
        raise ConfigError('--mass, --speed and --control are required (or --plan)')
    return SeriesPlan.grid(args.mass, args.speed, args.control, args.repeats, args.series_id, args.note)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    plan = plan_of(args)
    overrides = {'simulation.sensor_noise_m': args.noise} if args.noise is not None else {}
    if args.seed is not None:
        overrides['simulation.seed'] = args.seed
    cfg = load_config(args).updated(overrides) if overrides else load_config(args)
    if (args.truth or args.truth_set) and not args.sim:
        raise ConfigError('--truth/--truth-set: the simulated rig only (--sim); a rig is what it is')
    if args.announce is not None and args.sim:
        raise ConfigError('--announce: the rig only; the simulated rig announces its passages by its light gates')
    if args.announce is not None:
        slowest = min(step.speed_m_s for step in plan.steps)
        lead = cfg.light_gates.distance_to_beam_m / slowest
        if args.announce < lead:
            raise ConfigError(f'--announce {args.announce:g}: at {slowest:g} m/s the load passes the second gate '
                              f'{lead:.3f} s before it enters; give at least --announce {lead:.3f}')
    if args.live is not None and not args.sim:
        raise ConfigError('--live: --sim only; at the rig the live view runs with the graph '
                          '(ros2 launch movingmass_ros rig.launch.py live:=true)')
    if not args.sim:
        from movingmass_ros.run.rig_series import run_rig_series
        result = run_rig_series(cfg, plan, Path(args.runs_root) / plan.series_id / 'report',
                                say=None if args.json else print, sim_time=args.clock == 'lockstep',
                                announce_in_s=args.announce)
    else:
        from movingmass_ros.run.series import run_sim_series
        result, _report = run_sim_series(cfg, plan, Path(args.runs_root), lockstep=args.clock != 'realtime',
                                schedule_cache=args.schedule_cache or '', maps_cache=args.maps_cache or '',
                                progress=None if args.json else Progress('series'),
                                report_progress=None if args.json else Progress('report'),
                                truth=truth_of(args, cfg), live=live_settings(args))
    if args.json:
        print(to_json(result))
    else:
        print_series(result)
    return 0 if result['reproduced'] == len(result['passages']) else 1


def print_series(result: dict) -> None:
    """The passages of a series, a line each, and where the report is."""
    print(f'series {result["series_id"]}: {len(result["passages"])} passages in {result["graph_starts"]} graph '
          f'start(s), {result["wall_s"]:.1f} s')
    for i, p in enumerate(result['passages'], start=1):
        print(f'  {i:3d}  {p["mass_kg"]:.3f} kg  {p["speed_m_s"]:.3f} m/s  {p["control"]:<8s} repeat {p["repeat"]}  '
              f'peak {p["peak_deflection"] * 1e3:.4f} mm  {Path(p["bag"]).name}')
    print(f'replay reproduces {result["reproduced"]} of {len(result["passages"])} passages; report: {result["report"]}')
