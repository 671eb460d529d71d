"""The recorder in the running graph: bags of real runs, read back by rosbags and by mcap; crash
safety; write failures off the control path; replay of the recorded run."""

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from cli_runs import movingmass, sim_run  # test/conftest.py puts test/support on the path
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from movingmass_ros import params
from movingmass_ros.analysis.replay import config_of
from movingmass_ros.io.bag import MCAP_NAME, read_bag, recover, run_metadata

pytestmark = pytest.mark.integration

TICKED = ('/beam/deflection', '/sim/deflection_true', '/beam/modal_state', '/shaker/command', '/shaker/status')
ALL_TOPICS = {*TICKED, '/clock', '/controller/diagnostics', '/gate/pulse', '/load/passage', '/load/mass',
              '/recorder/status', '/run_info'}


@pytest.fixture(scope='module')
def runs(module_ros_env, tmp_path_factory):
    """A time-varying and a no-control run of 0.509 kg at 0.55 m/s, one process per node, recorded."""
    root = tmp_path_factory.mktemp('runs')
    out = {}
    for control in ('tv', 'none'):
        out[control] = sim_run(module_ros_env, root, '--mass', '0.509', '--speed', '0.55', '--control', control)
        assert out[control]['recorder_error'] == '' and out[control]['missed_ticks'] == 0
    return out


def test_rosbags_decodes_every_message_and_every_tick_is_there(runs):
    run = runs['tv']
    by_topic = {}
    for m in read_bag(run['bag']):
        by_topic.setdefault(m.topic, []).append(m)
    assert set(by_topic) == ALL_TOPICS
    K = run['ticks']
    for topic in TICKED:
        assert [m.msg.tick for m in by_topic[topic]] == list(range(K)), topic
    assert len(by_topic['/clock']) >= K
    duration = K * 0.015
    diagnostics = len(by_topic['/controller/diagnostics'])
    assert int(duration) - 1 <= diagnostics <= int(duration) + 1      # one per diagnostics_period_s = 1 s
    assert len(by_topic['/load/passage']) == 1 and by_topic['/load/passage'][0].msg.valid
    assert len(by_topic['/gate/pulse']) == 2
    (info,) = by_topic['/run_info']
    assert info.msg.run_id == Path(run['bag']).name


