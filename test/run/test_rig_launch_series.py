"""A series at the rig as rig.launch.py starts it, on emulated hardware: the six nodes of the rig's graph, a
process each, with config/rig.yaml and what the launch sets on top of it (``graph.rig_settings``: the laser
ports, the nidaqmx backends of the light gate and the shaker driver); ILD1700 lasers emulated on pseudo-terminals
(test/support/ild1700_emulator.py), the gates' counter and the shaker's analog output on the stand-in nidaqmx
(test/fakes). `movingmass series` runs a two-passage plan on it as an operator does: when it says "roll the ball",
the test rolls it (the counter's gate separation, then the ball's static deflection under the lasers). The
recorder's split per passage and pre-trigger are the rig file's own: the test sets neither."""

import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from ild1700_emulator import Laser  # test/conftest.py puts test/support on the path

from movingmass_ros import params
from movingmass_ros.analysis.replay import load_run
from movingmass_ros.graph import RIG, rig_settings
from movingmass_ros.io.ild1700 import VALUE_MAX, encode
from movingmass_ros.paths import default_config
from movingmass_ros.run.launcher import Processes, RunFiles, RunKey

pytestmark = [pytest.mark.integration, pytest.mark.realtime]

FAKES = Path(__file__).resolve().parents[1] / 'fakes'
REST = 8000                # counts: the lasers' rest reading, mid-range
MASS, SPEED = 0.371, 0.5
G = 9.81
SILENT_S = 60.0
OPERATOR_S = 2.0
"""From "roll the ball" to the ball through the gates: longer than the recorder's pre-trigger (1.2 s), so a
passage's bag does not begin inside the previous one's deflection (whose estimator history a replay, which
starts from rest, could not know)."""


class Ball:
    """The ball the operator rolls: its static deflection at ``x_m`` while it is on the beam (Euler-Bernoulli,
    simply supported, a point load m g), none before and after."""

    def __init__(self, cfg):
        self.length, self.ei = cfg.beam.length_m, cfg.beam.flexural_rigidity_n_m2
        self.gates = cfg.light_gates
        self.entry_s = float('inf')

    def deflection_m(self, x_m: float, t_s: float) -> float:
        a = SPEED * (t_s - self.entry_s)
        if not 0.0 <= a <= self.length:
            return 0.0
        near, far = (x_m, self.length - a) if x_m <= a else (self.length - x_m, a)
        return -MASS * G * far * near * (self.length**2 - far**2 - near**2) / (6.0 * self.ei * self.length)

    def roll(self, separations: Path) -> None:
        """The ball through both gates now (the counter's gate-1 -> gate-2 time, read by the light gate within
        5 ms), onto the beam ``distance_to_beam_m`` later."""
        staged = separations.with_suffix('.new')
        staged.write_text(f'{self.gates.spacing_m / SPEED}\n')
        staged.replace(separations)
        self.entry_s = time.monotonic() + self.gates.distance_to_beam_m / SPEED


def _laser(ball: Ball, x_m: float, range_m: float) -> Laser:
    per_count = range_m * 1.02 / VALUE_MAX
    # direction -1 (the rig file's): a growing distance is a downward deflection
    return Laser(lambda t, _i: encode(REST + round(-ball.deflection_m(x_m, t) / per_count)), clock=time.monotonic)


def _next_line(lines: queue.Queue, series: subprocess.Popen, files: RunFiles) -> str | None:
    """The series' next line; after SILENT_S without one the series is interrupted (as Ctrl-C) and the test
    fails with what the nodes logged last."""
    try:
        return lines.get(timeout=SILENT_S)
    except queue.Empty:
        threads = subprocess.run(['ps', '-eLo', 'pid,tid,cls,rtprio,pcpu,stat,wchan:20,comm', '--sort=-pcpu'],
                                 capture_output=True, text=True, check=False).stdout.splitlines()[:15]
        series.send_signal(signal.SIGINT)
        last = []
        with contextlib.suppress(queue.Empty):
            while (line := lines.get(timeout=10.0)) is not None:
                last.append(line.rstrip())
        tails = {n.name: files.log(n.name).read_text(errors='replace').splitlines()[-5:] for n in RIG}
        pytest.fail(f'the series said nothing for {SILENT_S:g} s; after Ctrl-C it said {last}; the nodes\' last '
                    f'lines: {tails}; the busiest threads: {threads}')


