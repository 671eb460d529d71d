"""`movingmass sim-run`: the simulated rig as a ROS 2 graph, one passage (or a scenario), here."""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import rclpy

from movingmass_ros.commands.common import (
    add_config_arguments,
    add_controller_arguments,
    add_load_arguments,
    controller_info,
    effective_params,
    load_config,
    positive,
    scenario_of,
    to_json,
)
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.errors import ConfigError
from movingmass_ros.graph import SIM
from movingmass_ros.nodes.common import DEFLECTION, GATE_PULSE, MASS, TRUTH, make_executor
from movingmass_ros.progress import Progress
from movingmass_ros.run.launcher import Processes, RunError, RunFiles, pick_domain, ros_environment, write_run_files
from movingmass_ros.run.observer import Observer
from movingmass_ros.scenario import scenario_to_dict

_MODE = {'none': 'off', 'ti': 'ti', 'tv': 'tv'}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('sim-run', help='run the simulated rig as a ROS 2 graph (sim_plant and the nodes)',
                       description='Start sim_plant, estimator, light_gate, controller, shaker_driver and recorder '
                                   '(each its own process, or all in this one), wait until every node is up, pass the '
                                   'load(s), shut everything down and report metrics computed from the exchanged '
                                   'messages. DDS stays on loopback in a domain of its own.')
    add_load_arguments(p)
    p.add_argument('--control', choices=tuple(_MODE), default='tv', help='controller mode (default: tv)')
    p.add_argument('--clock', choices=('lockstep', 'realtime'), default='lockstep',
                   help='lockstep: deterministic, as fast as the graph answers (default); realtime: 66.7 Hz wall clock')
    p.add_argument('--single-process', action='store_true',
                   help='run every node in this process on one executor (faster; default: a process per node)')
    p.add_argument('--run-dir', metavar='DIR', help='where the run\'s parameters, scenario and logs go '
                                                     '(default: a new temporary directory)')
    p.add_argument('--domain', type=int, metavar='ID', help='DDS domain (default: a random one for this run)')
    p.add_argument('--runs-root', metavar='DIR', default='runs',
                   help='where the recorder puts the run\'s bag (default: runs/)')
    p.add_argument('--no-record', action='store_true', help='run without the recorder (no bag)')
    p.add_argument('--split', choices=('session', 'passage'), default='session',
                   help='session: one bag for the whole run (default); passage: one bag per load passage')
    p.add_argument('--timeout', type=positive, default=600.0, metavar='S', help='give up after this wall time')
    add_controller_arguments(p)
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--trace', action='store_true', help='with --json: add the per-tick record (stamps, deflections, '
                                                        'voltage, law, load position, gain)')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args)
    cfg = cfg.updated({'controller.mode': _MODE[args.control]})
    scenario = scenario_of(args, cfg)
    if args.domain is not None and not 0 <= args.domain <= 232:
        raise ConfigError(f'--domain {args.domain}: expected 0..232')
    result = run_graph(cfg, scenario, lockstep=args.clock == 'lockstep', single_process=args.single_process,
                       run_dir=Path(args.run_dir) if args.run_dir else None, domain=args.domain,
                       timeout_s=args.timeout, progress=None if args.json else Progress('sim-run'),
                       trace=args.trace, record_root=None if args.no_record else Path(args.runs_root),
                       split=args.split)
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


