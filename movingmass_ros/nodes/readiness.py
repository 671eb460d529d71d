"""Readiness of a node's inputs, published for whoever starts the graph (and for operators).

A node is ready when every subscription it needs has a matched publisher and every other thing it
needs before a load may come (``conditions``: e.g. the controller's plan worker) is there. Matching is done by the
middleware's threads, so the count is current without spinning; a steady-clock timer looks at it
every 0.1 s and publishes the node's NodeReady on /graph/ready (latched) whenever it changes. Only the
timer publishes, so a node says ready only once it spins: matched inputs alone were not enough (a
controller whose constructor went on for 0.2 s after its inputs matched, under load, answered the first
real-time samples 99 ms late).
sim-run releases the plant only when every node is ready, so no passage or command is published
before its subscriber has matched (the cause of a time-varying run that never saw its passage).
Operators see what a node still waits for with ``ros2 topic echo /graph/ready``. Each NodeReady is
authenticated (``movingmass_ros.auth``): a forged "ready" cannot release the plant before the nodes are.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from movingmass_interfaces.msg import NodeReady
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

from movingmass_ros.auth import Authenticator
from movingmass_ros.graph import NODES
from movingmass_ros.nodes.intake import Intake

GRAPH_READY = '/graph/ready'
# Publishers keep their latest state for late subscribers. A subscriber needs room for a message of
# every node (a keyless topic is one instance: with depth 1 one node's message would replace another's).
READY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
READY_LISTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
_CHECK_S = 0.1


class InputWatch:
    """Publishes ``node``'s readiness over ``inputs`` (topic -> the subscription that needs a publisher)
    and ``conditions`` (what else it waits for, in words -> whether it is there), signed with ``auth``."""

    def __init__(self, node: Node, inputs: Mapping[str, Subscription], auth: Authenticator,
                 conditions: Mapping[str, Callable[[], bool]] | None = None) -> None:
        self.node = node
        self.auth = auth
        self.inputs = dict(inputs)
        self.conditions = dict(conditions or {})
        self.pub = node.create_publisher(NodeReady, GRAPH_READY, READY_QOS)
        self.last: list[str] | None = None
        node.create_timer(_CHECK_S, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def waiting_for(self) -> list[str]:
        """The inputs without a matched publisher, and the conditions not met."""
        return [topic for topic, sub in self.inputs.items() if sub.get_publisher_count() < 1] + [
            name for name, met in self.conditions.items() if not met()]

    def check(self) -> None:
        waiting = self.waiting_for()
        if waiting == self.last:
            return
        self.last = waiting
        msg = NodeReady(node=self.node.get_name(), ready=not waiting, waiting_for=waiting)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(self.auth.sign(GRAPH_READY, msg))


class ReadinessBoard:
    """The latest authentic NodeReady of every node, as /graph/ready delivers them (for whoever starts the
    graph); a message that is not authentic is refused (counted in ``refused``, logged)."""

    def __init__(self, node: Node, auth: Authenticator) -> None:
        self.intake = Intake(node, GRAPH_READY, auth, tuple(NODES))
        self.latest: dict[str, NodeReady] = {}
        node.create_subscription(NodeReady, GRAPH_READY, self._on_ready, READY_LISTEN_QOS)

    @property
    def refused(self) -> int:
        """Reports refused so far (not authentic)."""
        return self.intake.refused

    def _on_ready(self, msg: NodeReady) -> None:
        if self.intake.authentic(msg):
            self.latest[msg.node] = msg

    def not_ready(self, names: Sequence[str]) -> list[str]:
        """Of these nodes, those that have not reported every input matched ('node (waiting for ...)')."""
        out = []
        for name in names:
            msg = self.latest.get(name)
            if msg is None or not msg.ready:
                out.append(name + (f' (waiting for {", ".join(msg.waiting_for)})' if msg is not None else ''))
        return out
