"""Run the simulated graph: start the nodes (a process each, or all here), wait until every node is
ready, pass the scenario, stop them, and return the metrics the observer computed and the run's facts.

``movingmass sim-run``, the demo, the fault campaign and the benchmarks all run the graph through
:func:`run_graph`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from movingmass_interfaces.msg import SeriesPlan as SeriesPlanMsg

from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.dds import use_profile
from movingmass_ros.graph import LIVE_VIEW, NODES, SIM
from movingmass_ros.nodes.common import (
    DEFLECTION,
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    SERIES,
    TRUTH,
    authenticator,
    make_executor,
    stop_node,
)
from movingmass_ros.nodes.series_plan import plan_to_msg
from movingmass_ros.progress import Progress
from movingmass_ros.run import domains
from movingmass_ros.run.launcher import (
    Processes,
    RunError,
    RunFiles,
    RunKey,
    ros_environment,
    write_run_files,
)
from movingmass_ros.run.observer import Observer
from movingmass_ros.runtime.node_server import shared_server
from movingmass_ros.series import SeriesPlan
from movingmass_ros.truth import truth_overlay

PRELOADED = ('rclpy', 'rclpy.executors', 'numpy', 'scipy.linalg', 'movingmass_ros.nodes.container',
             *(f'movingmass_ros.nodes.{name}' for name in NODES))
"""What the node server imports once for every node process it forks (what each of them imports)."""


def run_graph(cfg: Any, scenario: Scenario, *, lockstep: bool = True, single_process: bool = False,
              run_dir: Path | None = None, domain: int | None = None, timeout_s: float = 600.0,
              progress: Progress | None = None, trace: bool = False,
              record_root: Path | None = None, split: str = 'session',
              hook: Callable[[Observer, Processes | None], None] | None = None,
              settings: Mapping[str, Mapping[str, Any]] | None = None,
              compose: Sequence[str] = (), series: SeriesPlan | None = None, streams: bool = True,
              key: RunKey | None = None, truth: Mapping[str, Any] | None = None,
              live: bool = False, node_server: bool = True) -> dict[str, Any]:
    """Start the simulated graph, pass the scenario, stop it; the metrics and the run's facts (and, with
    ``trace``, the per-tick record of what the nodes exchanged under the key 'trace'). With
    ``record_root``, the recorder writes the run's bag there ('bag' is its directory), or with ``split``
    'passage' one bag per passage ('bags' lists them all). ``hook(observer, processes)`` is called
    between executor turns while the scenario runs (to inject faults); ``settings`` adds node settings
    (``{'controller': {'stale_after_s': 0.05}}``). The nodes named in ``compose`` run in one process
    (movingmass_ros.nodes.container; the others a process each, unless ``single_process``). With a
    ``series`` plan (whose loads ``scenario`` should be: :meth:`SeriesPlan.scenario`) the observer
    publishes it, controller and recorder report ready once they have it, and every passage gets a bag.
    ``streams`` False: this process does not take the samples and commands (:class:`Observer`), and the
    metrics are the tick counts; for a recorded run, whose bags hold the rest. The run's control-path key
    is made for it and held in memory only; with ``key`` (the caller's, which it keeps and closes) another
    process it starts can join the run authenticated (it inherits ``key.fd``). ``truth``: the plant's values
    apart from the model (``movingmass_ros.truth``; default: ``simulation.truth_file``), written to the run
    directory for the plant and the recorder; the result's 'truth' is the overlay the plant used. ``live``:
    the live view (movingmass_ros.nodes.live_view) runs beside the graph, at its default address
    (ws://127.0.0.1:8765) unless ``settings['live_view']`` says otherwise; the run waits for it too.
    ``node_server``: the node processes are forked from this process's node server (runtime.node_server: their
    imports done once); False: each spawned as a fresh interpreter, as ``ros2 run`` starts it.

    Raises:
        RunError: a node failed to start or died, or the run timed out.
        DomainBusyError: ``domain`` is in use by another run on this machine.
    """
    if not streams and (record_root is None or trace):
        raise ValueError('run_graph: streams=False needs a recorded run without a trace (the bags are its record)')
    with contextlib.ExitStack() as held:     # the run's domain claim and key, released however it ends
        domain = held.enter_context(domains.claimed(domain))
        files = RunFiles(run_dir if run_dir is not None else Path(tempfile.mkdtemp(prefix='movingmass-run-')))
        if key is None and cfg.security.key_file:     # authenticated: a fresh key of this run's own
            key = RunKey()
            held.callback(key.close)
        if key is not None:
            cfg = cfg.updated({'security.key_file': key.path})
        truth = dict(truth) if truth is not None else truth_overlay(cfg)
        if truth:
            files.truth_file.write_text(yaml.safe_dump(truth, sort_keys=True))
            cfg = cfg.updated({'simulation.truth_file': str(files.truth_file)})
        if lockstep:                           # no deadlines to meet; busy the whole run, FIFO would starve the rest
            cfg = cfg.updated({'scheduling.fifo_priority': 0})
        n_ticks = SampledPlant.tick_count(cfg, scenario)
        recording = record_root is not None
        graph = (SIM if recording else tuple(n for n in SIM if n.name != 'recorder')) + (
            (LIVE_VIEW,) if live else ())
        extra = 1 if recording else 0
        # In lockstep every sim-time node's clock and the recorder (which records /clock) must have tick 0.
        clock_readers = sum(node.sim_time for node in graph) + extra
        node_settings: dict[str, Any] = {
            'sim_plant': {'clock_mode': 'lockstep' if lockstep else 'realtime',
                          # estimator (+ observer) (+ recorder); light_gate (+ recorder)
                          'expected_subscribers': [f'{DEFLECTION}={1 + int(streams) + extra}',
                                                   f'{GATE_PULSE}={1 + extra}', f'{MASS}={1 + extra}']
                                                  + ([f'{TRUTH}=1'] if recording else [])
                                                  + ([f'/clock={clock_readers}'] if lockstep else []),
                          'wait_for_start': True},
            'recorder': {'root': str(record_root), 'split': 'passage' if series else split,
                         'scenario_file': str(files.scenario_file), 'expect_series': series is not None},
        }
        if series is not None:
            node_settings['controller'] = {'expect_series': True}
        for name, extra_settings in (settings or {}).items():
            settings_of_node = dict(node_settings.get(name, {}))
            settings_of_node.update(extra_settings)
            node_settings[name] = settings_of_node
        write_run_files(files, cfg, scenario, graph, lockstep, node_settings)
        before = _bags_in(record_root)
        env = ros_environment(domain)
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # this process joins the graph too
        use_profile(os.environ)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain, args=['--ros-args', '--params-file', str(files.params_file)])
        observer = Observer(context, cfg, authenticator(cfg), streams)
        executor = make_executor(context)
        executor.add_node(observer)
        if series is not None:                 # latched: the nodes get it when they match
            observer.create_publisher(SeriesPlanMsg, SERIES, EVENT_QOS).publish(
                authenticator(cfg).sign(SERIES, plan_to_msg(series)))
        processes: Processes | None = None
        in_process: list[rclpy.node.Node] = []
        started = time.monotonic()
        try:
            if single_process:
                for node in graph:
                    in_process.append(node.node_class()(context=context))
                    executor.add_node(in_process[-1])
            else:
                processes = Processes(graph, files, env, compose, pass_fds=() if key is None else (key.fd,),
                                      server=shared_server(env, PRELOADED) if node_server else None)
            _wait_for_nodes(observer, executor, processes, [n.name for n in graph], started + 120.0,
                            recording=recording, bag_at_start=split == 'session' and series is None)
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
                recorder_error = ('the recorder died during the run; complete the bag with: movingmass bag recover '
                                  f'{bag}')
            metrics = observer.metrics(cfg, scenario, n_ticks)
            wall = observer.wall_s()
            if trace:
                metrics['trace'] = observer.trace()
            rates = observer.rates()
        finally:
            codes = processes.stop() if processes is not None else {}
            for running in in_process:
                stop_node(running)
            observer.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown(context=context)
        duration = n_ticks * cfg.controller.period_s
        t_f = [cfg.beam.length_m / ld.speed_m_s for ld in scenario.loads]
        return {**metrics, 't_f': t_f[0] if len(t_f) == 1 else t_f,
                'wall_s': wall, 'startup_s': up - started,
                'realtime_factor': duration / wall if wall > 0 else float('inf'),
                'rates': rates, 'exit_codes': codes, 'run_dir': str(files.directory), 'domain': domain, 'bag': bag,
                'truth': truth,
                'bags': sorted(str(d) for d in _bags_in(record_root) - before),
                'recorder_error': recorder_error,
                'clock': 'lockstep' if lockstep else 'realtime', 'single_process': single_process,
                'compose': [] if single_process else [n.name for n in graph if n.name in compose],
                'live': live}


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

