"""The container's command line: the nodes it runs, --help, a bad node name (one line, exit 2)."""

import subprocess
import sys


def _container(*args, env=None):
    return subprocess.run([sys.executable, '-m', 'movingmass_ros.nodes.container', *args], capture_output=True,
                          text=True, timeout=60, env=env)


def test_help_names_the_usage_and_every_composed_nodes_settings():
    res = _container('estimator', 'shaker_driver', 'light_gate', '--help')
    assert res.returncode == 0
    assert 'usage: ros2 run movingmass_ros container [NODE ...] --ros-args' in res.stdout
    assert 'settings of light_gate' in res.stdout and 'watchdog_timeout_s' in res.stdout
    assert 'settings of controller' not in res.stdout


def test_a_node_it_does_not_know_is_refused_with_the_known_ones():
    res = _container('estimator', 'controlller')
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        'container: controlller: the nodes are controller, estimator, light_gate, live_view, recorder, '
        'sensor_driver, shaker_driver, sim_plant']


def test_every_node_has_help(ros_env):
    for node in ('controller', 'estimator', 'light_gate', 'recorder', 'sensor_driver', 'shaker_driver', 'sim_plant'):
        res = subprocess.run([sys.executable, '-m', f'movingmass_ros.nodes.{node}', '--help'], capture_output=True,
                             text=True, timeout=60, env=ros_env)
        assert res.returncode == 0 and f'usage: ros2 run movingmass_ros {node} --ros-args' in res.stdout, res.stderr