def test_mcap_ros2_decodes_every_message_with_header_stamps_as_publish_times(runs):
    run = runs['tv']
    counts = {}
    last = {}
    with (Path(run['bag']) / MCAP_NAME).open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            stamp = getattr(decoded, 'header', None) and decoded.header.stamp
            if topic == '/clock':
                stamp = decoded.clock
            if stamp:
                assert message.publish_time == stamp.sec * 1_000_000_000 + stamp.nanosec, topic
            previous = last.get(topic, (-1, -1))
            assert message.log_time >= previous[0] and message.publish_time >= previous[1], topic  # monotonic
            last[topic] = (message.log_time, message.publish_time)
        statistics = reader.get_summary().statistics
    info = yaml.safe_load((Path(run['bag']) / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']} == counts
    assert statistics.message_count == info['message_count'] == sum(counts.values())


def test_the_bag_carries_the_runs_parameters_versions_and_scenario(runs):
    run = runs['tv']
    meta = run_metadata(run['bag'])
    cfg = config_of(meta, run['bag'])
    assert cfg.controller.mode == 'tv'
    assert meta['schedule_hash'] == cfg.digest() == params.load().updated({'controller.mode': 'tv'}).digest()
    assert len(meta['git_revision']) in (40, 7) or meta['git_revision'] == 'unknown'
    assert yaml.safe_load(meta['scenario_yaml'])['loads'][0] == pytest.approx(
        {'mass_kg': 0.509, 'speed_m_s': 0.55, 'entry_s': run['scenario']['loads'][0]['entry_s']})
    assert '0.509kg_0.550mps_tv' in Path(run['bag']).name


def test_replay_reproduces_the_recorded_commands_and_reports_the_metrics(runs, module_ros_env):
    out = json.loads(movingmass(module_ros_env, 'replay', runs['tv']['bag'], '--baseline', runs['none']['bag'],
                                '--check', '--json').stdout)
    assert out['reproduced'] and out['max_command_difference_v'] <= 1e-12 and out['max_state_difference'] <= 1e-12
    assert out['ticks'] == runs['tv']['ticks'] and out['missed_ticks'] == 0 and out['missed_deadlines'] == 0
    for x, peak in runs['tv']['peak_deflection'].items():
        assert out['peak_deflection'][x] == pytest.approx(peak, rel=1e-12)
        assert out['relative_peak_percent'][x] == pytest.approx(100 * peak / runs['none']['peak_deflection'][x])
    assert out['peak_voltage'] == pytest.approx(runs['tv']['peak_voltage'], rel=1e-12)


def test_replay_catches_a_changed_gain(runs, module_ros_env):
    r = params.load().controller.r_weight
    res = movingmass(module_ros_env, 'replay', runs['tv']['bag'], '--set', f'controller.r_weight={1.2 * r!r}',
                     '--check', '--json', check=False)
    assert res.returncode == 1, res.stderr
    out = json.loads(res.stdout)
    assert not out['reproduced'] and out['config_changed'] and out['max_command_difference_v'] > 1e-5


def _realtime_run(ros_env, tmp_path, on_tick):
    """A 5 s real-time sim-run; ``on_tick(tick, run_dir)`` is called in this process for every deflection
    sample it receives. Returns sim-run's JSON result."""
    import rclpy
    from movingmass_interfaces.msg import BeamDeflection

    from movingmass_ros.nodes.common import DEFLECTION, STREAM_QOS

    scenario = tmp_path / 'five_seconds.yaml'
    scenario.write_text('loads:\n  - {mass_kg: 0.509, speed_m_s: 0.3, entry_s: 0.6}\nt_after_s: 2.4\n')
    run_dir = tmp_path / 'run'
    domain = int(ros_env['ROS_DOMAIN_ID'])
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('recording_test_watch', context=context)
    node.create_subscription(BeamDeflection, DEFLECTION, lambda m: on_tick(m.tick, run_dir), STREAM_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.cli', 'sim-run', '--scenario', str(scenario),
                             '--clock', 'realtime', '--run-dir', str(run_dir), '--runs-root', str(tmp_path / 'runs'),
                             '--domain', str(domain), '--json'],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while proc.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        out, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, err[-2000:]
    return json.loads(out)


def _recorder_pid(run_dir):
    res = subprocess.run(['pgrep', '-f', f'movingmass_ros.nodes.recorder --ros-args --params-file {run_dir}/'],
                         capture_output=True, text=True, check=False)
    (pid,) = res.stdout.split()
    return int(pid)


def test_a_recorder_killed_mid_run_loses_at_most_the_last_second(ros_env, tmp_path):
    killed = {}

    def kill_at_tick_150(tick, run_dir):
        if tick >= 150 and not killed:
            os.kill(_recorder_pid(run_dir), signal.SIGKILL)
            killed['tick'] = tick

    out = _realtime_run(ros_env, tmp_path, kill_at_tick_150)
    assert 'died' in out['recorder_error'] and out['missed_ticks'] == 0 and out['ticks'] >= 330  # the loop ran on
    assert not (Path(out['bag']) / 'metadata.yaml').exists()
    res = movingmass(ros_env, 'bag', 'recover', out['bag'])
    assert 'recovered' in res.stdout
    ticks = [m.msg.tick for m in read_bag(out['bag'], ['/beam/deflection'])]
    assert ticks == list(range(len(ticks)))
    lost_s = (killed['tick'] - ticks[-1]) * 0.015
    assert lost_s <= 1.0, lost_s


def test_a_full_disk_is_reported_on_the_diagnostics_and_the_loop_runs_on(ros_env, tmp_path):
    """"Full" by a file size limit on the recorder process (RLIMIT_FSIZE; Python ignores SIGXFSZ, so a
    write past it fails with EFBIG the way one on a full disk fails with ENOSPC)."""
    limited = {}

    def limit_at_tick_60(tick, run_dir):
        if tick >= 60 and not limited:
            (bag,) = (tmp_path / 'runs').iterdir()
            size = (bag / MCAP_NAME).stat().st_size + 20_000
            resource.prlimit(_recorder_pid(run_dir), resource.RLIMIT_FSIZE, (size, size))
            limited['bytes'] = size

    out = _realtime_run(ros_env, tmp_path, limit_at_tick_60)
    assert out['missed_ticks'] == 0 and out['ticks'] >= 330
    assert 'File too large' in out['recorder_error']
    assert any(f.startswith('recorder: File too large') for f in out['faults']), out['faults']
    log = (tmp_path / 'run' / 'recorder.log').read_text()
    assert 'recording failed: File too large' in log
    counts = recover(out['bag'])                 # what reached the disk is still a bag
    assert 60 - 0.5 / 0.015 <= counts['/beam/deflection'] < out['ticks']   # flushed every 0.5 s until the limit
    assert (Path(out['bag']) / MCAP_NAME).stat().st_size <= limited['bytes'] + 50_000


def test_an_unwritable_runs_root_is_reported_and_the_run_completes(ros_env, tmp_path):
    (tmp_path / 'a_file').write_text('not a directory')
    out = sim_run(ros_env, tmp_path / 'a_file' / 'runs', '--mass', '0.371', '--speed', '0.55', '--single-process')
    assert out['missed_ticks'] == 0 and 'Not a directory' in out['recorder_error']
    assert any(f.startswith('recorder: ') and 'Not a directory' in f for f in out['faults']), out['faults']


def test_passage_split_writes_one_bag_per_load(ros_env, tmp_path):
    """Each bag runs from pre_trigger_s (0.5 s) before its first gate pulse to settle_s (1 s) after its exit."""
    scenario = tmp_path / 'two_loads.yaml'
    scenario.write_text('loads:\n  - {mass_kg: 0.509, speed_m_s: 0.55, entry_s: 0.5}\n'
                        '  - {mass_kg: 0.261, speed_m_s: 0.3, entry_s: 4.0}\nt_after_s: 1.5\n')
    out = sim_run(ros_env, tmp_path / 'runs', '--scenario', scenario, '--split', 'passage', '--single-process')
    assert len(out['bags']) == 2 and out['recorder_error'] == ''
    first, second = sorted(out['bags'], key=lambda b: '0.261kg' in b)
    assert '0.509kg_0.550mps_tv' in first and '0.261kg_0.300mps_tv' in second
    for bag, exit_s in ((first, 0.5 + 0.6 / 0.55), (second, 4.0 + 0.6 / 0.3)):
        messages = list(read_bag(bag))
        ticks = [m.msg.tick for m in messages if m.topic == '/beam/deflection']
        assert ticks == list(range(ticks[0], ticks[-1] + 1))
        assert sum(m.topic == '/load/passage' for m in messages) == 1
        pulse = next(m.msg for m in messages if m.topic == '/gate/pulse' and m.msg.gate == 0)
        trigger_s = pulse.header.stamp.sec + 1e-9 * pulse.header.stamp.nanosec
        assert ticks[0] * 0.015 == pytest.approx(max(0.0, trigger_s - 0.5), abs=0.02)
        assert ticks[-1] * 0.015 == pytest.approx(exit_s + 1.0, abs=0.02)
        assert run_metadata(bag)['run_id'] == Path(bag).name


def test_passage_split_ends_a_bag_early_when_the_next_load_reaches_the_gates(ros_env, tmp_path):
    scenario = tmp_path / 'close_loads.yaml'
    scenario.write_text('loads:\n  - {mass_kg: 0.509, speed_m_s: 0.55, entry_s: 0.5}\n'
                        '  - {mass_kg: 0.261, speed_m_s: 0.3, entry_s: 3.0}\nt_after_s: 1.5\n')
    out = sim_run(ros_env, tmp_path / 'runs', '--scenario', scenario, '--split', 'passage', '--single-process')
    first, second = sorted(out['bags'], key=lambda b: '0.261kg' in b)
    ticks = {bag: [m.msg.tick for m in read_bag(bag, ['/beam/deflection'])] for bag in (first, second)}
    assert ticks[first][0] == 0 and ticks[second][0] == ticks[first][-1] + 1     # back to back: nothing lost
    assert ticks[first][-1] * 0.015 < 0.5 + 0.6 / 0.55 + 1.0
