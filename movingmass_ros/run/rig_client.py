"""A command's node in the rig's running graph: it announces masses as the series plan or the operator
does, collects the light gates' passages and the bags the recorder closes, and waits on them (never on a
sleep). `movingmass series` and `movingmass commission` at the rig are built on it.

Only what comes after ``since()`` counts: the latched passages of before are not this command's.
:func:`joined` puts any command's node into the running graph (its domain, the Fast DDS profile, loopback
discovery unless the environment says otherwise) and takes it out again; :func:`spin_until` waits on it.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterator
from typing import TypeVar

import rclpy
from movingmass_interfaces.msg import LoadMass, LoadPassage, RecorderStatus
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

from movingmass_ros.dds import use_profile
from movingmass_ros.nodes.common import (
    EVENT_QOS,
    MASS,
    PASSAGE,
    RECORDER_STATUS,
    STREAM_QOS,
    authenticator,
    make_executor,
)
from movingmass_ros.params import RigConfig
from movingmass_ros.run.launcher import RunError

N = TypeVar('N', bound=Node)


@contextlib.contextmanager
def joined(make_node: Callable[[rclpy.Context], N]) -> Iterator[tuple[N, Executor]]:
    """A command's node (``make_node(context)``) in the running graph, on an executor of its own; destroyed,
    with its context, on leaving."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    use_profile(os.environ)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = make_node(context)
    executor = make_executor(context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def spin_until(executor: Executor, done: Callable[[], bool], deadline: float, what: str) -> None:
    """Spin until ``done()``.

    Raises:
        RunError: ``deadline`` (time.monotonic) passed first; ``what`` says what was awaited.
    """
    while not done():
        if time.monotonic() > deadline:
            raise RunError(f'timed out waiting for {what}')
        executor.spin_once(timeout_sec=0.1)


class RigClient(Node):
    """Announces masses; collects accepted and rejected passages and the recorder's closed bags."""

    def __init__(self, name: str, cfg: RigConfig, context: rclpy.Context, sim_time: bool = False) -> None:
        super().__init__(name, context=context,
                         parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        self.auth = authenticator(cfg)
        self.passages: list[LoadPassage] = []
        self.closed: list[str] = []             # bags the recorder closed since ``since``, complete on disk
        self.ending: list[str] = []             # bags it stopped writing to, not yet reported closed
        self.recording = ''
        self.since_ns: int | None = None
        self.recorder_seen = False               # an authentic recorder status came
        self.mass_pub = self.create_publisher(LoadMass, MASS, EVENT_QOS)
        self.create_subscription(LoadPassage, PASSAGE, self.on_passage, EVENT_QOS)
        self.create_subscription(RecorderStatus, RECORDER_STATUS, self.on_recorder, STREAM_QOS)

    def since(self) -> None:
        """From now on passages and closed bags count (on the graph's clock)."""
        self.since_ns = self.get_clock().now().nanoseconds
        self.recording = ''
        self.passages.clear()
        self.closed.clear()
        self.ending.clear()

    def announce(self, mass_kg: float, source: str) -> None:
        """The next load's mass, as the light gate takes it (authenticated)."""
        msg = LoadMass(passage_id=0, mass=mass_kg, source=source)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.mass_pub.publish(self.auth.sign(MASS, msg))

    def on_passage(self, msg: LoadPassage) -> None:
        if self.since_ns is not None and Time.from_msg(msg.header.stamp).nanoseconds >= self.since_ns:
            self.passages.append(msg)

    def on_recorder(self, msg: RecorderStatus) -> None:
        if self.auth.problem(RECORDER_STATUS, msg):
            return
        self.recorder_seen = True
        if self.since_ns is None:
            return
        if self.recording and msg.bag_path != self.recording:
            self.ending.append(self.recording)   # closing: complete once the writer says so
        self.recording = msg.bag_path
        if msg.closed_bag_path in self.ending:
            self.closed.append(msg.closed_bag_path)
            self.ending.remove(msg.closed_bag_path)

    def next_accepted(self, executor: Executor, say: Callable[[str], None], deadline: float) -> LoadPassage:
        """The next passage the gates accept (rejections are said: the same ball again)."""
        while True:
            spin_until(executor, lambda: bool(self.passages), deadline, 'a passage')
            passage = self.passages.pop(0)
            if passage.valid:
                say(f'  passage {passage.passage_id}: {passage.speed:.3f} m/s, {passage.mass:g} kg')
                return passage
            say(f'  rejected by the light gates: {passage.reason}; roll it again')

    def bag_closed(self, executor: Executor, deadline: float) -> str:
        """The bag the recorder closes next."""
        spin_until(executor, lambda: bool(self.closed), deadline, 'the recorder to close a bag')
        return self.closed.pop(0)
