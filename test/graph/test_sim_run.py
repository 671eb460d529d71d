"""The simulated rig as a ROS 2 graph: real nodes in real processes, against the offline simulator."""

import json
from pathlib import Path

import numpy as np
import pytest

from movingmass_ros import params
from movingmass_ros.core.design import Design
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.simulate import gains_for, simulate
from movingmass_ros.graph import SIM
from movingmass_ros.io.bag import read_bag
from movingmass_ros.run.graph import run_graph

NODE_NAMES = {n.name for n in SIM}

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_lockstep_graph_matches_the_offline_simulator(sim_run, tmp_path):
    """0.509 kg at 0.3 m/s: peak at 0.25 m within 1 % of the no-control peak of the offline run, same ranking.
    The simulated plant's truth maps from a cache (--maps-cache): computed and stored by the first run, read by
    the other three (the file is not written again), while the offline runs compute their own."""
    cfg = params.load()
    scenario = Scenario.single(cfg, 0.509, 0.3)
    schedule = gains_for(cfg, scenario.loads, 'schedule')
    maps = tmp_path / 'maps'
    offline, graph, written = {}, {}, []
    for control in ('none', 'ti', 'tv', 'preview'):
        offline[control] = simulate(cfg, scenario, control, schedule=schedule).metrics()
        graph[control] = sim_run('--mass', '0.509', '--speed', '0.3', '--control', control, '--maps-cache', maps)
        assert graph[control]['missed_ticks'] == 0 and graph[control]['ticks'] == offline[control]['ticks']
        assert set(graph[control]['peak_deflection']) == {'0.15', '0.25', '0.35'}
        files = sorted(maps.glob('maps-*.npz'))
        assert len(files) == 1, files
        written.append(files[0].stat().st_mtime_ns)
    assert len(set(written)) == 1, 'the cached maps were written again'
    reference = offline['none']['peak_deflection']['0.25']
    for control in offline:
        diff = abs(graph[control]['peak_deflection']['0.25'] - offline[control]['peak_deflection']['0.25'])
        assert diff <= 0.01 * reference, (control, diff / reference)
        assert graph[control]['peak_voltage'] == pytest.approx(offline[control]['peak_voltage'], rel=1e-3, abs=1e-9)
    rank = sorted(offline, key=lambda c: offline[c]['peak_deflection']['0.25'])
    assert sorted(graph, key=lambda c: graph[c]['peak_deflection']['0.25']) == rank


@pytest.mark.realtime
def test_realtime_preview_run_meets_the_preview_targets(sim_run):
    """Real time, a process per node, 1 um sensor noise: the controller runs the preview law on the samples
    while the load is on the beam, every tick answered, and the run meets the preview targets (0.25 m
    <= 10 % of no control, every sensor <= 25 %, |u| <= 3.2 V). What makes that hold on a loaded machine:
    the plan designed in a worker process and a design that holds 0-26 ms of command delay
    (docs/results/preview_realtime.md: 8 of 8 runs with two processes spinning beside them)."""
    cfg = params.load()
    none = simulate(cfg, Scenario.single(cfg, 0.371, 0.55), 'none', noise_m=1e-6).metrics()['peak_deflection']
    out = sim_run('--mass', '0.371', '--speed', '0.55', '--control', 'preview', '--clock', 'realtime',
                  '--set', 'simulation.sensor_noise_m=1e-6', '--trace')
    trace = out['trace']
    on_beam = [mode for mode, x in zip(trace['mode'], trace['load_position'], strict=True)
               if x is not None and 0.0 <= x <= 0.6]                  # NaN (no load) is null in JSON
    assert len(on_beam) >= 0.9 * (0.6 / 0.55) / 0.015 and set(on_beam) == {'preview'}
    assert out['missed_ticks'] == 0 and len(trace['tick']) == out['ticks']
    pct = {x: 100 * out['peak_deflection'][x] / none[x] for x in none}
    assert pct['0.25'] <= 10.0 and max(pct.values()) <= 25.0, pct
    assert out['peak_voltage'] <= 3.2