def run_graph(cfg: Any, scenario: Scenario, *, lockstep: bool = True, single_process: bool = False,
              run_dir: Path | None = None, domain: int | None = None, timeout_s: float = 600.0,
              progress: Progress | None = None, trace: bool = False,
              record_root: Path | None = None, split: str = 'session',
              hook: Callable[[Observer, Processes | None], None] | None = None,
              settings: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """Start the simulated graph, pass the scenario, stop it; the metrics and the run's facts (and, with
    ``trace``, the per-tick record of what the nodes exchanged under the key 'trace'). With
    ``record_root``, the recorder writes the run's bag there ('bag' is its directory), or with ``split``
    'passage' one bag per passage ('bags' lists them all). ``hook(observer, processes)`` is called
    between executor turns while the scenario runs (to inject faults); ``settings`` adds node settings
    (``{'controller': {'stale_after_s': 0.05}}``).

    Raises:
        RunError: a node failed to start or died, or the run timed out.
    """
    domain = pick_domain() if domain is None else domain
    files = RunFiles(run_dir if run_dir is not None else Path(tempfile.mkdtemp(prefix='movingmass-run-')))
    n_ticks = SampledPlant.tick_count(cfg, scenario)
    recording = record_root is not None
    graph = SIM if recording else tuple(n for n in SIM if n.name != 'recorder')
    extra = 1 if recording else 0
    node_settings: dict[str, Any] = {
        'sim_plant': {'clock_mode': 'lockstep' if lockstep else 'realtime',
                      # estimator + observer (+ recorder); light_gate (+ recorder)
                      'expected_subscribers': [f'{DEFLECTION}={2 + extra}', f'{GATE_PULSE}={1 + extra}',
                                               f'{MASS}={1 + extra}'] + ([f'{TRUTH}=1'] if recording else []),
                      'wait_for_start': True},
        'recorder': {'root': str(record_root), 'split': split, 'scenario_file': str(files.scenario_file)},
    }
    for name, extra_settings in (settings or {}).items():
        settings_of_node = dict(node_settings.get(name, {}))
        settings_of_node.update(extra_settings)
        node_settings[name] = settings_of_node
    write_run_files(files, cfg, scenario, graph, lockstep, node_settings)
    before = _bags_in(record_root)
    env = ros_environment(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # this process joins the graph too
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain, args=['--ros-args', '--params-file', str(files.params_file)])
    observer = Observer(context)
    executor = make_executor(context)
    executor.add_node(observer)
    processes: Processes | None = None
    in_process = []
    started = time.monotonic()
    try:
        if single_process:
            for node in graph:
                in_process.append(node.node_class()(context=context))
                executor.add_node(in_process[-1])
        else:
            processes = Processes(graph, files, env)
        _wait_for_nodes(observer, executor, processes, [n.name for n in graph], started + 120.0,
                        recording=recording, bag_at_start=split == 'session')
        observer.start()
        up = time.monotonic()
        reported = 0
        recorder_died = False
        while not observer.finished(n_ticks, linger_s=1.0 if not lockstep else 10.0):
            executor.spin_once(timeout_sec=0.05)
            if processes is not None and 'recorder' in processes.check(optional=('recorder',)):
                recorder_died = True     # the loop runs on; the bag needs `movingmass bag recover`
            if hook is not None:
                hook(observer, processes)
            done = len(observer.applied)
            if progress is not None and done >= reported + 50:
                reported = done
                progress(done, n_ticks)
            if time.monotonic() - started > timeout_s:
                raise RunError(f'timed out after {timeout_s:g} s at tick {len(observer.applied)} of {n_ticks}')
        drain = time.monotonic() + 20.0
        last = min(n_ticks - 1, max(observer.deflection, default=-1), max(observer.command, default=-1))
        while recording and not recorder_died and not observer.recorded_up_to(last) \
                and time.monotonic() < drain:
            executor.spin_once(timeout_sec=0.05)     # the recorder catches up before it is stopped
        bag = observer.recorder.bag_path if recording and observer.recorder is not None else None
        recorder_error = observer.recorder.error if recording and observer.recorder is not None else ''
        if recorder_died:
            recorder_error = f'the recorder died during the run; complete the bag with: movingmass bag recover {bag}'
        metrics = observer.metrics(cfg, scenario, n_ticks)
        wall = observer.wall_s()
        if trace:
            metrics['trace'] = observer.trace()
        rates = observer.rates()
    finally:
        codes = processes.stop() if processes is not None else {}
        for node in in_process:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        observer.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    duration = n_ticks * cfg.controller.period_s
    return {**metrics, 't_f': [cfg.beam.length_m / ld.speed_m_s for ld in scenario.loads] if len(scenario.loads) > 1
            else cfg.beam.length_m / scenario.loads[0].speed_m_s,
            'wall_s': wall, 'startup_s': up - started, 'realtime_factor': duration / wall if wall > 0 else float('inf'),
            'rates': rates, 'exit_codes': codes, 'run_dir': str(files.directory), 'domain': domain, 'bag': bag,
            'bags': sorted(str(d) for d in _bags_in(record_root) - before),
            'recorder_error': recorder_error,
            'clock': 'lockstep' if lockstep else 'realtime', 'single_process': single_process}


def _bags_in(root: Path | None) -> set[Path]:
    return set(root.iterdir()) if root is not None and root.is_dir() else set()


def _wait_for_nodes(observer: Observer, executor: rclpy.executors.Executor, processes: Processes | None,
                    names: list[str], deadline: float, recording: bool, bag_at_start: bool) -> None:
    """Until every node reports its inputs matched (the plant checks its own subscribers), the
    observer's streams are matched and the recorder reports (with its bag open, when it opens one at
    start). No sleeps: the executor waits on events."""
    watched = [n for n in names if n != 'sim_plant']
    while True:
        waiting = observer.not_ready(watched)
        if not waiting and observer.matched() and (not recording or observer.recording(bag_at_start)):
            return
        if processes is not None:
            processes.check()
        if time.monotonic() > deadline:
            raise RunError('nodes not ready in time: ' + ('; '.join(waiting) or 'the observer\'s or recorder\'s '
                                                                               'streams are not matched'))
        executor.spin_once(timeout_sec=0.05)

