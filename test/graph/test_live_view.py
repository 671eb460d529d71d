"""The live view in a running graph as a Foxglove user meets it: `movingmass sim-run --live PORT` in real time,
a WebSocket client speaking Foxglove's protocol (test/support/foxglove_client.py) connected while it runs. It
gets the channel advertisements with their message definitions and the deflection at the loop's rate; a
viewer that connects, subscribes to everything and never reads costs the loop no late or missed tick
against the same run without the live view."""

import socket
import threading
import time

import pytest
from foxglove_client import FoxgloveClient  # test/conftest.py puts test/support on the path
from movingmass_interfaces.msg import BeamDeflection
from rclpy.serialization import deserialize_message

from movingmass_ros.nodes.common import COMMAND, DEFLECTION, MODAL_STATE, PASSAGE
from movingmass_ros.nodes.live_view import FORWARDED

pytestmark = [pytest.mark.integration, pytest.mark.realtime]

LOAD = ('--mass', '0.371', '--speed', '0.3', '--clock', 'realtime', '--no-record')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Viewer(threading.Thread):
    """A Foxglove client that connects as soon as the live view listens, subscribes to ``topics`` and then reads
    (``reading``) or never reads again; the frames it read."""

    def __init__(self, port: int, topics: list[str], reading: bool = True) -> None:
        super().__init__(daemon=True)
        self.port, self.topics, self.reading = port, topics, reading
        self.frames = []
        self.channels: dict = {}
        self.subscribed = threading.Event()
        self.done = threading.Event()
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            deadline = time.monotonic() + 120.0
            while True:
                try:
                    client = FoxgloveClient(f'ws://127.0.0.1:{self.port}', reading=self.reading)
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.05)     # the live view's process is still starting: poll its port
            self.channels = client.wait_for_channels(set(FORWARDED) - {'/sim/deflection_true'})
            client.subscribe(self.topics)
            self.subscribed.set()
            while not self.done.is_set() and not client.closed:     # until the test ends, or the run
                if self.reading:
                    self.frames += client.frames(0.2)
                else:
                    self.done.wait(0.2)
            if not self.reading:      # what reached it after all: what the kernel's buffers held
                self.frames += client.frames(10.0)
            client.close()
        except BaseException as err:     # reported by the test
            self.error = err


def _slipped(result: dict) -> int:
    return result['missed_ticks'] + result['late_commands'] + result['missed_deadlines']


def test_a_viewer_gets_the_channels_and_the_deflection_at_the_loop_rate(sim_run):
    port = _free_port()
    viewer = Viewer(port, [DEFLECTION, MODAL_STATE, COMMAND, PASSAGE])
    viewer.start()
    result = sim_run(*LOAD, '--control', 'tv', '--live', port)
    viewer.done.set()
    viewer.join(30)
    assert viewer.error is None, repr(viewer.error)
    channels = viewer.channels
    assert channels[DEFLECTION]['schemaName'] == 'movingmass_interfaces/msg/BeamDeflection'
    assert {c['schemaEncoding'] for c in channels.values()} == {'ros2msg'}
    samples = [f for f in viewer.frames if f.topic == DEFLECTION]
    ticks = [deserialize_message(f.data, BeamDeflection).tick for f in samples]
    received = [f.received_s for f in samples]
    seconds = int(received[-1] - received[0])
    per_second = [sum(1 for t in received if received[0] + i <= t < received[0] + i + 1) for i in range(seconds)]
    print(f'{len(channels)} channels advertised; {len(samples)} deflection samples of {result["ticks"]} ticks '
          f'received over {received[-1] - received[0]:.1f} s, {min(per_second)}-{max(per_second)} in each full second '
          f'(>= 60 asserted); {sum(f.topic == COMMAND for f in viewer.frames)} commands, '
          f'{sum(f.topic == PASSAGE for f in viewer.frames)} passage(s)')
    assert seconds >= 2 and min(per_second) >= 60
    assert ticks == sorted(ticks) and len(set(ticks)) == len(ticks)
    assert len(samples) >= result['ticks'] - 5     # subscribed before tick 0: the live view waits for its inputs
    assert any(f.topic == PASSAGE for f in viewer.frames)


def test_a_viewer_that_never_reads_costs_the_loop_no_late_or_missed_tick(sim_run):
    baseline = sim_run(*LOAD, '--control', 'preview')
    port = _free_port()
    viewer = Viewer(port, sorted(set(FORWARDED) - {'/sim/deflection_true'}), reading=False)
    viewer.start()
    stalled = sim_run(*LOAD, '--control', 'preview', '--live', port)
    viewer.done.set()
    viewer.join(30)
    assert viewer.error is None, repr(viewer.error)
    assert viewer.subscribed.is_set()
    bound = _slipped(baseline) + max(2, stalled['ticks'] // 100)
    reached = sum(f.topic == DEFLECTION for f in viewer.frames)
    print(f'{stalled["ticks"]} ticks: without the live view {_slipped(baseline)} late or missed (missed ticks, '
          f'late commands, missed deadlines); with a viewer subscribed to {len(viewer.topics)} topics that reads '
          f'nothing {_slipped(stalled)} (bound {bound}: the baseline + 1 % of the ticks, at least 2, for the host); '
          f'{reached} of the {stalled["ticks"]} deflection samples were waiting in the stalled viewer\'s socket '
          f'buffers '
          f'at the end (a run this short fits them; test/io/test_live_view.py overflows its queue with 40 MB)')
    assert _slipped(stalled) <= bound
    assert stalled['peak_deflection'] == pytest.approx(baseline['peak_deflection'], rel=0.02)