@pytest.mark.realtime
def test_realtime_run_keeps_66_7_hz_on_every_periodic_topic(sim_run, tmp_path):
    scenario = tmp_path / 'ten_seconds.yaml'
    scenario.write_text('loads:\n  - {mass_kg: 0.509, speed_m_s: 0.55, entry_s: 0.5}\nt_after_s: 8.4\n')
    out = sim_run('--scenario', str(scenario), '--clock', 'realtime')
    assert out['ticks'] >= 666 and out['missed_ticks'] == 0
    for topic in ('/beam/deflection', '/shaker/command', '/shaker/status'):
        rate = out['rates'][topic]
        assert rate['count'] >= 666
        assert rate['mean_period_wall_s'] == pytest.approx(0.015, rel=0.01), (topic, rate)
        assert rate['mean_period_stamp_s'] == pytest.approx(0.015, rel=0.01), (topic, rate)


def test_single_process_and_composed_graphs_give_the_same_run(sim_run):
    multi = sim_run('--mass', '0.371', '--speed', '0.55', '--control', 'tv')
    single = sim_run('--mass', '0.371', '--speed', '0.55', '--control', 'tv', '--single-process')
    composed = sim_run('--mass', '0.371', '--speed', '0.55', '--control', 'tv', '--compose', 'estimator',
                       'controller', 'shaker_driver')
    assert set(composed['exit_codes']) == {'sim_plant', 'light_gate', 'recorder', 'container'}
    for run in (single, composed):
        for key in ('0.15', '0.25', '0.35'):
            assert run['peak_deflection'][key] == pytest.approx(multi['peak_deflection'][key], rel=1e-9)
        assert run['ticks'] == multi['ticks'] and run['missed_ticks'] == 0


@pytest.mark.parametrize('speed', [0.22, 0.95])
def test_time_stretched_gain_tracks_the_gain_for_the_exact_speed(speed, ros_domain, tmp_path):
    """Paper Fig. 16, through the graph: the gain the controller node applied (schedule at 0.55 m/s,
    stretched to the speed the light gates measured) against the gain designed for that speed."""
    cfg = params.load().updated({'controller.mode': 'tv', 'controller.design': 'continuous'})
    run = run_graph(cfg, Scenario.single(cfg, 0.509, speed), single_process=True, domain=ros_domain, trace=True,
                    run_dir=tmp_path / 'run')
    trace = run['trace']
    tv = [i for i, m in enumerate(trace['mode']) if m == 'tv']
    position = np.array([trace['load_position'][i] for i in tv])
    applied = np.array([trace['gain'][i][0] for i in tv])
    d = Design(cfg)
    tau = np.linspace(0.0, 1.0, cfg.controller.schedule_points)
    exact = (d.tv(0.509, speed, tau) * d.mask)[:, 0]
    expected = np.interp(position / cfg.beam.length_m, tau, exact)
    body = position < 0.95 * cfg.beam.length_m
    error = np.abs(applied[body] - expected[body]).max() / np.abs(expected[body]).max()
    assert len(tv) > 20
    # docs/model.md, sec. 9: continuous design 0.044 at 0.22 m/s, 0.774 at 0.95 m/s (offline)
    assert error < (0.06 if speed < 0.55 else 0.85), error


def test_a_killed_sim_run_leaves_no_node_behind(ros_env, tmp_path):
    """Each node gets SIGTERM when the process that launched it dies (PR_SET_PDEATHSIG), even by SIGKILL; so does
    its node server."""
    import signal
    import subprocess
    import sys
    import time

    run_dir = tmp_path / 'run'
    proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.cli', 'sim-run', '--mass', '0.5', '--speed', '0.3',
                             '--clock', 'realtime', '--no-record', '--run-dir', str(run_dir)], env=ros_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def alive(pid: str) -> bool:
        """A node process, running (not a zombie): named after its node (forked from the node server, its
        command line is the server's)."""
        try:
            return (Path('/proc') / pid / 'comm').read_text().strip() in NODE_NAMES and \
                (Path('/proc') / pid / 'stat').read_text().split(') ')[1][0] != 'Z'
        except OSError:             # gone
            return False

    def nodes() -> list[str]:
        """The run's node processes: the sim-run's children (it adopts them) that are nodes."""
        try:
            children = (Path('/proc') / str(proc.pid) / 'task' / str(proc.pid) / 'children').read_text().split()
        except OSError:
            return []
        return [pid for pid in children if alive(pid)]

    deadline = time.monotonic() + 120
    while len(nodes()) < 5 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)          # polling the process table: nothing to wait on
    started = nodes()
    assert len(started) == 5, 'the five nodes did not start'
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30
    while any(map(alive, started)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in started if alive(pid)]


