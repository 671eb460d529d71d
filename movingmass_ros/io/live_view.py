"""The live view's server: the rig's topics to Foxglove over a WebSocket while the rig runs.

A :class:`LiveServer` is foxglove-sdk's WebSocket server (the Foxglove WebSocket protocol, subprotocol
``foxglove.sdk.v1``) with one channel per topic, each carrying its ROS 2 message definition (schema
encoding ``ros2msg``, messages in CDR, exactly as the bags hold them), so Foxglove decodes a live run as
it decodes a bag and one layout serves both. A message is handed over as the serialized bytes a
subscription received; the SDK queues it for each subscribed client (``backlog`` messages, the oldest
dropped when a client does not read), so a slow or absent viewer costs the caller one queue push,
never a wait.
"""

from __future__ import annotations

import threading
from collections.abc import Mapping

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener

from movingmass_ros.errors import DeviceError
from movingmass_ros.io.bag.definitions import typestore

DEFAULT_BACKLOG = 1024
"""Messages queued per client before the oldest is dropped (the SDK's default)."""


class _Subscriptions(ServerListener):
    """The server's listener: how many (client, channel) subscriptions are open now (SDK threads call it)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._open: set[tuple[int, int]] = set()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self._lock:
            self._open.add((client.id, channel.id))

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self._lock:
            self._open.discard((client.id, channel.id))

    def count(self) -> tuple[int, int]:
        """(clients with a subscription, subscriptions)."""
        with self._lock:
            return len({client for client, _ in self._open}), len(self._open)


class LiveServer:
    """A Foxglove WebSocket server with a channel per topic.

    Args:
        topics: topic -> its ROS 2 type name ('movingmass_interfaces/msg/BeamDeflection'); each type must be
            known to the bags' typestore (the package's messages, std_msgs, diagnostic_msgs, ...).
        host: the address to listen on (127.0.0.1: this machine only).
        port: the TCP port (0: a free one, then :attr:`port` says which).
        backlog: messages queued per client before the oldest is dropped.
        name: the server's name, shown by Foxglove.

    Raises:
        DeviceError: the address cannot be listened on (naming it and why).
    """

    def __init__(self, topics: Mapping[str, str], *, host: str, port: int, backlog: int = DEFAULT_BACKLOG,
                 name: str = 'movingmass_ros') -> None:
        store = typestore()
        self._context = foxglove.Context()     # its own: two servers in one process do not share channels
        self._listener = _Subscriptions()
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                                 server_listener=self._listener, message_backlog_size=backlog)
        except RuntimeError as err:
            raise DeviceError(f'live view: cannot listen on {host}:{port}: {err}') from None
        self.host = host
        self._channels: dict[str, foxglove.Channel] = {}
        for topic, msgtype in topics.items():
            text, _ = store.generate_msgdef(msgtype, ros_version=2)
            schema = foxglove.Schema(name=msgtype, encoding='ros2msg', data=text.encode())
            self._channels[topic] = foxglove.Channel(topic, message_encoding='cdr', schema=schema,
                                                     context=self._context)
        self.forwarded = 0
        self._closed = False

    @property
    def port(self) -> int:
        """The TCP port the server listens on."""
        return int(self._server.port)

    def viewers(self) -> tuple[int, int]:
        """(clients subscribed to at least one channel, subscriptions open)."""
        return self._listener.count()

    def forward(self, topic: str, data: bytes, log_ns: int) -> None:
        """One serialized message of ``topic``, logged at ``log_ns`` (ns since the epoch of the caller's clock)."""
        self._channels[topic].log(data, log_time=log_ns)
        self.forwarded += 1

    def close(self) -> None:
        """Stop the server (clients are disconnected); idempotent."""
        if not self._closed:
            self._closed = True
            self._server.stop()
