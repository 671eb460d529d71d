"""`movingmass sim-run`: the simulated rig as a ROS 2 graph, one passage (or a scenario), here."""

from __future__ import annotations

import argparse
from pathlib import Path

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import (
    add_config_arguments,
    add_controller_arguments,
    add_gain_mass_argument,
    add_live_argument,
    add_load_arguments,
    add_truth_arguments,
    controller_info,
    effective_params,
    excitation_scenario,
    live_settings,
    load_config,
    positive,
    scenario_of,
    to_json,
    truth_of,
)
from movingmass_ros.errors import ConfigError
from movingmass_ros.graph import CONTROL_PATH, SIM
from movingmass_ros.params import MODES
from movingmass_ros.progress import Progress
from movingmass_ros.run.graph import run_graph
from movingmass_ros.scenario import scenario_to_dict


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('sim-run', help=summary('sim-run'),
                       description='Start sim_plant, estimator, light_gate, controller, shaker_driver and recorder '
                                   '(each its own process, or all in this one), wait until every node is up, pass the '
                                   'load(s), shut everything down and report metrics computed from the exchanged '
                                   'messages. DDS stays on loopback in a domain of its own.')
    add_load_arguments(p)
    p.add_argument('--control', choices=MODES, default='tv',
                   help='controller mode (default: tv); excite: the test signal on the empty beam (no load unless '
                        'one is given, which refuses it), for `movingmass identify`')
    p.add_argument('--clock', choices=('lockstep', 'realtime'), default='lockstep',
                   help='lockstep: deterministic, as fast as the graph answers (default); realtime: 66.7 Hz wall clock')
    mode = p.add_mutually_exclusive_group()
    mode.add_argument('--single-process', action='store_true',
                      help='run every node in this process on one executor (faster; default: a process per node)')
    mode.add_argument('--compose', nargs='+', metavar='NODE', choices=[n.name for n in SIM],
                      help='run these nodes in one process (a container), the others a process each, e.g. '
                           '--compose ' + ' '.join(CONTROL_PATH) + ' (the control path as on the rig)')
    p.add_argument('--run-dir', metavar='DIR', help='where the run\'s parameters, scenario and logs go '
                                                     '(default: a new temporary directory)')
    p.add_argument('--domain', type=int, metavar='ID', help='DDS domain (default: a random one for this run)')
    p.add_argument('--runs-root', metavar='DIR', default='runs',
                   help='where the recorder puts the run\'s bag (default: runs/)')
    p.add_argument('--no-record', action='store_true', help='run without the recorder (no bag)')
    p.add_argument('--split', choices=('session', 'passage'), default='session',
                   help='session: one bag for the whole run (default); passage: one bag per load passage')
    p.add_argument('--timeout', type=positive, default=600.0, metavar='S', help='give up after this wall time')
    p.add_argument('--schedule-cache', metavar='DIR',
                   help='the controller reads its gain schedule from DIR (keyed by the configuration\'s hash) '
                        'and stores it there when missing: runs after the first skip the 2 s design')
    p.add_argument('--maps-cache', metavar='DIR',
                   help='the simulated plant reads the truth maps of its loads from DIR (keyed by the truth model, '
                        'the ticks and the loads) and stores them there when missing')
    add_controller_arguments(p)
    add_gain_mass_argument(p)
    p.add_argument('--mass-source', choices=('announced', 'identified'),
                   help='controller.mass_source: the announced mass, or the prior until the controller has '
                        'identified it from the deflection (default: the parameter file\'s)')
    add_live_argument(p)
    add_config_arguments(p)
    add_truth_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--trace', action='store_true', help='with --json: add the per-tick record (stamps, deflections, '
                                                        'voltage, law, load position, gain mass, gain)')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    cfg = load_config(args)
    cfg = cfg.updated({'controller.mode': args.control,
                       **({'controller.mass_source': args.mass_source} if args.mass_source else {})})
    truth = truth_of(args, cfg)
    scenario = excitation_scenario(args, cfg) if args.control == 'excite' else scenario_of(args, cfg)
    if args.domain is not None and not 0 <= args.domain <= 232:
        raise ConfigError(f'--domain {args.domain}: expected 0..232')
    settings = {**({'controller': {'schedule_cache': args.schedule_cache}} if args.schedule_cache else {}),
                **({'sim_plant': {'maps_cache': args.maps_cache}} if args.maps_cache else {}),
                **live_settings(args)}
    result = run_graph(cfg, scenario, lockstep=args.clock == 'lockstep', single_process=args.single_process,
                       run_dir=Path(args.run_dir) if args.run_dir else None, domain=args.domain,
                       timeout_s=args.timeout, progress=None if args.json else Progress('sim-run'),
                       trace=args.trace, record_root=None if args.no_record else Path(args.runs_root),
                       split=args.split, compose=args.compose or (),
                       settings=settings, truth=truth, live=args.live is not None)
    result.update(control=args.control, params=effective_params(cfg), controller=controller_info(cfg, 'schedule'),
                  scenario=scenario_to_dict(scenario, cfg))
    if args.json:
        print(to_json(result))
    else:
        print(f'sim-run {args.clock}, {args.control}: {result["ticks"]} ticks, {result["missed_ticks"]} missed, '
              f'{result["wall_s"]:.2f} s wall ({result["realtime_factor"]:.1f}x real time); run directory '
              f'{result["run_dir"]}')
        print('  peak |w| ' + '  '.join(f'{x} m: {v * 1e3:.4f} mm' for x, v in result['peak_deflection'].items()))
        print(f'  peak voltage {result["peak_voltage"]:.3f} V, control energy {result["control_energy"]:.4g} V^2 s')
        for bag in result['bags']:
            print(f'  bag: {bag}')
        if result['recorder_error'] or not result['bags']:
            print('  no bag' if not result['bags'] else '  recording failed', end='')
            print(f' ({result["recorder_error"]})' if result['recorder_error'] else '')
    return 0
