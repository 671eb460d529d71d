"""The benchmarks of docs/results/performance.md: `make bench` (about 4 minutes) writes bench/results.json.

Each number is measured against a baseline in the same run, on this machine:

- tick latency: sample stamp -> command applied by the shaker driver, through the real nodes in real time
  (a process per node, and the control path composed in one container; ShakerStatus.command_age),
  against a bare rclpy publisher -> subscriber hop of the same message between two processes (the
  middleware's floor), and within one process on one executor (the composed floor);
- compute per tick of estimator + control law, no middleware, on the samples of that run;
- gain synthesis: the continuous Riccati sweep against scipy's default solver (RK45, the MATLAB ode45
  way) at a tolerance that reaches the same accuracy, both against LSODA at rtol 1e-12;
- the stability map over a mass x speed grid;
- the full graph in lockstep and the offline simulator, as multiples of real time.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# movingmass_ros first: importing it sets OPENBLAS_NUM_THREADS=1, which OpenBLAS reads once, when numpy
# loads it. With numpy first, every BLAS call here ran on two spinning threads: the two-process sweep took
# 21-43 s instead of 5.6-5.8 s, its single-process run 19.9 s of CPU in 9.2 s of wall time (now 10.9 s).
import movingmass_ros  # noqa: F401

# isort: split
import numpy as np
from accuracy import riccati_ivp  # bench/ is on the path of `python bench/run.py`
from ivp_plant import IvpPlant, difference

from movingmass_ros import params
from movingmass_ros.analysis.replay import load_run, replay
from movingmass_ros.analysis.sweep import Grid, sweep
from movingmass_ros.core.beam import Load
from movingmass_ros.core.design import Design
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.simulate import Belief, passages_of, simulate, simulate_previews
from movingmass_ros.core.stability import stability_map
from movingmass_ros.dds import use_profile
from movingmass_ros.graph import CONTROL_PATH
from movingmass_ros.io.bag import read_bag
from movingmass_ros.run import domains
from movingmass_ros.run.graph import run_graph

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / 'test' / 'support'))   # for host_cpu (main)
FLOOR_MESSAGES = 600       # 9 s at 66.7 Hz
HOPS = 3                   # sim_plant -> estimator -> controller -> shaker_driver
HOPS_COMPOSED = 1          # sim_plant -> the container (estimator, controller, shaker_driver)


def _stats_ms(values_s: np.ndarray) -> dict[str, float]:
    return {'p50': float(np.percentile(values_s, 50) * 1e3), 'p99': float(np.percentile(values_s, 99) * 1e3),
            'max': float(np.max(values_s) * 1e3)}


def _floor_message() -> Any:
    """The floors' message: a BeamDeflection of three sensors, as the plant publishes."""
    from movingmass_interfaces.msg import BeamDeflection

    return BeamDeflection(sensor_position=[0.15, 0.25, 0.35], deflection=[1e-3, 1e-3, 1e-3], valid=[True] * 3,
                          sample_count=[1] * 3)


