"""The node server (runtime/node_server.py) on its own: a real server process forking real processes; what each
gets (its argv, environment, log, the descriptors kept at their numbers, its name), that it is this process's
child (its exit code read with waitpid, SIGKILL seen as -9), and that a wait for one still running times out."""

import json
import os
import signal
import subprocess
from pathlib import Path

import pytest

from movingmass_ros.runtime.node_server import NodeServer

SUPPORT = Path(__file__).resolve().parents[1] / 'support'


@pytest.fixture
def server():
    env = {**os.environ, 'PYTHONPATH': f'{SUPPORT}{os.pathsep}{os.environ.get("PYTHONPATH", "")}'}
    node_server = NodeServer(env, ['numpy', 'node_probe'])
    yield node_server, env
    node_server.close()


def _start(server, env, tmp_path, name, **probe):
    log = (tmp_path / f'{name}.log').open('w')
    key = os.memfd_create('probe-key')
    os.write(key, b'the run key')
    try:
        node = server.start('node_probe', ['node_probe', '--ros-args', '-p', 'x:=1'],
                            {**env, 'PROBE': name, 'PROBE_FD': str(key), **probe}, log.fileno(), (key,), name)
    finally:
        log.close()
        os.close(key)
    return node, tmp_path / f'{name}.log'


def test_a_forked_node_gets_its_argv_environment_log_descriptors_and_name_and_is_our_child(server, tmp_path):
    node_server, env = server
    node, log = _start(node_server, env, tmp_path, 'controller', PROBE_EXIT='3')
    code = node.wait(timeout=60)
    said = json.loads(log.read_text())
    print(f'exit {code}; the node said {said}')
    assert code == 3
    assert said == {'argv': ['node_probe', '--ros-args', '-p', 'x:=1'], 'probe': 'controller', 'ppid': os.getpid(),
                    'comm': 'controller', 'passed': 'the run key', 'numpy_loaded': True}


def test_a_node_still_running_times_out_a_wait_and_a_kill_is_its_exit_code(server, tmp_path):
    node_server, env = server
    node, _log = _start(node_server, env, tmp_path, 'estimator', PROBE_SLEEP='60')
    with pytest.raises(subprocess.TimeoutExpired):
        node.wait(timeout=0.2)
    assert node.poll() is None
    node.kill()
    assert node.wait(timeout=30) == -signal.SIGKILL
    node.send_signal(signal.SIGTERM)         # gone: nothing to signal, no error
