"""A series at the rig: the graph is up (``ros2 launch movingmass_ros rig.launch.py``, recorder split by
passage); this publishes the plan, announces each planned mass, tells the operator which ball to
roll next, waits for the light gates and the recorder, and writes the report on the series' bags.

It joins the graph's DDS domain (ROS_DOMAIN_ID of the environment) as the node ``series``; a passage
the gates reject takes no step (the same ball again). Ctrl-C ends the series early: the report then
covers the passages recorded so far.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from movingmass_interfaces.msg import LoadMass, LoadPassage, RecorderStatus
from movingmass_interfaces.msg import SeriesPlan as SeriesPlanMsg
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

from movingmass_ros.analysis.report import build_report
from movingmass_ros.dds import use_profile
from movingmass_ros.nodes.common import (
    EVENT_QOS,
    MASS,
    PASSAGE,
    RECORDER_STATUS,
    SERIES,
    STREAM_QOS,
    authenticator,
    make_executor,
)
from movingmass_ros.nodes.series_plan import plan_to_msg
from movingmass_ros.params import RigConfig
from movingmass_ros.run.launcher import RunError
from movingmass_ros.run.series import passage_rows, report_keys
from movingmass_ros.series import SeriesPlan

SPEED_WARNING = 0.1
"""A measured speed this far (relative) from the planned one is pointed out to the operator."""


class SeriesNode(Node):
    """Publishes the plan and the planned masses; collects passages and the recorder's closed bags."""

    def __init__(self, cfg: RigConfig, plan: SeriesPlan, context: rclpy.Context, sim_time: bool = False) -> None:
        super().__init__('series', context=context,
                         parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        self.auth = authenticator(cfg)
        self.plan = plan
        self.passages: list[LoadPassage] = []
        self.closed: list[str] = []             # bags the recorder closed since the plan went out
        self.recording = ''
        self.plan_ns: int | None = None          # when the plan went out: what came before is not of this series
        self.mass_pub = self.create_publisher(LoadMass, MASS, EVENT_QOS)
        self.plan_pub = self.create_publisher(SeriesPlanMsg, SERIES, EVENT_QOS)
        self.create_subscription(LoadPassage, PASSAGE, self.on_passage, EVENT_QOS)
        self.create_subscription(RecorderStatus, RECORDER_STATUS, self.on_recorder, STREAM_QOS)

    def publish_plan(self) -> None:
        msg = plan_to_msg(self.plan)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.plan_ns = self.get_clock().now().nanoseconds
        self.recording = ''
        self.plan_pub.publish(self.auth.sign(SERIES, msg))

    def announce(self, mass_kg: float) -> None:
        msg = LoadMass(passage_id=0, mass=mass_kg, source='series plan')
        msg.header.stamp = self.get_clock().now().to_msg()
        self.mass_pub.publish(self.auth.sign(MASS, msg))

    def on_passage(self, msg: LoadPassage) -> None:
        if self.plan_ns is not None and Time.from_msg(msg.header.stamp).nanoseconds >= self.plan_ns:
            self.passages.append(msg)            # (the latched history of earlier passages is not)

    def on_recorder(self, msg: RecorderStatus) -> None:
        if self.plan_ns is None or self.auth.problem(RECORDER_STATUS, msg):
            return
        if self.recording and msg.bag_path != self.recording:
            self.closed.append(self.recording)
        self.recording = msg.bag_path

    def followers(self) -> int:
        """Subscribers of the plan (controller and recorder)."""
        return self.plan_pub.get_subscription_count()


def run_rig_series(cfg: RigConfig, plan: SeriesPlan, report_dir: Path, say: Callable[[str], None] | None = print,
                   timeout_s: float = 3600.0, sim_time: bool = False) -> dict[str, Any]:
    """Run ``plan`` on the graph that is up (module docstring); the keys of `movingmass series --json`.
    ``sim_time``: the graph runs on /clock (a simulated graph in lockstep): passages are told apart from
    the latched ones of before the plan by their stamps, on the graph's clock.

    Raises:
        RunError: the controller and recorder are not there, or no passage was recorded.
    """
    say = say or (lambda _text: None)
    started = time.monotonic()
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    use_profile(os.environ)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = SeriesNode(cfg, plan, context, sim_time)
    executor = make_executor(context)
    executor.add_node(node)
    bags: list[str] = []
    try:
        deadline = time.monotonic() + 30.0
        while node.followers() < 2:                 # controller and recorder: wait on the match, no sleep
            if time.monotonic() > deadline:
                raise RunError(f'{SERIES}: {node.followers()} of 2 subscribers (controller, recorder) after 30 s: '
                               'is the graph up in this ROS_DOMAIN_ID?')
            executor.spin_once(timeout_sec=0.1)
        node.publish_plan()
        say(f'series {plan.series_id}: {len(plan.steps)} passages')
        for index, step in enumerate(plan.steps):
            node.announce(step.mass_kg)
            say(f'[{index + 1}/{len(plan.steps)}] roll the {step.mass_kg:g} kg ball at {step.speed_m_s:g} m/s '
                f'({step.control}, repeat {step.repeat})')
            passage = _next_accepted(node, executor, say, started + timeout_s)
            if abs(passage.speed - step.speed_m_s) > SPEED_WARNING * step.speed_m_s:
                say(f'  measured {passage.speed:.3f} m/s, planned {step.speed_m_s:g} m/s: grouped by the plan anyway')
            bags.append(_bag_closed(node, executor, started + timeout_s))
            say(f'  recorded {bags[-1]}')
    except KeyboardInterrupt:
        say(f'series stopped after {len(bags)} of {len(plan.steps)} passages')
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
    if not bags:
        raise RunError(f'series {plan.series_id}: no passage recorded')
    report = build_report(bags, report_dir)
    done = SeriesPlan(plan.series_id, plan.steps[:len(bags)])
    return {'series_id': plan.series_id, 'graph_starts': 0, 'clock': 'rig',
            'passages': passage_rows(done, [Path(b) for b in bags], report), 'wall_s': time.monotonic() - started,
            **report_keys(report)}


def _next_accepted(node: SeriesNode, executor: Any, say: Callable[[str], None], deadline: float) -> LoadPassage:
    """The next passage the gates accept (rejections are said: the same ball again)."""
    while True:
        while not node.passages:
            if time.monotonic() > deadline:
                raise RunError('no passage before the series timed out')
            executor.spin_once(timeout_sec=0.1)
        passage = node.passages.pop(0)
        if passage.valid:
            say(f'  passage {passage.passage_id}: {passage.speed:.3f} m/s, {passage.mass:g} kg')
            return passage
        say(f'  rejected by the light gates: {passage.reason}; roll it again')


def _bag_closed(node: SeriesNode, executor: Any, deadline: float) -> str:
    """The bag the recorder closes next."""
    while not node.closed:
        if time.monotonic() > deadline:
            raise RunError('the recorder closed no bag before the series timed out')
        executor.spin_once(timeout_sec=0.1)
    return node.closed.pop(0)