def _params(cfg, key: RunKey, ports: list[str], bags: Path) -> dict:
    """config/rig.yaml with the run's key, and what rig.launch.py sets on top of it."""
    doc = yaml.safe_load(default_config().read_text())
    doc['/**']['ros__parameters']['security']['key_file'] = key.path
    # The emulated lasers are threads of this process at normal priority, which SCHED_FIFO nodes on two shared
    # cores may starve (real lasers are not on the rig's CPU): two of ~15 runs under the full real-time tier
    # hung after the first passage with the rig file's priority 50.
    doc['/**']['ros__parameters']['scheduling']['fifo_priority'] = 0
    for node, values in rig_settings(ports, 'cDAQ1Mod1/ctr0', ['/cDAQ1Mod1/PFI0', '/cDAQ1Mod1/PFI1'],
                                     'cDAQ1Mod2/ao0', str(bags)).items():
        doc.setdefault(node, {'ros__parameters': {}})['ros__parameters'].update(values)
    return doc


def _series_on_the_rig(tmp_path, ros_env, options, on_line):
    """The rig's graph on emulated hardware and `movingmass series` on it (``options`` added), ``on_line(line,
    ball, separations)`` called on every line it says; (what it said, its exit code and stderr, the nodes'
    exit codes, the ball, the DAQ's log)."""
    cfg = params.load()
    ball = Ball(cfg)
    range_m = params.node_settings('sensor_driver', {})['measuring_range_m']
    lasers = [_laser(ball, x, range_m) for x in cfg.sensors.positions_m]
    key = RunKey()
    files = RunFiles(tmp_path / 'run')
    files.params_file.write_text(yaml.safe_dump(_params(cfg, key, [las.path for las in lasers], tmp_path / 'bags')))
    separations, daq_log = tmp_path / 'separations.txt', tmp_path / 'daq.jsonl'
    env = {**ros_env, 'PYTHONPATH': f'{FAKES}{os.pathsep}{ros_env.get("PYTHONPATH", "")}',
           'FAKE_NIDAQMX_SEPARATIONS': str(separations), 'FAKE_NIDAQMX_LOG': str(daq_log)}
    for las in lasers:
        las.start()
    processes = Processes(RIG, files, env, pass_fds=(key.fd,))
    said: list[str] = []
    try:
        err = (tmp_path / 'series.err').open('w')     # a file, not a pipe nobody reads: its logs never block it
        series = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.cli', 'series', '--mass', str(MASS),
                                   '--speed', str(SPEED), '--control', 'none', 'tv', '--series-id', 'rig_emulated',
                                   '--runs-root', str(tmp_path / 'out'), '--set', f'security.key_file={key.path}',
                                   *options], env=ros_env, stdout=subprocess.PIPE, stderr=err, text=True,
                                  pass_fds=(key.fd,))
        lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=lambda: [*map(lines.put, series.stdout), lines.put(None)], daemon=True).start()
        while (line := _next_line(lines, series, files)) is not None:      # what the operator reads
            said.append(line.rstrip())
            processes.check()
            on_line(line, ball, separations)
        code = series.wait(timeout=60)
        err.close()
    finally:
        exits = processes.stop()
        for las in lasers:
            las.stop.set()
        key.close()
    print('\n'.join(said))
    return said, code, (tmp_path / 'series.err').read_text(), exits, ball, daq_log


