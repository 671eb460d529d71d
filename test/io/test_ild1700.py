"""ILD1700 protocol, and the sensor_driver node against emulated lasers on pseudo-terminals."""

import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
import yaml
from ild1700_emulator import Laser, Timeline  # test/conftest.py puts test/support on the path
from movingmass_interfaces.msg import BeamDeflection, BeamDeflectionRaw
from rclpy.node import Node
from std_srvs.srv import Trigger

from movingmass_ros import params
from movingmass_ros.io.ild1700 import Decoder, TickAverager, distance_m, encode
from movingmass_ros.nodes.common import DEFLECTION, RAW, STREAM_QOS


def test_manual_example_and_round_trip():
    assert encode(2099) == bytes((0x90, 0x33))  # the ILD1700 manual's example
    dec = Decoder()
    assert dec.feed(b''.join(encode(v) for v in (0, 2099, 16383, 8191))) == [0, 2099, 16383, 8191]
    assert distance_m(16368, 0.02) == pytest.approx(0.02 * (1.02 - 0.01))


def test_resync_after_a_lost_byte():
    stream = b''.join(encode(v) for v in (1000, 2000, 3000, 4000))
    dec = Decoder()
    lost_low = stream[:3] + stream[4:]          # the low byte of 2000 is lost
    assert dec.feed(lost_low) == [1000, 3000, 4000] and dec.dropped == 1
    dec = Decoder()
    lost_high = stream[:2] + stream[3:]         # the high byte of 2000 is lost
    assert dec.feed(lost_high[:3]) + dec.feed(lost_high[3:]) == [1000, 3000, 4000] and dec.dropped == 1


def test_tick_average_error_codes_and_range():
    avg = TickAverager(0.02, -1.0, 0.008)
    avg.set_tare([distance_m(8000, 0.02)])
    avg.add([8100, 8100, 8120])
    reading = avg.take()
    expected = -(np.mean([distance_m(v, 0.02) for v in (8100, 8100, 8120)]) - distance_m(8000, 0.02))
    assert reading.valid and reading.samples == 3 and reading.deflection_m == pytest.approx(expected)
    avg.add([8100, 16375])
    assert not avg.take().valid
    assert avg.take().reason == 'no sample in the tick'
    avg.add([16000])
    far = avg.take()
    assert not far.valid and 'out of range' in far.reason
    raw = avg.samples([8100, 16375, 8000])          # each sample tared, an error code NaN
    assert raw[0] == pytest.approx(-(distance_m(8100, 0.02) - distance_m(8000, 0.02))) and np.isnan(raw[1])
    assert raw[2] == 0.0
    assert all(np.isnan(TickAverager(0.02, 1.0, 0.008).samples([8100, 8200])))   # not tared yet


def _answer(executor, client, request, timeout_s=30.0):
    """A service's answer, the executor spun until it comes (None after ``timeout_s``)."""
    future = client.call_async(request)
    deadline = time.monotonic() + timeout_s
    while not future.done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return future.result()


def _stop(proc, lasers, executor, context):
    """The driver process, the emulated lasers and the test's ROS context, stopped."""
    proc.terminate()
    proc.wait(timeout=10)
    for las in lasers:
        las.stop.set()
    executor.shutdown()
    rclpy.try_shutdown(context=context)


