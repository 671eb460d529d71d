"""The live view's server (io/live_view.py) as Foxglove sees it: a real foxglove-sdk server on loopback and a
WebSocket client speaking Foxglove's protocol (test/support/foxglove_client.py); no nodes."""

import time

import pytest
from foxglove_client import FoxgloveClient  # test/conftest.py puts test/support on the path
from movingmass_interfaces.msg import BeamDeflection, ModalState
from rclpy.serialization import deserialize_message, serialize_message

from movingmass_ros.errors import DeviceError
from movingmass_ros.io.bag import typestore
from movingmass_ros.io.live_view import LiveServer

TOPICS = {'/beam/deflection': 'movingmass_interfaces/msg/BeamDeflection',
          '/beam/modal_state': 'movingmass_interfaces/msg/ModalState',
          '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}


@pytest.fixture
def server():
    live = LiveServer(TOPICS, host='127.0.0.1', port=0, backlog=64)
    yield live
    live.close()


def _deflection(tick: int) -> BeamDeflection:
    msg = BeamDeflection(tick=tick, sensor_position=[0.15, 0.25, 0.35], deflection=[-1e-4 * tick, 2e-5, 3e-6],
                         valid=[True, True, False], sample_count=[1, 1, 0])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 15_000_000 * tick
    return msg


def test_each_topic_is_advertised_with_its_ros2_message_definition_as_the_bags_hold_it(server):
    client = FoxgloveClient(f'ws://127.0.0.1:{server.port}')
    try:
        channels = client.wait_for_channels(set(TOPICS))
    finally:
        client.close()
    store = typestore()
    for topic, msgtype in TOPICS.items():
        channel = channels[topic]
        assert (channel['encoding'], channel['schemaName'], channel['schemaEncoding']) == ('cdr', msgtype, 'ros2msg')
        assert channel['schema'] == store.generate_msgdef(msgtype, ros_version=2)[0], topic
    assert client.server_info['name'] == 'movingmass_ros'


def test_a_subscribed_viewer_gets_the_bytes_forwarded_in_order_and_decodes_them(server):
    client = FoxgloveClient(f'ws://127.0.0.1:{server.port}')
    try:
        client.wait_for_channels(set(TOPICS))
        client.subscribe(['/beam/deflection'])
        deadline = time.monotonic() + 30.0
        while server.viewers() != (1, 1) and time.monotonic() < deadline:
            client.frames(0.02)
        assert server.viewers() == (1, 1), server.viewers()
        sent = [serialize_message(_deflection(k)) for k in range(50)]
        for k, data in enumerate(sent):
            server.forward('/beam/deflection', data, 1_000_000_000 + k)
            other = serialize_message(ModalState(tick=k))
            server.forward('/beam/modal_state', other, 1_000_000_000 + k)      # not subscribed to
        frames = client.frames(10.0, count=50)
    finally:
        client.close()
    print(f'{len(frames)} frames of 50 forwarded; every one /beam/deflection, in order, byte for byte')
    assert [f.topic for f in frames] == ['/beam/deflection'] * 50
    assert [f.data for f in frames] == sent
    assert [f.log_ns for f in frames] == [1_000_000_000 + k for k in range(50)]
    assert deserialize_message(frames[7].data, BeamDeflection).deflection[0] == pytest.approx(-7e-4)


def test_a_viewer_that_does_not_read_costs_the_forwarder_no_wait_and_a_reading_one_still_gets_everything(server):
    """A stalled client's queue drops its oldest messages (backlog 64 here); forward() never waits on it."""
    stalled = FoxgloveClient(f'ws://127.0.0.1:{server.port}', reading=False)
    stalled.wait_for_channels(set(TOPICS))
    stalled.subscribe(list(TOPICS))      # and never reads again
    reader = FoxgloveClient(f'ws://127.0.0.1:{server.port}')
    try:
        reader.wait_for_channels(set(TOPICS))
        deadline = time.monotonic() + 30.0
        while server.viewers()[0] < 1 and time.monotonic() < deadline:
            reader.frames(0.02)
        payload = serialize_message(_deflection(1)) + bytes(2000)        # ~2 kB a message, 40 MB in all
        started = time.monotonic()
        for k in range(20_000):
            server.forward('/beam/deflection', payload, k)
        spent = time.monotonic() - started
        reader.subscribe(['/beam/deflection'])
        while server.viewers() != (2, 4) and time.monotonic() < deadline:
            reader.frames(0.02)
        for k in range(50):     # fewer than the backlog
            server.forward('/beam/deflection', payload, 10**9 + k)
        frames = [f for f in reader.frames(10.0, count=50) if f.log_ns >= 10**9]
    finally:
        reader.close()
        stalled.close()
    print(f'20000 messages (40 MB) forwarded beside a viewer that reads none in {spent:.2f} s '
          f'({spent / 20_000 * 1e6:.1f} us each); the reading viewer then got {len(frames)} of 50')
    assert [f.log_ns for f in frames] == [10**9 + k for k in range(50)]


def test_an_address_in_use_is_refused_naming_it(server):
    with pytest.raises(DeviceError, match=rf'live view: cannot listen on 127\.0\.0\.1:{server.port}: .*in use'):
        LiveServer(TOPICS, host='127.0.0.1', port=server.port)