def test_sim_run_with_one_gain_mass_applies_that_gain_as_the_offline_simulator_does(sim_run):
    """--gain-mass (controller.gain_mass_kg): the 0.509 kg load gets the 0.261 kg gain in the graph, with
    the peak of the offline run on the same schedule."""
    cfg = params.load().updated({'controller.gain_mass_kg': 0.261})
    scenario = Scenario.single(cfg, 0.509, 0.3)
    offline = simulate(cfg, scenario, 'tv', schedule=gains_for(cfg, scenario.loads, 'schedule')).metrics()
    scheduled = simulate(params.load(), scenario, 'tv',
                         schedule=gains_for(params.load(), scenario.loads, 'schedule')).metrics()
    out = sim_run('--mass', '0.509', '--speed', '0.3', '--control', 'tv', '--gain-mass', '0.261', '--trace')
    masses = {m for m, mode in zip(out['trace']['schedule_mass'], out['trace']['mode'], strict=True) if mode == 'tv'}
    assert masses == {0.261}
    peak = out['peak_deflection']['0.25']
    assert peak == pytest.approx(offline['peak_deflection']['0.25'], rel=1e-6)
    assert abs(peak - scheduled['peak_deflection']['0.25']) > 1e-3 * peak      # not the scheduled gain


@pytest.mark.parametrize('control', ['tv', 'preview'])
def test_the_graph_identifies_the_mass_as_the_offline_simulator_and_replay_reproduces_it(sim_run, control):
    """controller.mass_source identified: the controller starts from the prior (0.385 kg) for a 0.26 kg
    load, publishes the mass it identifies on /load/mass and takes it up, as offline; replay reproduces
    every command from the recorded estimate."""
    from cli_runs import movingmass

    from movingmass_ros.io.bag import read_bag

    cfg = params.load()
    scenario = Scenario.single(cfg, 0.26, 0.6)
    offline = simulate(cfg, scenario, control, mass_source='identified',
                       schedule=gains_for(cfg, scenario.loads, 'schedule') if control == 'tv' else None)
    out = sim_run('--mass', '0.26', '--speed', '0.6', '--control', control, '--set',
                  'controller.mass_source=identified')
    assert out['missed_ticks'] == 0
    none = simulate(cfg, scenario, 'none').metrics()['peak_deflection']['0.25']
    # within 1 % of the no-control peak, as every lockstep run (its passage may reach the controller a tick late)
    assert abs(out['peak_deflection']['0.25'] - offline.metrics()['peak_deflection']['0.25']) <= 0.01 * none
    (identified,) = [m.msg for m in read_bag(out['bags'][0], ['/load/mass']) if m.msg.source == 'identified']
    assert identified.passage_id == 1 and identified.mass == pytest.approx(offline.identified[0].mass_kg, rel=1e-3)
    assert identified.mass == pytest.approx(0.26, rel=0.05)
    again = json.loads(movingmass(None, 'replay', out['bags'][0], '--json').stdout)
    assert again['reproduced'], again['max_command_difference_v']


def test_a_passage_sharing_the_beam_is_not_identified_in_the_graph_and_keeps_its_announced_mass(sim_run, tmp_path):
    """Two balls on the beam at once (core's test_mass_id has the same scenario offline): the controller node
    identifies only the first, logs why the second is not, and controls both as the offline simulator."""
    import yaml

    from movingmass_ros.io.bag import read_bag
    from movingmass_ros.scenario import scenario_from_dict

    doc = {'loads': [{'mass_kg': 0.509, 'speed_m_s': 0.3, 'entry_s': 0.6},
                     {'mass_kg': 0.261, 'speed_m_s': 0.55, 'entry_s': 1.4}]}
    path = tmp_path / 'two.yaml'
    path.write_text(yaml.safe_dump(doc))
    cfg = params.load()
    scenario = scenario_from_dict(doc, cfg)
    offline = simulate(cfg, scenario, 'preview', mass_source='identified')
    none = simulate(cfg, scenario, 'none').metrics()['peak_deflection']['0.25']
    out = sim_run('--scenario', path, '--control', 'preview', '--mass-source', 'identified')
    assert out['missed_ticks'] == 0
    assert abs(out['peak_deflection']['0.25'] - offline.metrics()['peak_deflection']['0.25']) <= 0.01 * none
    assert out['peak_deflection']['0.25'] <= 0.1 * none, out['peak_deflection']['0.25'] / none
    identified = [m.msg for m in read_bag(out['bags'][0], ['/load/mass']) if m.msg.source == 'identified']
    assert [m.passage_id for m in identified] == [1]
    log = (Path(out['run_dir']) / 'controller.log').read_text()
    assert 'passage 2: mass not identified: passage 1 is on the beam' in log


