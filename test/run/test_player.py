"""`movingmass play`: a recorded bag published back onto its topics drives real nodes."""

import json
import subprocess
import sys
import time

import pytest
import rclpy
import yaml
from cli_runs import movingmass, sim_run  # test/conftest.py puts test/support on the path
from movingmass_interfaces.msg import ModalState
from rosgraph_msgs.msg import Clock

from movingmass_ros.io.bag import read_bag, run_metadata
from movingmass_ros.nodes.common import MODAL_STATE, STREAM_QOS


@pytest.fixture(scope='module')
def tv_bag(module_ros_env, tmp_path_factory):
    """A recorded time-varying run of its own (the session's recorded_runs are made in make test's first phase,
    this test runs in the second)."""
    return sim_run(module_ros_env, tmp_path_factory.mktemp('play') / 'runs', '--mass', '0.509', '--speed', '0.55',
                   '--control', 'tv', '--single-process')['bag']


@pytest.mark.integration
@pytest.mark.realtime       # --rate 2 is wall-clock: a machine busy with other tests plays it slower
def test_played_deflections_drive_a_real_estimator_to_the_recorded_modal_states(tv_bag, ros_env, tmp_path):
    bag = tv_bag
    params = tmp_path / 'recorded_params.yaml'
    recorded_params = yaml.safe_load(run_metadata(bag)['parameters_yaml'])
    recorded_params['/**']['ros__parameters']['security']['key_file'] = ''   # the run's key ended with it
    params.write_text(yaml.safe_dump(recorded_params))
    recorded = {m.msg.tick: m.msg for m in read_bag(bag, ['/beam/modal_state'])}
    deflection_log_ns = [m.log_ns for m in read_bag(bag, ['/beam/deflection'])]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('player_test', context=context)
    states, clocks = {}, []
    sub = node.create_subscription(ModalState, MODAL_STATE, lambda m: states.setdefault(m.tick, m), STREAM_QOS)
    node.create_subscription(Clock, '/clock', lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    estimator = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.nodes.estimator', '--ros-args',
                                  '--params-file', str(params)], env=ros_env, stderr=subprocess.PIPE, text=True)
    player = None
    try:
        deadline = time.monotonic() + 60
        while sub.get_publisher_count() < 1 and time.monotonic() < deadline:   # the estimator is up
            executor.spin_once(timeout_sec=0.05)
        assert estimator.poll() is None, estimator.stderr.read()
        player = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.cli', 'play', bag, '--topics',
                                   '/beam/deflection', '--rate', '2', '--wait-for', '/beam/deflection=1',
                                   '--wait-for', '/clock', '--json'],
                                  env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        last_log_ns = max(deflection_log_ns)
        while ((len(states) < len(recorded) or player.poll() is None or not clocks or clocks[-1] < last_log_ns)
               and time.monotonic() < deadline + 60):
            executor.spin_once(timeout_sec=0.05)
        out, err = player.communicate(timeout=30)
    finally:
        for proc in (player, estimator):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=30)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert player.returncode == 0, err
    result = json.loads(out)
    assert result['topics'] == {'/beam/deflection': len(recorded)} and result['unacknowledged'] == []
    # 2.5 s recorded, 1.2 s played: at --rate 4 (0.6 s) a stall of ~0.3 s (cause not found) gave 2.7x
    # in one fresh-clone make test (the other runs 3.9-4.0x)
    assert result['recorded_s'] / result['wall_s'] == pytest.approx(2.0, rel=0.25)
    assert sorted(states) == sorted(recorded)
    for tick, msg in recorded.items():         # the same filter on the same samples: the same numbers
        assert list(states[tick].q) == list(msg.q) and list(states[tick].q_dot) == list(msg.q_dot), tick
        stamp = states[tick].header.stamp
        assert (stamp.sec, stamp.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    # /clock: the log time before each sample. It keeps the last 10 (as a clock does), so a subscriber
    # that falls behind on a loaded machine misses some; those it gets are log times, in order, up to the last.
    assert clocks == sorted(set(clocks)) and set(clocks) <= set(deflection_log_ns)
    assert clocks[-1] == max(deflection_log_ns)


def test_play_names_a_topic_the_bag_does_not_have(recorded_runs, ros_env):
    res = movingmass(ros_env, 'play', recorded_runs['tv']['bag'], '--topics', '/nope', check=False)
    assert res.returncode == 2
    (line,) = res.stderr.strip().splitlines()
    assert 'no topic /nope; it has /beam/deflection' in line


def test_play_of_an_unclosed_bag_says_how_to_complete_it(recorded_runs, ros_env, tmp_path):
    import shutil

    bag = tmp_path / 'unclosed'
    shutil.copytree(recorded_runs['tv']['bag'], bag)
    (bag / 'metadata.yaml').unlink()
    res = movingmass(ros_env, 'play', bag, check=False)
    assert res.returncode == 2 and f'movingmass bag recover {bag}' in res.stderr


def test_play_refuses_a_bad_wait_for(recorded_runs, ros_env):
    res = movingmass(ros_env, 'play', recorded_runs['tv']['bag'], '--wait-for', '/beam/deflection=zero', check=False)
    assert res.returncode == 2 and "--wait-for '/beam/deflection=zero'" in res.stderr