def _talker(domain: int, count: int, period_s: float) -> None:
    """The floor's publisher: BeamDeflection stamped at publish time, at the control period."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import STREAM_QOS, make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('floor_talker', context=context)
    pub = node.create_publisher(BeamDeflection, '/bench/floor', STREAM_QOS)
    executor = make_executor(context)
    executor.add_node(node)
    while pub.get_subscription_count() < 1:            # matched, not slept for
        executor.spin_once(timeout_sec=0.01)
    msg = _floor_message()
    start = time.monotonic()
    for k in range(count):
        while time.monotonic() < start + k * period_s:
            time.sleep(0.0005)
        msg.tick = k
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
    pub.wait_for_all_acked()
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def reference_ms() -> float:
    """The host's speed now: a fixed pure-Python loop (best of 3), ms. The host's other load changes this
    machine's speed (the demo's lockstep series took 26.3, 35.6 and 28.6 s in three runs of one code in a
    row), and the steal does not always show it (two runs of nearly the same code at 0.3 and 1.2 % steal:
    lockstep 3.6x and 2.0x real time); runs compare at similar values."""
    best = float('inf')
    for _ in range(3):
        t0 = time.perf_counter()
        total = 0
        for i in range(1_000_000):
            total += i * i % 7
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def middleware_floor(domain: int, period_s: float) -> tuple[np.ndarray, float]:
    """One hop between two processes, with the nodes' executor and QoS: receive time - publish stamp (s),
    and the listener process's CPU time per message received (s: all its threads, DDS's included)."""
    import rclpy
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import STREAM_QOS, make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('floor_listener', context=context)
    delays: list[float] = []
    node.create_subscription(BeamDeflection, '/bench/floor',
                             lambda m: delays.append(time.time_ns() * 1e-9 - (m.header.stamp.sec
                                                                             + m.header.stamp.nanosec * 1e-9)),
                             STREAM_QOS)
    talker = multiprocessing.get_context('spawn').Process(target=_talker, args=(domain, FLOOR_MESSAGES, period_s))
    talker.start()
    executor = make_executor(context)
    executor.add_node(node)
    deadline = time.monotonic() + 120
    while not delays and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    cpu0, first = time.process_time(), len(delays)
    while len(delays) < FLOOR_MESSAGES and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    cpu_per_message = (time.process_time() - cpu0) / max(1, len(delays) - first)
    talker.join(timeout=30)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return np.array(delays[20:]), cpu_per_message          # the first ones meet a fresh connection


def inprocess_floor(domain: int, period_s: float) -> np.ndarray:
    """One hop within a process: a timer publishes, a subscription of another node on the same executor
    receives (the nodes' executor and QoS): receive - publish time, s."""
    import rclpy
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import STREAM_QOS, make_executor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    talker = rclpy.create_node('inprocess_talker', context=context)
    listener = rclpy.create_node('inprocess_listener', context=context)
    pub = talker.create_publisher(BeamDeflection, '/bench/inprocess', STREAM_QOS)
    sent: list[float] = []
    delays: list[float] = []
    listener.create_subscription(BeamDeflection, '/bench/inprocess',
                                 lambda m: delays.append(time.perf_counter() - sent[m.tick]), STREAM_QOS)
    msg = _floor_message()

    def publish() -> None:
        msg.tick = len(sent)
        sent.append(time.perf_counter())
        pub.publish(msg)

    talker.create_timer(period_s, publish)
    executor = make_executor(context)
    executor.add_node(talker)
    executor.add_node(listener)
    deadline = time.monotonic() + 60
    while len(delays) < FLOOR_MESSAGES // 2 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    talker.destroy_node()
    listener.destroy_node()
    rclpy.try_shutdown(context=context)
    return np.array(delays[20:])


def wake_cpu(period_s: float, seconds_: float = 2.0) -> float:
    """CPU time a plain Python loop spends per wake-up when it sleeps a control period each turn (s): the
    machine's cost of waking a thread, which every middleware hop pays at least once."""
    cpu0, t0, n = time.process_time(), time.monotonic(), 0
    while time.monotonic() < t0 + seconds_:
        time.sleep(period_s)
        n += 1
    return (time.process_time() - cpu0) / n


def pipeline_latency(cfg: params.RigConfig, work: Path, domain: int,
                     compose: tuple[str, ...] = ()) -> tuple[np.ndarray, Path, float]:
    """A 10 s real-time run, a process per node (but the ``compose`` nodes in one): how old each command
    was when the shaker driver applied it (its sample's stamp to the driver's clock,
    ShakerStatus.command_age), s."""
    scenario = Scenario((Load(0.509, 0.3, 1.0),), 10.0)
    result = run_graph(cfg.updated({'controller.mode': 'tv'}), scenario, lockstep=False,
                       run_dir=work / f'latency{"_composed" if compose else ""}', domain=domain,
                       record_root=work / 'runs', compose=compose)
    bag = Path(result['bag'])
    delays = [m.msg.command_age for m in read_bag(bag, ['/shaker/status']) if m.msg.watchdog == 0]
    return np.array(delays[20:]), bag, result['rates']['/beam/deflection']['mean_period_wall_s']


def compute_per_tick(bag: Path) -> np.ndarray:
    """Estimator + control law per recorded sample, s (the controller node's work without rclpy), as
    ``movingmass replay`` re-runs them on the bag."""
    return replay(load_run(bag)).compute_s[5:]


def synthesis(cfg: params.RigConfig) -> dict[str, Any]:
    c = cfg.updated({'controller.design': 'continuous'})
    d = Design(c)
    m, v = 0.509, 0.55
    load, t_f = (Load(m, v, 0.0),), c.beam.length_m / v
    tau = np.linspace(0.0, 1.0, c.controller.schedule_points)
    check = tau[:: (tau.size - 1) // 200]
    ref, _ = riccati_ivp(d, load, t_f, check, 'LSODA', 1e-12, 1e-16)

    def rel_error(K: np.ndarray) -> float:
        return float((np.abs(K - ref).max(axis=0) / np.abs(ref).max(axis=0)).max())

    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        K = d.tv(m, v, tau)
        times.append(time.perf_counter() - t0)
    ours = rel_error(K[:: (tau.size - 1) // 200])
    # ode45's way: RK45, tightened until it is as accurate as the sweep (its default 1e-3 fails here).
    baseline: dict[str, Any] = {}
    for rtol in (1e-3, 1e-6, 1e-8):
        K_b, dt = riccati_ivp(d, load, t_f, check, 'RK45', rtol, rtol * 1e-3)
        err = rel_error(K_b) if np.isfinite(K_b).all() else float('inf')
        baseline = {'rtol': rtol, 's': dt, 'rel_error': err}
        if err <= ours:
            break
    t0 = time.perf_counter()
    schedule = GainSchedule.build(cfg)
    schedule_s = time.perf_counter() - t0
    d_disc = Design(cfg)
    t0 = time.perf_counter()
    d_disc.tv(m, v, tau)
    discrete_s = time.perf_counter() - t0
    return {'one_gain_s': float(np.median(times)), 'baseline_one_gain_s': baseline['s'],
            'speedup': baseline['s'] / float(np.median(times)), 'rel_error': ours,
            'baseline_rel_error': baseline['rel_error'], 'baseline_rtol': baseline['rtol'],
            'schedule_points': int(schedule.masses.size * schedule.speeds.size), 'schedule_s': schedule_s,
            'discrete_one_gain_s': discrete_s, 'grid_points_per_gain': int(tau.size)}


def stability(cfg: params.RigConfig) -> dict[str, Any]:
    masses, speeds = np.linspace(0.25, 0.55, 4), np.linspace(0.2, 1.0, 4)
    t0 = time.perf_counter()
    result = stability_map(cfg, masses, speeds, sampled=True)
    return {'points': int(masses.size * speeds.size), 's': time.perf_counter() - t0,
            'unstable_points': int(np.sum(result.growth >= 1.0))}


def offline_rtf(cfg: params.RigConfig) -> float:
    c = cfg.updated({'controller.mode': 'tv'})
    scenario = Scenario.single(c, 0.509, 0.55)
    schedule = GainSchedule.build(c)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        simulate(c, scenario, 'tv', schedule=schedule)
        times.append(time.perf_counter() - t0)
    return scenario.duration_s / float(np.median(times))


SWEEP_GRID = Grid(masses_kg=(0.261, 0.371, 0.509), speeds_m_s=(0.3, 0.55), controls=('preview',),
                  mass_errors=(-0.2, 0.2), speed_errors=(-0.05, 0.05), seeds=2, noise_m=1e-6)
"""The robustness sweep: 3 masses x 2 speeds x preview x mass error -20/+20 % x speed error -5/+5 % x 2 noise
seeds = 48 preview passages, plus the 12 no-control passages they are measured against (60; 54 simulated: a
load's no-control passage is the same for both seeds, the noise never reaching the beam at 0 V)."""


def sweep_speed(cfg: params.RigConfig) -> dict[str, Any]:
    """The robustness sweep on every core: passages, simulated and wall time, their ratio (cold; and warm:
    the truth maps from a cache the same sweep filled, as a study after the first runs); and the CPU time of
    its fixed work (:func:`sweep_fixed_cpu`) with the rtf that work alone allows on these cores."""
    jobs = os.cpu_count() or 1
    result = sweep(cfg, SWEEP_GRID, jobs=jobs)
    with tempfile.TemporaryDirectory(prefix='movingmass-maps-') as cache:
        sweep(cfg, SWEEP_GRID, jobs=jobs, maps_cache=cache)
        warm = sweep(cfg, SWEEP_GRID, jobs=jobs, maps_cache=cache)
    fixed = sweep_fixed_cpu(cfg)
    stacked = stack_tick_us(cfg)
    ivp = solve_ivp_passage(cfg)
    per_core = ivp['rtf'] * jobs                     # the passages are independent: every core runs its own
    return {'passages': result.meta['passages'], 'simulated_s': result.simulated_s, 'wall_s': result.wall_s,
            'rtf': result.rtf, 'wall_s_warm': warm.wall_s, 'rtf_warm': warm.rtf, 'fixed_cpu_s': fixed,
            'rtf_bound': result.simulated_s / (sum(fixed.values()) / jobs),
            'rtf_bound_warm': result.simulated_s / ((fixed['preview_designs_s'] + fixed['plans_s']) / jobs),
            'tick_us': stacked,
            'solve_ivp': ivp, 'vs_solve_ivp': result.rtf / per_core, 'vs_solve_ivp_warm': warm.rtf / per_core}


def stack_tick_us(cfg: params.RigConfig, repeats: int = 5) -> dict[str, float]:
    """CPU time (us) a preview passage-tick of a sweep group costs (best of ``repeats``, the plans designed
    before): the group's 8 passages (0.371 kg at 0.3 m/s, the sweep's 4 beliefs x 2 seeds) stepped together
    (``simulate_previews``, what the sweep runs) against each passage simulated alone, on the same maps."""
    scenario = Scenario.single(cfg, 0.371, 0.3)
    plant, design = SampledPlant(cfg, scenario), PreviewDesign(cfg)
    runs = [(Belief(1.0 + m, 1.0 + v), seed) for m, v in itertools.product(SWEEP_GRID.mass_errors,
                                                                           SWEEP_GRID.speed_errors)
            for seed in (1, 2)]
    plans: dict[Any, Any] = {}
    simulate_previews(cfg, scenario, runs, plant=plant, preview=design, noise_m=1e-6, plans=plans)

    def best(step: Any) -> float:
        spent = []
        for _ in range(repeats):
            t0 = time.process_time()
            step()
            spent.append(time.process_time() - t0)
        return min(spent) / (len(runs) * plant.n_ticks) * 1e6

    return {'stacked': best(lambda: simulate_previews(cfg, scenario, runs, plant=plant, preview=design, noise_m=1e-6,
                                                      plans=plans)),
            'alone': best(lambda: [simulate(cfg, scenario, 'preview', plant=plant, preview=design, noise_m=1e-6,
                                            seed=seed, belief=belief, plans=plans) for belief, seed in runs])}


ACCURACY = 3.5e-4
"""The truth's error the sweep's maps are held to (docs/model.md: 1 ms pieces), as a fraction of the peak."""
IVP_TOLERANCES = ((1e-2, 1e-5), (1e-2, 1e-6), (1e-3, 1e-7))
"""(rtol, atol in the state's units) tried for LSODA, loosest first."""


def solve_ivp_passage(cfg: params.RigConfig) -> dict[str, Any]:
    """A preview passage of the sweep (0.371 kg at 0.3 m/s, believed 20 % heavy and 5 % slow) closed loop on the
    truth integrated by solve_ivp (LSODA, ``bench/ivp_plant.py``) at each of IVP_TOLERANCES, against LSODA at rtol
    1e-7 (the reference): the error of the deflection at the sensors over the run (every 1 ms, as a fraction of
    the peak) and the rtf of the fastest setting within ACCURACY, beside the error of the sweep's own maps."""
    scenario = Scenario.single(cfg, 0.371, 0.3)
    design = PreviewDesign(cfg)

    def run(plant: Any) -> tuple[Any, float]:
        t0 = time.process_time()
        result = simulate(cfg, scenario, 'preview', plant=plant, preview=design, noise_m=1e-6,
                          seed=cfg.simulation.seed, belief=Belief(1.2, 0.95))
        return result, time.process_time() - t0

    reference, _ = run(IvpPlant(cfg, scenario, rtol=1e-7))
    maps_result, _ = run(SampledPlant(cfg, scenario))
    tried = []
    for rtol, atol in IVP_TOLERANCES:
        result, cpu = run(IvpPlant(cfg, scenario, rtol=rtol, atol=atol))
        tried.append({'rtol': rtol, 'atol': atol, 'error': difference(result, reference), 'cpu_s': cpu})
    ok = [t for t in tried if t['error'] <= ACCURACY]
    best = min(ok, key=lambda t: t['cpu_s']) if ok else min(tried, key=lambda t: t['error'])
    simulated = reference.t.size * cfg.controller.period_s
    return {'maps_error': difference(maps_result, reference), 'tried': tried, 'rtol': best['rtol'],
            'atol': best['atol'], 'error': best['error'], 'rtf': simulated / best['cpu_s'], 'within_accuracy': bool(ok)}


def sweep_fixed_cpu(cfg: params.RigConfig) -> dict[str, float]:
    """CPU time (s) of the sweep's work that no way of stepping its ticks removes, each piece done once: the
    truth maps and the preview design of each load, and the preview plan of each belief (every seed of a
    belief has the same plan)."""
    spent = {'truth_maps_s': 0.0, 'preview_designs_s': 0.0, 'plans_s': 0.0}
    period = cfg.controller.period_s
    for mass, speed in itertools.product(SWEEP_GRID.masses_kg, SWEEP_GRID.speeds_m_s):
        scenario = Scenario.single(cfg, mass, speed)
        t0 = time.process_time()
        SampledPlant(cfg, scenario)
        t1 = time.process_time()
        design = PreviewDesign(cfg)
        t2 = time.process_time()
        for mass_error, speed_error in itertools.product(SWEEP_GRID.mass_errors, SWEEP_GRID.speed_errors):
            ((decided, passage),) = passages_of(cfg, scenario.loads, Belief(1.0 + mass_error, 1.0 + speed_error))
            first_tick = np.ceil((decided + period) / period - 1e-9) * period   # the tick the plan is due
            design.plan([Load(passage.mass_kg, passage.speed_m_s, passage.entry_s)], float(first_tick))
        t3 = time.process_time()
        spent['truth_maps_s'] += t1 - t0
        spent['preview_designs_s'] += t2 - t1
        spent['plans_s'] += t3 - t2
    return spent


SIMULATE_CLI = ['-m', 'movingmass_ros.cli', 'simulate', '--mass', '0.509', '--speed', '0.55', '--control', 'tv',
                '--json']
SIMULATE_IMPORTS = ['-c', 'import movingmass_ros.cli as c; c.build_parser(["simulate"])']


def wall_s(args: list[str], runs: int = 5) -> float:
    """Wall time of ``python ARGS``, interpreter start included (median of ``runs``)."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _cpu_s(pid: int) -> float:
    """User + system CPU time of a process, all its threads, s."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def lockstep_rtf(cfg: params.RigConfig, work: Path, domain: int, single_process: bool = False,
                 compose: tuple[str, ...] = ()) -> tuple[float, float]:
    """Multiples of real time of a recorded lockstep passage, and the CPU time all the graph's processes
    (this one included: it runs the observer) spend per tick, s, between tick 60 and 20 ticks before the
    end (read twice, so the reading does not slow the run)."""
    scenario = Scenario.single(cfg, 0.509, 0.3)
    at = {'first': 60, 'last': SampledPlant.tick_count(cfg, scenario) - 20}
    marks: dict[str, tuple[int, float]] = {}

    def hook(observer: Any, processes: Any) -> None:
        mark = 'first' if 'first' not in marks else 'last' if 'last' not in marks else None
        if mark is not None and observer.plant_tick >= at[mark]:
            pids = [os.getpid()] + ([c.pid for c in processes.children.values()] if processes is not None else [])
            marks[mark] = (observer.plant_tick, sum(_cpu_s(pid) for pid in pids))

    result = run_graph(cfg.updated({'controller.mode': 'tv'}), scenario, lockstep=True, single_process=single_process,
                       run_dir=work / f'lockstep_{single_process}_{len(compose)}', domain=domain,
                       record_root=work / 'runs', hook=hook, compose=compose)
    (k0, c0), (k1, c1) = marks['first'], marks['last']
    return float(result['realtime_factor']), (c1 - c0) / max(1, k1 - k0)


def graph_start(cfg: params.RigConfig, work: Path, domain: int, runs: int = 3) -> dict[str, float]:
    """Seconds from starting a graph's processes to every node ready (``run_graph``'s startup_s, the median of
    ``runs``), side by side: each node spawned as a fresh interpreter; forked from this process's node server
    once it is up (a second graph in a process: the tests, a series); and ``movingmass sim-run`` from its own
    start, which starts its server too. The controllers read their schedules from a cache (as the tests do)."""
    scenario = Scenario.single(cfg, 0.371, 1.0)
    cache = work / 'schedules'
    settings = {'controller': {'schedule_cache': str(cache)}}
    run_graph(cfg, scenario, domain=domain, run_dir=work / 'start_warmup', settings=settings)   # cache, server up
    out: dict[str, float] = {}
    for name, forked in (('spawned', False), ('forked', True)):
        out[name] = float(np.median([run_graph(cfg, scenario, domain=domain, run_dir=work / f'start_{name}_{i}',
                                               settings=settings, node_server=forked)['startup_s']
                                     for i in range(runs)]))
    cli = [json.loads(subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'sim-run', '--mass', '0.371',
                                      '--speed', '1.0', '--no-record', '--schedule-cache', str(cache), '--json'],
                                     check=True, capture_output=True, text=True).stdout)
           for _ in range(runs)]
    out['sim_run_cold'] = float(np.median([r['startup_s'] for r in cli]))
    return out


def offline_breakdown(cfg: params.RigConfig) -> dict[str, float]:
    """Where the offline simulator's time goes, per simulated second: the truth plant's maps, the loop."""
    c = cfg.updated({'controller.mode': 'tv'})
    scenario = Scenario.single(c, 0.509, 0.55)
    schedule = GainSchedule.build(c)
    t0 = time.perf_counter()
    plant = SampledPlant(c, scenario)
    maps = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(c, scenario, 'tv', schedule=schedule, plant=plant)
    loop = time.perf_counter() - t0
    return {'plant_maps_s_per_s': maps / scenario.duration_s, 'loop_s_per_s': loop / scenario.duration_s,
            'loop_only_rtf': scenario.duration_s / loop}


def performance_md(r: dict[str, Any]) -> str:
    """docs/results/performance.md: the results against their targets, and what bounds those not met."""
    t, f, c, s = r['tick_latency_ms'], r['floor_latency_ms'], r['compute_per_tick_ms'], r['synthesis']
    tc, fi = r['tick_latency_composed_ms'], r['inprocess_floor_ms']
    cpu, machine = r['lockstep_cpu_ms_per_tick'], r['platform']
    period_ms = r['period_ms']

    def met(ok: bool) -> str:
        return 'yes' if ok else '**no**'

    ov, sw = r['pipeline_overhead_ms'], r['sweep']
    iv = sw['solve_ivp']
    rows = [
        ('tick latency: sample stamp -> command applied by the shaker driver, a process per node (p50 / p99 / '
         'max)',
         f"{t['p50']:.2f} / {t['p99']:.2f} / {t['max']:.2f} ms over {r['hops']} hops",
         f"floor: one bare rclpy hop between processes {f['p50']:.2f} / {f['p99']:.2f} / {f['max']:.2f} ms", '-', '-'),
        ('pipeline overhead: tick latency minus 3 floors of the same run (p50 / p99)',
         f"{ov['p50']:.2f} / {ov['p99']:.2f} ms", f"3 floors: {3 * f['p50']:.2f} / {3 * f['p99']:.2f} ms",
         'p50 <= 1.0, p99 <= 2.0 ms', met(ov['p50'] <= 1.0 and ov['p99'] <= 2.0)),
        ('the same, control path composed in one container (estimator, controller, shaker_driver)',
         f"{tc['p50']:.2f} / {tc['p99']:.2f} / {tc['max']:.2f} ms over {r['hops_composed']} hop between "
         f"processes and 2 within one",
         f"floor within one process: {fi['p50']:.2f} / {fi['p99']:.2f} / {fi['max']:.2f} ms per hop", '-', '-'),
        ('estimator + control law compute per tick, no middleware (p50 / p99)',
         f"{c['p50'] * 1e3:.0f} / {c['p99'] * 1e3:.0f} us", '-', 'p99 < 0.2 ms', met(c['p99'] < 0.2)),
        ('time-varying gains for one (mass, speed), continuous Riccati sweep',
         f"{s['one_gain_s']:.3f} s, relative gain error {s['rel_error']:.1e} (vs LSODA rtol 1e-12), "
         f"{s['grid_points_per_gain']} points",
         f"RK45 (ode45's method) at rtol {s['baseline_rtol']:g}: {s['baseline_one_gain_s']:.1f} s, error "
         f"{s['baseline_rel_error']:.1e}: speed-up {s['speedup']:.0f}x", '>= 10x at equal accuracy',
         met(s['speedup'] >= 10)),   # the baseline is as accurate, or it is slower and less accurate
        ('the full gain schedule (configured grid; discrete design, the default)',
         f"{s['schedule_points']} points in {s['schedule_s']:.2f} s (one discrete gain "
         f"{s['discrete_one_gain_s']:.3f} s)",
         '-', '-', '-'),
        ('stability map (continuous poles + sampled loop per point)',
         f"{r['stability_map']['points']} points in {r['stability_map']['s']:.1f} s", '-', '-', '-'),
        ('robustness sweep (`movingmass sweep`, bench/run.py SWEEP_GRID: 48 preview + 12 no-control passages, '
         f"{r['machine']['cpus']} processes)",
         f"{sw['passages']} passages, {sw['simulated_s']:.0f} s simulated in {sw['wall_s']:.1f} s: "
         f"rtf {sw['rtf']:.0f}; with the truth maps cached (`--maps-cache`, `sweep.rtf_warm`) "
         f"{sw['wall_s_warm']:.1f} s: rtf {sw['rtf_warm']:.0f}",
         f"one passage alone (tv): {r['offline_rtf']:.0f}x real time; the sweep's fixed work "
         f"{sum(sw['fixed_cpu_s'].values()):.2f} s of CPU: rtf <= {sw['rtf_bound']:.0f} with ticks at no cost "
         f"(warm: designs and plans alone, rtf <= {sw['rtf_bound_warm']:.0f})",
         'rtf >= 300 cold, >= 1000 warm', met(sw['rtf'] >= 300 and sw['rtf_warm'] >= 1000)),
        ('a preview passage-tick of a sweep group (its 8 passages of one load, CPU; `sweep.tick_us`)',
         f"stepped together (core.preview_stack): {sw['tick_us']['stacked']:.0f} us",
         f"each passage alone: {sw['tick_us']['alone']:.0f} us", '-', '-'),
        ('the sweep against solve_ivp per passage (LSODA, the Jacobian given; `sweep.vs_solve_ivp`)',
         f"sweep rtf {sw['rtf']:.0f} cold, {sw['rtf_warm']:.0f} warm: {sw['vs_solve_ivp']:.0f}x, "
         f"{sw['vs_solve_ivp_warm']:.0f}x; the truth's error of the sweep's maps {iv['maps_error']:.1e} of the peak",
         f"one preview passage closed loop on LSODA at rtol {iv['rtol']:g}, atol {iv['atol']:g} (the fastest of "
         f"{len(iv['tried'])} within {ACCURACY:g} of the peak: {iv['error']:.1e}): rtf {iv['rtf']:.1f} per core",
         '>= 100x', met(sw['vs_solve_ivp'] >= 100 and iv['within_accuracy'])),
        ('graph start: the processes started to every node ready (`graph_start_s`, median of 3, schedules cached)',
         f"forked from the node server: {r['graph_start_s']['forked']:.2f} s; `movingmass sim-run` from its own start "
         f"(its server included): {r['graph_start_s']['sim_run_cold']:.2f} s",
         f"each node spawned as a fresh interpreter: {r['graph_start_s']['spawned']:.2f} s", '<= 0.7 s',
         met(r['graph_start_s']['forked'] <= 0.7)),
        ('`movingmass simulate --json`, interpreter start included (median of 5)',
         f"{r['simulate_cli_s']:.2f} s", '-', '<= 1.0 s', met(r['simulate_cli_s'] <= 1.0)),
        ('full node graph in lockstep (a process per node, recorded)',
         f"{r['lockstep_rtf']:.1f}x real time; the graph's processes spend {cpu['processes']:.1f} ms of CPU per tick",
         f"control path composed: {r['lockstep_rtf_composed']:.1f}x, {cpu['composed']:.1f} ms of CPU per tick; "
         f"all nodes in one process: {r['lockstep_rtf_single_process']:.1f}x, {cpu['single_process']:.1f} ms",
         '-', '-'),
    ]
    b, fx = r['offline_breakdown'], sw['fixed_cpu_s']
    fx_loads = list(itertools.product(SWEEP_GRID.masses_kg, SWEEP_GRID.speeds_m_s))
    fx_beliefs = list(itertools.product(SWEEP_GRID.mass_errors, SWEEP_GRID.speed_errors))
    budget_cpu = sw['simulated_s'] / 1000 * r['machine']['cpus'] - fx['preview_designs_s'] - fx['plans_s']
    passage_ticks = sw['simulated_s'] / (period_ms * 1e-3)
    tick_budget = (f"{budget_cpu / passage_ticks * 1e6:.0f} us a passage-tick for everything else, against "
                   f"{sw['tick_us']['stacked']:.0f} us measured" if budget_cpu > 0
                   else 'its designs and plans alone take more')
    lines = ['# Performance', '',
             f"Measured by `make bench` (`bench/run.py`, results in `bench/results.json`) on this machine: "
             f"{r['machine']['cpus']} cores, Python {r['machine']['python']}. Each number beside its baseline from "
             f"the same run. The real-time run kept a mean period of {r['realtime_period_ms']:.3f} ms. The host (this "
             f"is a virtual machine) took {r['machine']['steal_pct']:.1f} % of the CPU time during the run (steal), "
             f"and a fixed Python loop took {r['machine']['reference_ms']['start']:.0f} ms at its start, "
             f"{r['machine']['reference_ms']['end']:.0f} ms at its end (bench/run.py `reference_ms`): a busy host "
             "makes every number slower, so compare runs at similar values.", '',
             '| what | measured | baseline (same run) | target | met |', '|---|---|---|---|---|']
    lines += [f'| {a} | {b_} | {c_} | {d} | {e} |' for a, b_, c_, d, e in rows]
    lines += ['', '## What bounds each number', '',
              f"- **Pipeline overhead** is what our nodes add to the middleware: three hops cost "
              f"{3 * f['p50']:.2f} ms (p50) before any code of ours runs; a plain Python loop that sleeps one "
              f"period spends {machine['wake_cpu_ms']:.3f} ms of CPU per wake-up, the floor's listener "
              f"{machine['delivery_cpu_ms']:.2f} ms per message (its DDS threads included). The control-path "
              f"processes run on SCHED_FIFO (config/rig.yaml `scheduling.fifo_priority`): that keeps other "
              f"work from delaying them (docs/roscli.md), not the Python work of each hop (authentication, "
              f"admission, the law), which is what this overhead is.",
              f"- **The sweep** steps the preview passages of a load together (core.preview_stack: the Kalman "
              f"filters' prediction and update and the gains on their states as arrays over the passages, each "
              f"passage's events, its plans and guards, its own): {sw['tick_us']['stacked']:.0f} us of CPU a "
              f"passage-tick against {sw['tick_us']['alone']:.0f} us for each alone. What remains of a "
              f"passage-tick is Python: each law's events and guards, its sensors' noise. A group of passages of "
              f"one load also shares its truth maps, preview design, schedules, the plans of a belief across "
              f"seeds and its no-control reference (analysis/sweep.py). What no way of stepping the ticks "
              f"removes, each done once (bench/run.py `sweep_fixed_cpu`): the truth maps of the {len(fx_loads)} "
              f"loads {fx['truth_maps_s']:.2f} s of CPU (exact: two 19 x 19 matrix exponentials per 1 ms piece "
              f"of a loaded tick, {b['plant_maps_s_per_s'] * 1e3:.0f} ms per simulated second of a passage), their "
              f"preview designs {fx['preview_designs_s']:.2f} s, the plans of the "
              f"{len(fx_loads) * len(fx_beliefs)} beliefs {fx['plans_s']:.2f} s: on {r['machine']['cpus']} cores "
              f"the sweep cannot pass rtf {sw['rtf_bound']:.0f} cold and {sw['rtf_bound_warm']:.0f} warm even if "
              f"its ticks cost nothing. rtf 1000 warm allows {sw['simulated_s'] / 1000 * r['machine']['cpus']:.2f} s "
              f"of CPU for all of it, designs and plans included: {tick_budget}.",
              f"- **`movingmass simulate`** spends {r['simulate_import_s']:.2f} s starting the interpreter and "
              f"importing what it uses (numpy, scipy.linalg, the package; no matplotlib, rclpy or bag code), then "
              f"designs the time-varying gain of its load (the Riccati sweep above) before its one passage.",
              f"- **Lockstep** is four hops in series per tick (plant -> estimator -> controller -> shaker driver "
              f"-> plant), {4 * fi['p50']:.2f} ms at the in-process floor (p50); a process per node spends "
              f"{cpu['processes']:.1f} ms of CPU per tick, on {r['machine']['cpus']} cores at best "
              f"{r['machine']['cpus'] * period_ms / cpu['processes']:.1f}x real time. A series of passages runs "
              f"in one graph instead (`movingmass series --sim`)."]
    return '\n'.join(lines) + '\n'


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=str(HERE / 'results.json'), help='results file (default bench/results.json)')
    parser.add_argument('--doc', default=str(HERE.parent / 'docs' / 'results' / 'performance.md'),
                        help='Markdown table (default docs/results/performance.md)')
    args = parser.parse_args()
    from host_cpu import cpu_times, stolen_share  # test/support: the steal as the real-time tests read it
    before, speed_before = cpu_times(), reference_ms()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    use_profile(os.environ)             # as every process of the package (the floor's two included)
    cfg = params.load()
    work = Path(tempfile.mkdtemp(prefix='movingmass-bench-'))
    base = [domains.pick() for _ in range(7)]   # claimed machine-wide for the bench's life (re-entrant for its runs)
    started = time.monotonic()

    def say(what: str) -> None:
        print(f'bench: {what} ({time.monotonic() - started:.0f} s)', flush=True)

    floor, delivery_cpu = middleware_floor(base[0], cfg.controller.period_s)
    wake = wake_cpu(cfg.controller.period_s)
    floor_in = inprocess_floor(base[6], cfg.controller.period_s)
    say('middleware floor')
    latency, bag, period = pipeline_latency(cfg, work, base[1])
    latency_composed, _bag, _period = pipeline_latency(cfg, work, base[4], CONTROL_PATH)
    say('tick latency')
    compute = compute_per_tick(bag)
    say('compute per tick')
    synth = synthesis(cfg)
    say('synthesis')
    stab = stability(cfg)
    say('stability map')
    off = offline_rtf(cfg)
    breakdown = offline_breakdown(cfg)
    lock, lock_cpu = lockstep_rtf(cfg, work, base[2])
    lock_single, lock_single_cpu = lockstep_rtf(cfg, work, base[3], single_process=True)
    lock_composed, lock_composed_cpu = lockstep_rtf(cfg, work, base[5], compose=CONTROL_PATH)
    sweep_result = sweep_speed(cfg)
    start = graph_start(cfg, work, base[2])
    cli_s, cli_import_s = wall_s(SIMULATE_CLI), wall_s(SIMULATE_IMPORTS)
    say('simulation speed')
    results = {
        'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(), 'platform': platform.platform(),
                    'steal_pct': 100.0 * stolen_share(before),
                    'reference_ms': {'start': speed_before, 'end': reference_ms()}},
        'tick_latency_ms': _stats_ms(latency), 'floor_latency_ms': _stats_ms(floor), 'hops': HOPS,
        'tick_latency_composed_ms': _stats_ms(latency_composed), 'hops_composed': HOPS_COMPOSED,
        'inprocess_floor_ms': _stats_ms(floor_in),
        'platform': {'wake_cpu_ms': wake * 1e3, 'delivery_cpu_ms': delivery_cpu * 1e3},
        'pipeline_overhead_ms': {k: _stats_ms(latency)[k] - HOPS * _stats_ms(floor)[k] for k in ('p50', 'p99')},
        'sweep': sweep_result, 'simulate_cli_s': cli_s, 'simulate_import_s': cli_import_s,
        'realtime_period_ms': period * 1e3, 'period_ms': cfg.controller.period_s * 1e3,
        'compute_per_tick_ms': {k: v for k, v in _stats_ms(compute).items() if k != 'max'},
        'synthesis': synth, 'stability_map': stab, 'lockstep_rtf': lock, 'offline_rtf': off,
        'lockstep_rtf_single_process': lock_single, 'lockstep_rtf_composed': lock_composed,
        'offline_breakdown': breakdown, 'graph_start_s': start,
        'lockstep_cpu_ms_per_tick': {'processes': lock_cpu * 1e3, 'single_process': lock_single_cpu * 1e3,
                                     'composed': lock_composed_cpu * 1e3},
    }
    Path(args.out).write_text(json.dumps(results, indent=2) + '\n')
    Path(args.doc).write_text(performance_md(results))
    print(json.dumps(results, indent=2))
    print(f'bench: {args.out}, {args.doc}')


if __name__ == '__main__':
    main()