def test_a_graph_on_a_truth_apart_from_the_model_equals_the_offline_simulator_and_its_bag_records_it(sim_run):
    """--truth-set shaker.force_constant: the plant node integrates the truth, the controller designs on the
    model (as offline); the bag's metadata holds the overlay."""
    from movingmass_ros.analysis.replay import load_run
    from movingmass_ros.truth import truth_config

    cfg = params.load()
    overlay = {'shaker.force_constant': 0.7 * cfg.shaker.force_constant, 'beam.damping_ratio': 0.04}
    scenario = Scenario.single(cfg, 0.509, 0.3)
    offline = simulate(cfg, scenario, 'preview', truth=truth_config(cfg, overlay)).metrics()
    model = simulate(cfg, scenario, 'preview').metrics()
    none = simulate(cfg, scenario, 'none').metrics()['peak_deflection']['0.25']
    out = sim_run('--mass', '0.509', '--speed', '0.3', '--control', 'preview',
                  *[a for name, value in overlay.items() for a in ('--truth-set', f'{name}={value!r}')])
    assert out['truth'] == pytest.approx(overlay) and out['missed_ticks'] == 0
    graph, expected = out['peak_deflection']['0.25'], offline['peak_deflection']['0.25']
    assert abs(graph - expected) <= 0.01 * none, (graph, expected, none)
    assert abs(expected - model['peak_deflection']['0.25']) > 0.02 * none      # the truth does change the passage
    assert load_run(out['bag']).truth == pytest.approx(overlay)


def test_the_simulated_lasers_publish_their_samples_between_the_ticks_and_the_bag_records_them(sim_run):
    """/beam/deflection_raw at simulation.raw_rate_hz (1 kHz: 15 samples a tick): the truth between the samples
    (the plant's own pieces, offline) with the sensors' noise, the first of each tick the tick's truth; the
    ticks' samples keep their own noise stream (the same as with the raw stream off)."""
    from movingmass_ros.core.plant import SampledPlant

    cfg = params.load().updated({'simulation.sensor_noise_m': 1e-6})
    out = sim_run('--mass', '0.4', '--speed', '0.5', '--control', 'tv', '--set', 'simulation.sensor_noise_m=1e-6')
    raw = {m.msg.tick: m.msg for m in read_bag(out['bag'], ['/beam/deflection_raw'])}
    status = {m.msg.tick: m.msg.voltage for m in read_bag(out['bag'], ['/shaker/status'])}
    truth = {m.msg.tick: np.array(m.msg.deflection) for m in read_bag(out['bag'], ['/sim/deflection_true'])}
    plant = SampledPlant(cfg, Scenario.single(cfg, 0.4, 0.5))
    assert sorted(raw) == list(range(plant.n_ticks)) and out['missed_ticks'] == 0
    assert {m.sample_rate_hz for m in raw.values()} == {1000.0} and {len(m.deflection) for m in raw.values()} == {45}
    # the offline truth within each tick, from the graph's own tick states and applied voltages
    x = np.zeros(plant.model.n_states)
    worst = 0.0
    for k in range(plant.n_ticks):
        u, u_prev = status.get(k, 0.0), status.get(k - 1, 0.0)
        times = plant.t[k] + np.arange(15) * 1e-3
        expected = plant.within_tick(k, x, u, u_prev, times) @ plant.C_sensors.T
        got = np.array(raw[k].deflection).reshape(15, 3)
        worst = max(worst, float(np.max(np.abs(got - expected))))
        assert np.allclose(expected[0], truth[k], atol=1e-12)
        x = plant.step(k, x, u, u_prev)
    assert worst < 6e-6, f'raw samples {worst * 1e6:.2f} um from the offline truth (bound: 6 sigma of 1 um)'
    without = sim_run('--mass', '0.4', '--speed', '0.5', '--control', 'tv', '--set', 'simulation.sensor_noise_m=1e-6',
                      '--set', 'simulation.raw_rate_hz=0')
    assert not list(read_bag(without['bag'], ['/beam/deflection_raw']))
    samples = [[list(m.msg.deflection) for m in read_bag(run['bag'], ['/beam/deflection'])] for run in (out, without)]
    assert samples[0] == samples[1], 'the raw stream changed the ticks\' samples'


