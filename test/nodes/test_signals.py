"""Stopping node processes as an operator and `ros2 launch` do: SIGINT once, SIGINT twice, SIGTERM.

Every node of the simulated graph runs as its own process (the shaker driver on the NI-DAQmx backend
of test/fakes, which logs every write); once they have all found each other the signal goes to each.
Each must exit 0, with no abort or traceback, the shaker driver writing 0 V before it closes.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from movingmass_interfaces.msg import BeamDeflection

from movingmass_ros.auth import Authenticator, load_key
from movingmass_ros.graph import SIM
from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS
from movingmass_ros.nodes.readiness import ReadinessBoard

RIG = Path(__file__).resolve().parents[2] / 'config' / 'rig.yaml'
FAKES = Path(__file__).resolve().parents[1] / 'fakes'
BAD_OUTPUT = ('Traceback', 'terminate called', 'error_already_set', '[FATAL]', 'Failed to publish log message')
NAMES = [n.name for n in SIM]


def _start_graph(tmp_path, env):
    env = dict(env, PYTHONPATH=os.pathsep.join([str(FAKES), env.get('PYTHONPATH', '')]),
               FAKE_NIDAQMX_LOG=str(tmp_path / 'daq.jsonl'))
    common = ['--params-file', str(RIG), '-p', f'security.key_file:={tmp_path / "control.key"}']
    own = {'shaker_driver': ['-p', 'backend:=nidaqmx'], 'recorder': ['-p', f'root:={tmp_path / "runs"}'],
           'sim_plant': ['-p', 'clock_mode:=realtime']}
    procs = {}
    for name in NAMES:
        log = (tmp_path / f'{name}.log').open('w')
        procs[name] = subprocess.Popen([sys.executable, '-m', f'movingmass_ros.nodes.{name}', '--ros-args', *common,
                                        *own.get(name, [])], env=env, stdout=log, stderr=subprocess.STDOUT)
        log.close()
    return procs


def _wait_until_all_ready(domain, procs, key_file, timeout_s=120.0):
    """Every node but the plant reports its inputs matched (authentically: the nodes' key), and the plant
    publishes the samples."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('signal_probe', context=context)
    board = ReadinessBoard(node, Authenticator(load_key(str(key_file))))
    samples = node.create_subscription(BeamDeflection, DEFLECTION, lambda _m: None, STREAM_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout_s
    try:
        while board.not_ready(NAMES[1:]) or samples.get_publisher_count() < 1:
            assert time.monotonic() < deadline, f'not ready: {board.not_ready(NAMES[1:])}'
            assert all(p.poll() is None for p in procs.values()), {n: p.poll() for n, p in procs.items()}
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _stacks(proc, log: Path, timeout_s: float = 10.0) -> str:
    """The stacks a hung node prints on SIGUSR1 (nodes.signals), from its log."""
    before = log.stat().st_size
    proc.send_signal(signal.SIGUSR1)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and 'most recent call first' not in log.read_text(errors='replace')[before:]:
        time.sleep(0.05)                  # a file being written: nothing to wait on but its content
    return log.read_text(errors='replace')[before:][-6000:]


@pytest.mark.integration
def test_sigusr1_prints_every_threads_stack_and_the_node_runs_on(tmp_path, ros_env):
    """The stacks of a running node on SIGUSR1 (as an operator would ask a hung one), then it stops on SIGINT."""
    log = tmp_path / 'light_gate.log'
    with log.open('w') as out:
        proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.nodes.light_gate', '--ros-args',
                                 '--params-file', str(RIG)], env=ros_env, stdout=out, stderr=subprocess.STDOUT)
    try:
        while 'light_gate' not in log.read_text(errors='replace') and proc.poll() is None:
            time.sleep(0.05)              # its first log line: the node is built and spinning
        stacks = _stacks(proc, log)
        print(stacks[-800:])
        assert 'Current thread' in stacks and 'in run_nodes' in stacks, stacks       # the main thread's frames
        assert proc.poll() is None, 'SIGUSR1 stopped the node'
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.integration
@pytest.mark.parametrize('signals', [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM,)],
                         ids=['sigint', 'sigint-twice', 'sigterm'])
def test_every_node_exits_cleanly_on_the_signals_the_shaker_at_0_v(signals, tmp_path, ros_env):
    procs = _start_graph(tmp_path, ros_env)
    try:
        _wait_until_all_ready(int(ros_env['ROS_DOMAIN_ID']), procs, tmp_path / 'control.key')
        sent = time.monotonic()
        for sig in signals:
            for proc in procs.values():
                proc.send_signal(sig)
            time.sleep(0.01)                       # the second Ctrl-C of an operator, 10 ms later
        took = {}
        for name, proc in procs.items():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pytest.fail(f'{name} still running 30 s after {[s.name for s in signals]}; where it is:\n'
                            f'{_stacks(proc, tmp_path / f"{name}.log")}')
            took[name] = time.monotonic() - sent
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
    logs = {name: (tmp_path / f'{name}.log').read_text(errors='replace') for name in NAMES}
    for name, proc in procs.items():
        assert proc.returncode == 0, f'{name}: exit {proc.returncode}\n{logs[name][-1500:]}'
        assert not [bad for bad in BAD_OUTPUT if bad in logs[name]], f'{name}:\n{logs[name][-1500:]}'
    assert max(took.values()) < 10.0, took          # the 2 s, with room for a loaded CI machine
    calls = [json.loads(line) for line in (tmp_path / 'daq.jsonl').read_text().splitlines()]
    writes = [c for c in calls if c['call'] == 'write']
    assert writes and writes[-1]['data'] == 0.0 and calls[-1]['call'] == 'close', calls[-3:]
    assert 'bag closed' in logs['recorder']
