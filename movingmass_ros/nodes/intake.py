"""What a node does with an incoming message before it acts on it, and with a callback that fails.

:class:`Intake` is one input of the control path: it checks the message's authentication tag
(``movingmass_ros.auth``), its content (the node's own check, e.g. array lengths or a speed), and its
tick and stamp (``core.admission``). A refused message is not used: it is counted (the node reports
the count in its diagnostics or status) and logged, throttled, with its reason and the nodes other
than the expected source that publish on the topic (rclpy does not say which publisher sent a
message; the graph says who publishes). An intake with a size bound (:func:`serialized_bound`) takes the
serialized message of a raw subscription (:meth:`Intake.taken`) and refuses one longer than the configured
layout can be before it is deserialized: a message of millions of elements costs a copy, not the
conversion of every element into Python. :class:`Failures` wraps a callback so that nothing a message
does can raise out of it: the error is logged and counted, and the node's fail-safe action runs.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any

from movingmass_interfaces.msg import BeamDeflection, ShakerCommand
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message

from movingmass_ros.auth import TAG_BYTES, Authenticator
from movingmass_ros.core.admission import Admission, TickSequence, Verdict

_THROTTLE_S = 1.0
# What a message of the configured layout may carry beyond the example it is measured on: a frame_id or a
# command's reason (text of any length the code writes) of up to this many bytes; an oversized array of the
# findings was 8 MB.
_SLACK_BYTES = 4096


def serialized_bound(example: Any) -> int:
    """The largest serialized size (bytes) accepted for messages like ``example`` (a message of the
    configured layout: its arrays as long as they may be): its own size and ``_SLACK_BYTES``."""
    return len(serialize_message(example)) + _SLACK_BYTES


def sample_bound(n_sensors: int) -> int:
    """The largest serialized deflection sample of ``n_sensors`` sensors accepted (bytes)."""
    n = n_sensors
    return serialized_bound(BeamDeflection(sensor_position=[0.0] * n, deflection=[0.0] * n, valid=[True] * n,
                                           sample_count=[0] * n, auth=[0] * TAG_BYTES))


def command_bound(n_modes: int) -> int:
    """The largest serialized shaker command of a model of ``n_modes`` modes accepted (bytes): its gain over
    the state [q, q_dot, z]."""
    return serialized_bound(ShakerCommand(gain=[0.0] * (2 * n_modes + 1), auth=[0] * TAG_BYTES))


def bounded(cls: type, max_bytes: int, callback: Callable[[Any], None],
            refuse: Callable[[str], None] = lambda _reason: None) -> Callable[[bytes], None]:
    """The callback of a raw subscription (``create_subscription(..., raw=True)``): a serialized message
    longer than ``max_bytes`` or not of type ``cls`` goes to ``refuse`` with the reason before it is
    deserialized; any other is deserialized and passed to ``callback``."""
    def take(data: bytes) -> None:
        if len(data) > max_bytes:
            refuse(f'{len(data)} bytes serialized, more than the {max_bytes} a message of the configured layout '
                   'can have')
            return
        try:
            msg = deserialize_message(data, cls)
        except Exception as err:      # the bytes came off the wire unchecked
            refuse(f'not a valid {cls.__name__} ({type(err).__name__})')
            return
        callback(msg)
    return take


class Intake:
    """One input topic of a node.

    Args:
        node: the node (its logger, its view of the graph).
        topic: the topic, part of what the tag authenticates.
        auth: the node's authenticator.
        sources: names of the nodes that may publish on it (for the log of a refusal).
        sequence: the tick rule of a periodic stream (None: an event topic without ticks).
        max_bytes: the size bound of :meth:`taken` (bytes; :func:`serialized_bound`).
    """

    def __init__(self, node: Node, topic: str, auth: Authenticator, sources: tuple[str, ...],
                 sequence: TickSequence | None = None, max_bytes: int | None = None) -> None:
        self.node = node
        self.max_bytes = max_bytes
        self.topic = topic
        self.auth = auth
        self.sources = sources
        self.sequence = sequence
        self.refused = 0
        self._strangers: tuple[float, list[str]] = (-math.inf, [])

    def strangers(self) -> list[str]:
        """Nodes publishing on the topic that are not its expected sources (the graph is asked at most
        once per log period: a flood of refused messages must not become a flood of graph queries)."""
        now = time.monotonic()
        if now - self._strangers[0] >= _THROTTLE_S:
            try:
                infos = self.node.get_publishers_info_by_topic(self.topic)
            except Exception:     # the query only decorates a log line; the context may be going down
                infos = []
            self._strangers = (now, sorted({i.node_name for i in infos if i.node_name not in self.sources}))
        return self._strangers[1]

    def refuse(self, reason: str) -> None:
        """Count and log (throttled) a refused message."""
        self.refused += 1
        others = self.strangers()
        sender = f'; publishers other than {"/".join(self.sources)}: {", ".join(others)}' if others else ''
        self.node.get_logger().warning(f'{self.topic}: message refused: {reason} ({self.refused} refused so far'
                                       f'{sender})', throttle_duration_sec=_THROTTLE_S)

    def taken(self, cls: type, callback: Callable[[Any], None]) -> Callable[[bytes], None]:
        """:func:`bounded` by ``max_bytes``, its refusals counted and logged as this intake's."""
        assert self.max_bytes is not None, 'taken() needs an intake with max_bytes'
        return bounded(cls, self.max_bytes, callback, self.refuse)

    def authentic(self, msg: Any, problem: str = '') -> bool:
        """Whether ``msg`` may be used: without ``problem`` (the node's content check, cheap: array sizes
        against the configured layout) and authentic; the content is judged first, so an oversized message
        costs no tag over its millions of elements. A refusal is counted and logged."""
        why = problem or self.auth.problem(self.topic, msg)
        if why:
            self.refuse(why)
            return False
        return True

    def admit(self, msg: Any, tick: int, stamp_s: float, now_s: float | None = None, max_lead_s: float = 0.0,
              problem: str = '') -> Verdict:
        """The verdict on a periodic message (authentic, content, tick and stamp); refusals counted."""
        if not self.authentic(msg, problem):
            return Verdict.REFUSED
        assert self.sequence is not None
        admission: Admission = self.sequence.admit(tick, stamp_s, now_s, max_lead_s)
        if admission.verdict is Verdict.REFUSED:
            self.refuse(admission.reason)
        elif admission.reason:
            self.node.get_logger().warning(f'{self.topic}: {admission.reason} (the source restarted)')
        return admission.verdict


class Failures:
    """Callbacks that cannot raise: :meth:`wrap` logs (throttled) and counts an exception, then runs
    the node's fail-safe action."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.count = 0

    def wrap(self, callback: Callable[..., None], on_error: Callable[..., None] | None = None
             ) -> Callable[..., None]:
        """``callback`` made safe; ``on_error(reason, *args)`` runs after a failure (e.g. command 0 V),
        with the arguments the callback had."""
        @functools.wraps(callback)
        def run(*args: Any) -> None:
            try:
                callback(*args)
            except Exception as err:
                self.count += 1
                reason = f'{callback.__name__} failed: {type(err).__name__}: {err}'
                self.node.get_logger().error(f'{reason} ({self.count} so far)', throttle_duration_sec=_THROTTLE_S)
                if on_error is not None:
                    on_error(reason, *args)

        return run
