"""A Foxglove WebSocket client for the live view's tests (the protocol Foxglove speaks, subprotocol
foxglove.sdk.v1, over the `websockets` package): the server's channel advertisements, subscriptions,
and the binary message frames (opcode 1, subscription id u32, log time u64 ns, the message bytes)."""

from __future__ import annotations

import json
import socket
import struct
import time
from dataclasses import dataclass, field
from urllib.parse import urlsplit

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01


@dataclass
class Frame:
    """One message the server sent: on ``topic``, logged at ``log_ns``, its serialized ``data``."""

    topic: str
    log_ns: int
    data: bytes
    received_s: float


@dataclass
class FoxgloveClient:
    """Connected to ``url``; ``channels``: topic -> the advertised channel (id, encoding, schema, ...). A client
    not ``reading`` stops taking frames off its socket once one is queued, and its socket's receive buffer is
    4 kB (a viewer that hangs: the server's queue for it fills within a few hundred messages)."""

    url: str
    reading: bool = True
    channels: dict[str, dict] = field(default_factory=dict)
    server_info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = urlsplit(self.url)
        sock = socket.socket()
        if not self.reading:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)     # before connect: the window it offers
        try:
            sock.connect((where.hostname, where.port))
        except OSError:
            sock.close()
            raise
        self.ws: ClientConnection = connect(self.url, sock=sock, subprotocols=[SUBPROTOCOL], open_timeout=30,
                                            max_size=None,
                                            max_queue=None if self.reading else 1, close_timeout=1,
                                            legacy=True)
        self._topic_of: dict[int, str] = {}
        self.closed = False

    def wait_for_channels(self, topics: set[str], timeout_s: float = 30.0) -> dict[str, dict]:
        """Read the control messages until every topic is advertised; the channels."""
        deadline = time.monotonic() + timeout_s
        while not topics <= set(self.channels):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f'not advertised in {timeout_s} s: {sorted(topics - set(self.channels))}')
            self._take(self.ws.recv(timeout=remaining))
        return self.channels

    def subscribe(self, topics: list[str]) -> None:
        """Subscribe to these advertised topics (subscription id = the channel id)."""
        subs = [{'id': self.channels[t]['id'], 'channelId': self.channels[t]['id']} for t in topics]
        self._topic_of.update({self.channels[t]['id']: t for t in topics})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def frames(self, duration_s: float, count: int | None = None) -> list[Frame]:
        """The message frames received over the next ``duration_s``, or until ``count`` came, or until the server
        closed the connection (then ``closed``; control messages taken on the way)."""
        out: list[Frame] = []
        end = time.monotonic() + duration_s
        while (remaining := end - time.monotonic()) > 0 and (count is None or len(out) < count):
            try:
                item = self.ws.recv(timeout=remaining)
            except TimeoutError:
                break
            except ConnectionClosed:
                self.closed = True
                break
            frame = self._take(item)
            if frame is not None:
                out.append(frame)
        return out

    def _take(self, item: str | bytes) -> Frame | None:
        if isinstance(item, str):
            msg = json.loads(item)
            if msg['op'] == 'serverInfo':
                self.server_info = msg
            elif msg['op'] == 'advertise':
                self.channels.update({c['topic']: c for c in msg['channels']})
            return None
        if item[0] != MESSAGE_DATA:
            return None
        sub, log_ns = struct.unpack_from('<IQ', item, 1)
        return Frame(self._topic_of[sub], log_ns, bytes(item[13:]), time.monotonic())

    def close(self) -> None:
        self.ws.close()