@pytest.mark.integration
def test_sensor_driver_on_pseudo_terminals(ros_env, ros_domain, tmp_path):
    rest, step = 8000, 8200
    lost = {'done': False}

    def steady(t, i):                      # rest, then a step down after 1 s; one byte lost at 1.5 s
        b = encode(rest if t < 1.0 else step)
        if t > 1.5 and not lost['done']:
            lost['done'] = True
            return b[:1]
        return b

    def faulty(t, i):                      # error codes (no target) between 1.0 and 1.5 s
        return encode(16380 if 1.0 < t < 1.5 else rest)

    def stops(t, i):                       # sends nothing after 1.2 s
        return encode(rest) if t < 1.2 else b''

    lasers = [Laser(steady), Laser(faulty), Laser(stops)]
    cfg = params.load()
    doc = params.parameter_file(cfg, {'sensor_driver': {
        'ports': [las.path for las in lasers], 'direction': [1.0, 1.0, 1.0], 'tare_s': 0.3}})
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = Node('laser_test', context=context)
    got: list[tuple[float, BeamDeflection]] = []
    Timeline.start = None

    def received(m):
        if Timeline.start is None:
            Timeline.start = time.monotonic()
        got.append((time.monotonic(), m))

    node.create_subscription(BeamDeflection, DEFLECTION, received, STREAM_QOS)
    raw: list[BeamDeflectionRaw] = []
    node.create_subscription(BeamDeflectionRaw, RAW, raw.append, STREAM_QOS)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)
    for las in lasers:
        las.start()
    step_m = distance_m(step, 0.02) - distance_m(rest, 0.02)

    def at_the_end(m: BeamDeflection) -> bool:
        """The state the scripts end in: sensor 0 at the step, sensor 1 valid again, sensor 2 stale."""
        return m.valid[0] and abs(m.deflection[0] - step_m) < 1e-7 and m.valid[1] and not m.valid[2]

    def ended() -> bool:
        """20 ticks in the end state, after 2 s of the scripts' time. On a loaded machine the driver may
        publish the lasers' backlog late: the end is told by what the messages say, not by when they came."""
        return Timeline.now() >= 2.0 and len(got) >= 20 and all(at_the_end(m) for _, m in got[-20:])

    started = time.monotonic()
    proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.nodes.sensor_driver', '--ros-args',
                             '--params-file', str(path)], env=ros_env, stderr=subprocess.PIPE)
    try:
        while time.monotonic() - started < 25 and not ended():
            executor.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stderr.read().decode()
        client = node.create_client(Trigger, '/sensor_driver/tare')      # as `ros2 service call` asks
        assert client.wait_for_service(timeout_sec=20), 'no /sensor_driver/tare'
        tare = _answer(executor, client, Trigger.Request())
    finally:
        _stop(proc, lasers, executor, context)

    msgs = [m for _, m in got]
    assert msgs and all(list(m.sensor_position) == [0.15, 0.25, 0.35] for m in msgs)
    assert not any(m.valid[0] for m in msgs[:10])                      # taring first
    s0 = [m.deflection[0] for m in msgs if m.valid[0]]
    assert s0, 'sensor 0 never valid'
    assert min(abs(d) for d in s0) < 1e-7                               # at rest after the tare
    assert ended(), f'not 20 ticks at the step (sensor 0), valid (1) and stale (2) within 25 s: {msgs[-1]}'
    first = next(i for i, d in enumerate(s0) if abs(d - step_m) < 1e-7)
    assert max(abs(d - step_m) for d in s0[first:]) < 1e-7              # the step, exact, the lost byte's tick too
    counts = [m.sample_count[0] for m in msgs if m.valid[0]]
    assert np.median(counts) > 20                                       # ~37 samples per 15 ms tick
    flags1 = [m.valid[1] for m in msgs]
    assert True in flags1 and False in flags1[flags1.index(True):]      # invalid during the error codes...
    assert flags1[-1]                                                   # ...and valid again after
    assert not msgs[-1].valid[2] and msgs[-1].sample_count[2] == 0      # the stopped sensor is stale
    # a tare on demand needs every laser's unbroken window: the stopped one has none, so nothing changes
    assert not tare.success and 'sensor 2: 0 readings of 750' in tare.message, tare.message

    # the raw samples: each tick's tared samples at the lasers' rate, the rows aligned at the tick's end
    assert raw and {m.sample_rate_hz for m in raw} == {2500.0} and {m.tick for m in raw} >= {m.tick for m in msgs[5:-5]}
    blocks = {m.tick: np.asarray(m.deflection).reshape(-1, 3) for m in raw}
    at_step = [b[:, 0] for k, b in blocks.items() if k in {m.tick for m in msgs if m.valid[0]
                                                            and abs(m.deflection[0] - step_m) < 1e-7}]
    assert at_step and all(np.nanmax(np.abs(col - step_m)) < 1e-7 for col in at_step if np.isfinite(col).any())
    assert np.median([b.shape[0] for b in blocks.values()]) > 20                  # ~37 rows a tick
    erroring = [blocks[m.tick][:, 1] for m in msgs if not m.valid[1] and m.tick in blocks and m.tick > 30]
    assert erroring and any(np.isnan(col).all() for col in erroring)            # error codes: NaN


@pytest.mark.integration
def test_the_sensor_driver_is_a_managed_node_its_lifecycle_opens_publishes_and_stops(ros_env, ros_domain, tmp_path):
    """With autostart false the driver waits unconfigured: `configure` opens the ports, `activate` starts the
    ticks (a tare first), `deactivate` stops them and keeps the ports; through the lifecycle services, as
    `ros2 lifecycle set` calls them."""
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    lasers = [Laser(lambda _t, _i: encode(8000)) for _ in range(3)]
    cfg = params.load()
    doc = params.parameter_file(cfg, {'sensor_driver': {
        'ports': [las.path for las in lasers], 'direction': [1.0, 1.0, 1.0], 'tare_s': 0.1, 'autostart': False}})
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = Node('lifecycle_test', context=context)
    got: list[BeamDeflection] = []
    node.create_subscription(BeamDeflection, DEFLECTION, got.append, STREAM_QOS)
    change = node.create_client(ChangeState, '/sensor_driver/change_state')
    get = node.create_client(GetState, '/sensor_driver/get_state')
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def answer(client, request):
        return _answer(executor, client, request)

    def state():
        return answer(get, GetState.Request()).current_state.label

    for las in lasers:
        las.start()
    proc = subprocess.Popen([sys.executable, '-m', 'movingmass_ros.nodes.sensor_driver', '--ros-args',
                             '--params-file', str(path)], env=ros_env, stderr=subprocess.PIPE)
    try:
        assert change.wait_for_service(timeout_sec=30) and get.wait_for_service(timeout_sec=30)
        assert state() == 'unconfigured' and not got
        assert answer(change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE))).success
        assert state() == 'inactive' and not got
        assert answer(change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_ACTIVATE))).success
        deadline = time.monotonic() + 30
        while not any(m.valid[0] for m in got) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert state() == 'active' and any(m.valid[0] for m in got) and not got[0].valid[0]   # tared, then valid
        assert answer(change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_DEACTIVATE))).success
        assert state() == 'inactive'
        for _ in range(10):                  # the samples already sent arrive; no new tick is published
            executor.spin_once(timeout_sec=0.05)
        stopped_at = got[-1].tick
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
        assert got[-1].tick == stopped_at and proc.poll() is None
    finally:
        _stop(proc, lasers, executor, context)