def _check_passages(said, ball, tmp_path, cfg):
    """Both passages recorded as the rig file splits them, each replayed to its commands; the peak voltage."""
    assert '[1/2] roll the 0.371 kg ball at 0.5 m/s (none, repeat 1)' in said
    assert '[2/2] roll the 0.371 kg ball at 0.5 m/s (tv, repeat 1)' in said
    assert 'replay reproduces 2 of 2 passages; report: ' in said[-1]
    bags = [line.split('recorded ')[1] for line in said if line.startswith('  recorded ')]
    assert len(bags) == 2 and all(Path(b).parent == tmp_path / 'bags' for b in bags)
    peak_emulated = -ball.deflection_m(0.25, ball.entry_s + 0.3 / SPEED)     # the ball at mid-span
    doc = yaml.safe_load(default_config().read_text())['recorder']['ros__parameters']
    commanded = 0.0
    for step, bag in enumerate(bags):
        run = load_run(bag)
        recorded = float(run.t[-1] - run.t[0])
        peak = float(np.nanmax(np.abs(run.w[:, 1])))
        print(f'passage {step + 1} ({run.requested_mode}): bag of {recorded:.2f} s (pre-trigger '
              f'{doc["pre_trigger_s"]} s + {cfg.beam.length_m / SPEED:.1f} s on the beam + settle {doc["settle_s"]} s '
              f'from the rig file), peak |w(0.25 m)| {peak * 1e3:.3f} mm against {peak_emulated * 1e3:.3f} mm emulated')
        assert run.series[:2] == ('rig_emulated', step) and run.requested_mode == ('none', 'tv')[step]
        assert recorded >= doc['pre_trigger_s'] + cfg.beam.length_m / SPEED + doc['settle_s'] - 0.1
        assert peak == pytest.approx(peak_emulated, rel=0.02)
        commanded = max(commanded, float(np.nanmax(np.abs(run.u_command))))
    return commanded


@pytest.mark.timeout(300)
def test_a_two_passage_series_on_the_rig_graph_of_the_rig_file(tmp_path, ros_env):
    def operator(line, ball, separations):
        if ' roll the ' in line or 'roll it again' in line:
            time.sleep(OPERATOR_S)    # the operator fetches the ball: the beam is at rest by then
            ball.roll(separations)

    said, code, errors, exits, ball, daq_log = _series_on_the_rig(tmp_path, ros_env, [], operator)
    assert code == 0, errors[-3000:] + '\n'.join(said)
    assert exits == {n.name: 0 for n in RIG}, exits
    commanded = _check_passages(said, ball, tmp_path, params.load())
    writes = [json.loads(line)['data'] for line in daq_log.read_text().splitlines() if '"write"' in line]
    print(f'the shaker driver wrote {len(writes)} voltages to the analog output, peak {max(map(abs, writes)):.4f} V '
          f'(the controller\'s commands in the bags: {commanded:.4f} V), the last {writes[-1]} V')
    assert commanded > 0.01 and max(map(abs, writes)) == pytest.approx(commanded, abs=1e-12)
    assert writes[-1] == 0.0


@pytest.mark.timeout(300)
def test_without_the_gates_the_series_announces_each_passage_and_says_when_the_ball_must_enter(tmp_path, ros_env):
    """`series --announce 2.5`: the counter never fires; the command announces each passage itself and says when
    the ball must enter the beam; the operator lets it enter then (the emulated ball, on the graph's clock)."""
    def operator(line, ball, _separations):
        if 'no gates: let it enter the beam in ' in line:
            entry = float(line.rsplit(' at ', 1)[1].removesuffix(' s\n').removesuffix(' s'))
            ball.entry_s = time.monotonic() + (entry - time.time())

    said, code, errors, exits, ball, _ = _series_on_the_rig(tmp_path, ros_env, ['--announce', '2.5'], operator)
    assert code == 0, errors[-3000:] + '\n'.join(said)
    assert exits == {n.name: 0 for n in RIG}, exits
    assert sum('no gates: let it enter the beam in 2.5 s' in line for line in said) == 2
    commanded = _check_passages(said, ball, tmp_path, params.load())
    print(f'tv on the announced passage: peak {commanded:.4f} V')
    assert commanded > 0.01
