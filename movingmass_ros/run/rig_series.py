"""A series at the rig: the graph is up (``ros2 launch movingmass_ros rig.launch.py``, recorder split by
passage); this publishes the plan, announces each planned mass, tells the operator which ball to
roll next, waits for the light gates and the recorder, and writes the report on the series' bags.
Without the gates (``announce_in_s``) it announces each passage itself, as `movingmass announce` does,
and tells the operator when the ball must enter the beam.

It joins the graph's DDS domain (ROS_DOMAIN_ID of the environment) as the node ``series``; a passage
the gates reject takes no step (the same ball again). Ctrl-C ends the series early: the report then
covers the passages recorded so far.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from movingmass_interfaces.msg import LoadPassage
from movingmass_interfaces.msg import SeriesPlan as SeriesPlanMsg

from movingmass_ros.analysis.report import build_report
from movingmass_ros.nodes.common import EVENT_QOS, PASSAGE, SERIES, now_s, seconds
from movingmass_ros.nodes.series_plan import plan_to_msg
from movingmass_ros.params import RigConfig
from movingmass_ros.run.launcher import RunError
from movingmass_ros.run.rig_announce import announced_passage, decided_now
from movingmass_ros.run.rig_client import RigClient, joined, spin_until
from movingmass_ros.run.series import passage_rows, report_keys
from movingmass_ros.series import SeriesPlan

SPEED_WARNING = 0.1
"""A measured speed this far (relative) from the planned one is pointed out to the operator."""


class SeriesNode(RigClient):
    """Publishes the plan and the planned masses; collects passages and the recorder's closed bags."""

    def __init__(self, cfg: RigConfig, plan: SeriesPlan, context: rclpy.Context, sim_time: bool = False) -> None:
        super().__init__('series', cfg, context, sim_time)
        self.cfg = cfg
        self.plan = plan
        self.plan_pub = self.create_publisher(SeriesPlanMsg, SERIES, EVENT_QOS)
        self.passage_pub = self.create_publisher(LoadPassage, PASSAGE, EVENT_QOS)

    def publish_plan(self) -> None:
        msg = plan_to_msg(self.plan)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.since()                            # what came before the plan is not of this series
        self.plan_pub.publish(self.auth.sign(SERIES, msg))

    def followers(self) -> int:
        """Subscribers of the plan (controller and recorder)."""
        return self.plan_pub.get_subscription_count()

    def announce_passage(self, executor: rclpy.executors.Executor, mass_kg: float, speed_m_s: float, in_s: float,
                         say: Callable[[str], None], deadline: float) -> None:
        """The load to enter the beam ``in_s`` from now: said, then announced as the gates would when its second
        pulse would come."""
        msg, t_second = announced_passage(self.cfg, mass_kg, speed_m_s, now_s(self) + in_s)
        say(f'  no gates: let it enter the beam in {in_s:g} s, at {seconds(msg.entry_stamp):.3f} s')
        spin_until(executor, lambda: now_s(self) >= t_second, deadline, 'the time of the second gate')
        self.passage_pub.publish(self.auth.sign(PASSAGE, decided_now(msg, self)))


def run_rig_series(cfg: RigConfig, plan: SeriesPlan, report_dir: Path, say: Callable[[str], None] | None = print,
                   timeout_s: float = 3600.0, sim_time: bool = False, announce_in_s: float | None = None
                   ) -> dict[str, Any]:
    """Run ``plan`` on the graph that is up (module docstring); the keys of `movingmass series --json`.
    ``sim_time``: the graph runs on /clock (a simulated graph in lockstep): passages are told apart from
    the latched ones of before the plan by their stamps, on the graph's clock. ``announce_in_s``: no gates;
    each passage is announced by this command, the ball to enter the beam that long after it says so.

    Raises:
        RunError: the controller and recorder are not there, or no passage was recorded.
    """
    say = say or (lambda _text: None)
    started = time.monotonic()
    bags: list[str] = []
    try:
        with joined(lambda context: SeriesNode(cfg, plan, context, sim_time)) as (node, executor):
            spin_until(executor, lambda: node.followers() >= 2, time.monotonic() + 30.0,   # the match, no sleep
                       f'{SERIES}: 2 subscribers (controller, recorder) for 30 s: is the graph up in this '
                       'ROS_DOMAIN_ID?')
            node.publish_plan()
            say(f'series {plan.series_id}: {len(plan.steps)} passages')
            for index, step in enumerate(plan.steps):
                node.announce(step.mass_kg, 'series plan')
                say(f'[{index + 1}/{len(plan.steps)}] roll the {step.mass_kg:g} kg ball at {step.speed_m_s:g} m/s '
                    f'({step.control}, repeat {step.repeat})')
                if announce_in_s is not None:
                    node.announce_passage(executor, step.mass_kg, step.speed_m_s, announce_in_s, say,
                                          started + timeout_s)
                passage = node.next_accepted(executor, say, started + timeout_s)
                if abs(passage.speed - step.speed_m_s) > SPEED_WARNING * step.speed_m_s:
                    say(f'  measured {passage.speed:.3f} m/s, planned {step.speed_m_s:g} m/s: grouped by the plan '
                        'anyway')
                bags.append(node.bag_closed(executor, started + timeout_s))
                say(f'  recorded {bags[-1]}')
    except KeyboardInterrupt:
        say(f'series stopped after {len(bags)} of {len(plan.steps)} passages')
    if not bags:
        raise RunError(f'series {plan.series_id}: no passage recorded')
    report = build_report(bags, report_dir)
    done = SeriesPlan(plan.series_id, plan.steps[:len(bags)])
    return {'series_id': plan.series_id, 'graph_starts': 0, 'clock': 'rig',
            'passages': passage_rows(done, [Path(b) for b in bags], report), 'wall_s': time.monotonic() - started,
            **report_keys(report)}