def test_an_excitation_run_of_the_graph_is_identified_from_its_bag(sim_run, tmp_path):
    """sim-run --control excite (the configured 40 s multisine, the empty beam) then `movingmass identify BAG`:
    the simulated rig is config/rig.yaml, so the identified static gain and poles are the model's; the overlay
    is a ROS 2 parameter file. A passage's bag is not an excitation: one line, exit 2."""
    import subprocess
    import sys

    from movingmass_ros.core.identify import poles

    cfg = params.load()
    out = sim_run('--control', 'excite')
    assert out['missed_ticks'] == 0 and out['peak_voltage'] == pytest.approx(cfg.controller.excitation_amplitude_v)
    overlay = tmp_path / 'identified.yaml'
    res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'identify', out['bag'], '--out', str(overlay),
                          '--figure', str(tmp_path / 'fig'), '--json'], capture_output=True, text=True, timeout=300,
                         check=True)
    found = json.loads(res.stdout)
    assert found['figures'] == [str(tmp_path / 'fig' / 'frf.png'), str(tmp_path / 'fig' / 'residual.png')]
    assert all(Path(f).stat().st_size > 10_000 for f in found['figures']), found['figures']
    f_model, _zeta = poles(cfg, 8)
    gain = cfg.shaker.force_constant * cfg.shaker.input_gain / cfg.shaker.pole_rad_s
    assert abs(found['static_gain_n_per_v'] / gain - 1) <= 0.01, found['static_gain_n_per_v']
    assert np.allclose(found['frequencies_hz'], f_model, rtol=0.005), (found['frequencies_hz'], f_model)
    assert found['residual'] < 0.05 and set(found['uncertainty']) == set(found['parameters'])
    assert params.read_parameter_file(overlay) == pytest.approx(found['parameters'])
    passage = sim_run('--mass', '0.4', '--speed', '0.8', '--control', 'none')
    bad = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'identify', passage['bag']], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.strip().endswith('not an excitation (no command of controller mode '
                                                                'excite)'), bad.stderr


def test_identify_refuses_an_excitation_with_a_load_against_the_limit_or_with_a_dead_laser(sim_run, tmp_path):
    """Short excitations the checks refuse before any fit: one line naming the reason, exit 2."""
    import subprocess
    import sys

    cases = [(('--mass', '0.4', '--speed', '0.8', '--set', 'controller.excitation_duration_s=3'),
              'a load was announced during the excitation (passage 1)'),
             (('--set', 'controller.excitation_duration_s=3', '--set', 'controller.excitation_amplitude_v=4.0'),
              'the voltage reached the limit (4 V)')]
    dead = tmp_path / 'dead_laser.yaml'           # the laser at 0.25 m reports an error code throughout
    dead.write_text('loads: []\nt_after_s: 3.5\nfaults:\n  sensors:\n    - {kind: error, sensors: [1], start_s: 0.0, '
                    'duration_s: .inf}\n')
    cases.append((('--scenario', dead, '--set', 'controller.excitation_duration_s=3'),
                  'sensor at 0.25 m did not move (no valid or varying sample): a dead laser'))
    for args, reason in cases:
        bag = sim_run('--control', 'excite', *map(str, args))['bag']
        res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'identify', bag], capture_output=True,
                             text=True, timeout=120)
        lines = res.stderr.strip().splitlines()
        assert res.returncode == 2 and len(lines) == 1 and reason in lines[0], res.stderr
