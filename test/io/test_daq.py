"""NI-DAQmx backends against a stand-in of the nidaqmx package (test/fakes), and without it."""

import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from movingmass_interfaces.msg import ShakerCommand, ShakerStatus
from rclpy.node import Node

from movingmass_ros import params
from movingmass_ros.auth import Authenticator, load_key
from movingmass_ros.errors import DeviceError
from movingmass_ros.io import daq
from movingmass_ros.nodes.common import COMMAND, STATUS, STREAM_QOS

FAKES = Path(__file__).resolve().parents[1] / 'fakes'


@pytest.fixture
def fake_nidaqmx(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(FAKES))
    for name in [m for m in sys.modules if m == 'nidaqmx' or m.startswith('nidaqmx.')]:
        monkeypatch.delitem(sys.modules, name)
    log = tmp_path / 'calls.jsonl'
    monkeypatch.setenv('FAKE_NIDAQMX_LOG', str(log))
    monkeypatch.setenv('FAKE_NIDAQMX_SEPARATIONS', str(tmp_path / 'sep.txt'))
    return log


def _calls(log):
    return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []


def test_analog_output_writes_volts_and_zero_on_close(fake_nidaqmx):
    out = daq.NidaqmxOutput(4.0, 'cDAQ1Mod2/ao0')
    out.write(1.25)
    out.close()
    calls = _calls(fake_nidaqmx)
    assert calls[1] == {'call': 'add_ao_voltage_chan', 'channel': 'cDAQ1Mod2/ao0', 'min': -4.0, 'max': 4.0}
    assert [c['data'] for c in calls if c['call'] == 'write'] == [0.0, 1.25, 0.0]
    assert calls[-1]['call'] == 'close'


def test_gate_counter_turns_separations_into_two_pulses(fake_nidaqmx, tmp_path):
    gates = daq.NidaqmxGates('cDAQ1Mod1/ctr0', ('/cDAQ1Mod1/PFI0', '/cDAQ1Mod1/PFI1'), 0.67)
    (tmp_path / 'sep.txt').write_text('0.25\n')
    assert gates.poll(10.0) == [(0, 9.75), (1, 10.0)]
    assert gates.poll(10.1) == []
    start = next(c for c in _calls(fake_nidaqmx) if c['call'] == 'start')
    assert start['terms'] == ['/cDAQ1Mod1/PFI0', '/cDAQ1Mod1/PFI1']


def test_missing_driver_is_a_clear_device_error(monkeypatch):
    monkeypatch.setitem(sys.modules, 'nidaqmx', None)
    with pytest.raises(DeviceError, match='the nidaqmx package is not installed'):
        daq.NidaqmxOutput(4.0, 'ao0')


@pytest.mark.integration
def test_shaker_driver_node_drives_the_analog_output(ros_env, ros_domain, tmp_path):
    log = tmp_path / 'calls.jsonl'
    cfg = params.load().updated({'security.key_file': str(tmp_path / 'control.key')})
    auth = Authenticator(load_key(cfg.security.key_file))          # the test commands as the controller does
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(params.parameter_file(cfg, {'shaker_driver': {'backend': 'nidaqmx'}})))
    env = {**ros_env, 'FAKE_NIDAQMX_LOG': str(log), 'PYTHONPATH': f'{FAKES}{os.pathsep}{ros_env.get("PYTHONPATH", "")}'}
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = Node('daq_test', context=context)
    pub = node.create_publisher(ShakerCommand, COMMAND, STREAM_QOS)
    status: list[ShakerStatus] = []
    node.create_subscription(ShakerStatus, STATUS, status.append, STREAM_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.nodes.shaker_driver', '--ros-args',
                             '--params-file', str(path)], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stderr.read().decode()
        pub.publish(auth.sign(COMMAND, ShakerCommand(tick=1, voltage=2.0)))
        pub.publish(auth.sign(COMMAND, ShakerCommand(tick=2, voltage=9.0)))          # beyond +-4 V
        def tripped_after_commands():
            oks = [i for i, s in enumerate(status) if s.watchdog == ShakerStatus.WATCHDOG_OK]
            return len(oks) >= 2 and any(s.watchdog == ShakerStatus.WATCHDOG_TRIPPED for s in status[oks[-1]:])

        while not tripped_after_commands() and time.monotonic() < deadline:  # commands stop: the watchdog trips
            executor.spin_once(timeout_sec=0.05)
    finally:
        proc.send_signal(2)
        proc.wait(timeout=10)
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    ok = [s for s in status if s.watchdog == ShakerStatus.WATCHDOG_OK]
    assert [s.voltage for s in ok[:2]] == [2.0, 4.0] and ok[1].faults & ShakerStatus.FAULT_SATURATED
    last = status[-1]
    assert last.voltage == 0.0 and last.faults & ShakerStatus.FAULT_STALE_COMMAND and last.backend == 'nidaqmx'
    writes = [c['data'] for c in _calls(log) if c['call'] == 'write']
    first = writes.index(2.0)
    assert set(writes[:first]) == {0.0} and writes[first + 1] == 4.0   # 0 V until commanded, then 2 V, 4 V
    ramp = writes[first + 2:]
    assert all(a >= b for a, b in itertools.pairwise(ramp)) and ramp[-1] == 0.0  # ramped to 0 V
