"""live_view: the rig's topics to Foxglove while the rig runs (foxglove-sdk's WebSocket server).

Forwards every topic a bag records (deflection, modal state, command, shaker status, controller
diagnostics, gate pulses, passages, masses, the series plan; the simulated truth in simulation) and
/diagnostics, each as the serialized message it received with its ROS 2 message definition, to every
Foxglove client connected to ``ws://HOST:PORT`` (``live_view.host``, ``live_view.port``). Open it in
Foxglove ("Open connection", Foxglove WebSocket) with the layout config/movingmass.layout.json, which
opens the bags too.

The live view is never on the control path: a node of its own (its own process under the launch files),
subscribed like the recorder, no publisher but its readiness and health; the SDK queues
``live_view.backlog`` messages per client and drops the oldest for one that does not read, so a slow or
absent viewer costs the loop nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray

from movingmass_ros.core.health import OK, Health
from movingmass_ros.io.live_view import LiveServer
from movingmass_ros.nodes.base import DIAGNOSTICS as ROS_DIAGNOSTICS
from movingmass_ros.nodes.base import RigNode
from movingmass_ros.nodes.common import DEFLECTION, RAW, run
from movingmass_ros.nodes.readiness import InputWatch
from movingmass_ros.nodes.recording import RECORDED

# What is forwarded: the bags' topics but the clock and the raw laser samples (between the ticks: 2.5 kHz
# of data a live plot does not show), and the nodes' /diagnostics.
FORWARDED: dict[str, tuple[type, str, Any]] = {
    **{topic: spec for topic, spec in RECORDED.items() if topic not in ('/clock', RAW)},
    ROS_DIAGNOSTICS: (DiagnosticArray, 'diagnostic_msgs/msg/DiagnosticArray', 10),
}


class LiveViewNode(RigNode):
    """The ``live_view`` node (the module docstring says what it does).

    Raises:
        DeviceError: ``live_view.host``:``live_view.port`` cannot be listened on.
    """

    NODE_NAME = 'live_view'

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        host, port = self.settings['host'], self.settings['port']
        self.server = LiveServer({topic: spec[1] for topic, spec in FORWARDED.items()}, host=host, port=port,
                                 backlog=self.settings['backlog'], name=f'movingmass_ros {self.get_namespace()}')
        self.subs = {topic: self.create_subscription(cls, topic, self.failures.wrap(self._forwarder(topic)), qos,
                                                     raw=True)
                     for topic, (cls, _, qos) in FORWARDED.items()}
        self.inputs = InputWatch(self, {DEFLECTION: self.subs[DEFLECTION]}, self.auth)
        self.get_logger().info(f'live view on ws://{host}:{self.server.port} ({len(FORWARDED)} topics): open it in '
                               f'Foxglove with the layout config/movingmass.layout.json')

    def _forwarder(self, topic: str) -> Callable[[bytes], None]:
        def forward(data: bytes) -> None:
            self.server.forward(topic, data, self.get_clock().now().nanoseconds)
        return forward

    def health(self) -> Health:
        """The address, the viewers subscribed and the messages forwarded."""
        clients, subscriptions = self.server.viewers()
        return Health(OK, f'{clients} viewer(s)' if clients else 'no viewer',
                      {'address': f'ws://{self.server.host}:{self.server.port}', 'viewers': str(clients),
                       'subscriptions': str(subscriptions), 'messages forwarded': str(self.server.forwarded)})

    def hardware_id(self) -> str:
        """The WebSocket address."""
        return f'ws://{self.server.host}:{self.server.port}'

    def close(self) -> None:
        """Stop the server (viewers are disconnected)."""
        self.server.close()


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros live_view``); the exit code."""
    return run(LiveViewNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
