"""A passage announced by hand, exactly as the light gates would announce it (for a rig whose gates are
out, or a test): the two gate pulses a load at the given speed would give are fed to the gates' own
detector (``core.gates``), and the passage goes out on /load/passage, authenticated with the rig's key,
at the time its second pulse would come, with the mass given.

It joins the graph's DDS domain as the node ``announce`` and waits until the controller subscribes
(no sleeps). It refuses a passage that would be on the beam (entry to exit plus
``controller.preview_settle_s``) with one announced before, checked when it joins and again when it is
about to announce, and stays up until its own passage is over, so the announcement stays latched for the
nodes and another ``announce`` sees it. The passage id is the wall clock's second (the
gates count from 1: the two never meet).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import rclpy
from movingmass_interfaces.msg import LoadPassage
from rclpy.node import Node
from rclpy.parameter import Parameter

from movingmass_ros.core.gates import FIRST, SECOND, GateEvent, PassageDetector
from movingmass_ros.errors import ConfigError
from movingmass_ros.nodes.common import EVENT_QOS, PASSAGE, authenticator, now_s, seconds, to_time
from movingmass_ros.nodes.light_gate import passage_msg
from movingmass_ros.params import RigConfig
from movingmass_ros.run.launcher import RunError
from movingmass_ros.run.rig_client import joined, spin_until

_HISTORY_TURNS = 5       # executor turns (0.1 s each at most) for the latched passages once the publishers match


class Announcer(Node):
    """Publishes one passage on /load/passage; knows the passages announced before (latched)."""

    def __init__(self, cfg: RigConfig, context: rclpy.Context, sim_time: bool) -> None:
        super().__init__('announce', context=context,
                         parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
        self.auth = authenticator(cfg)
        self.known: dict[int, LoadPassage] = {}
        self.pub = self.create_publisher(LoadPassage, PASSAGE, EVENT_QOS)
        self.sub = self.create_subscription(LoadPassage, PASSAGE, self.on_passage, EVENT_QOS)

    def on_passage(self, msg: LoadPassage) -> None:
        if msg.valid and not self.auth.problem(PASSAGE, msg):
            self.known[msg.passage_id] = msg

    def controller_listens(self) -> bool:
        """The controller subscribes /load/passage."""
        return any(i.node_name == 'controller' for i in self.get_subscriptions_info_by_topic(PASSAGE))

    def history_matched(self) -> bool:
        """Every other publisher of /load/passage is matched (their latched passages are on the way)."""
        return self.sub.get_publisher_count() >= self.count_publishers(PASSAGE) - 1


def overlapping(known: dict[int, LoadPassage], entry_s: float, end_s: float, settle_s: float) -> LoadPassage | None:
    """A passage announced before that is on the beam (from its entry to its exit plus ``settle_s``) at some time
    of [entry_s, end_s], if any."""
    for msg in known.values():
        on, off = seconds(msg.entry_stamp), seconds(msg.exit_stamp) + settle_s
        if on < end_s and off > entry_s:
            return msg
    return None


def gate_event(cfg: RigConfig, speed_m_s: float, t_second_s: float) -> GateEvent:
    """The gates' passage of a load at ``speed_m_s`` whose second pulse comes at ``t_second_s``: the two pulses fed
    to the gates' own detector.

    Raises:
        ConfigError: the gates would reject that speed (named).
    """
    detector = PassageDetector.from_config(cfg)
    detector.pulse(FIRST, t_second_s - cfg.light_gates.spacing_m / speed_m_s)
    event = detector.pulse(SECOND, t_second_s)
    if event is None or not event.valid:
        raise ConfigError(f'--speed {speed_m_s:g}: the light gates would reject it: '
                          f'{event.reason if event else "no passage"}')
    return event


def announced_passage(cfg: RigConfig, mass_kg: float, speed_m_s: float, entry_s: float) -> tuple[LoadPassage, float]:
    """The passage the gates would announce of a load of ``mass_kg`` at ``speed_m_s`` entering at ``entry_s`` (graph
    time), unsigned, and the time its second pulse would come (when to publish it: stamp it then with
    :func:`decided_now`). Its id is the wall clock's second (the gates count from 1: the two never meet).

    Raises:
        ConfigError: the gates would reject that speed (named).
    """
    t_second = entry_s - cfg.light_gates.distance_to_beam_m / speed_m_s
    event = replace(gate_event(cfg, speed_m_s, t_second), passage_id=int(time.time()) % 2**32)
    return passage_msg(event, mass_kg), t_second


def decided_now(msg: LoadPassage, node: Node) -> LoadPassage:
    """``msg`` stamped as decided now, on ``node``'s clock (a passage that arrives more than 0.1 s after its
    decision is refused; a wait for the second gate's time overshoots by up to a spin's 0.1 s)."""
    msg.header.stamp = to_time(now_s(node))
    return msg


def run_announce(cfg: RigConfig, mass_kg: float, speed_m_s: float, entry_in_s: float | None = None,
                 entry_at_s: float | None = None, sim_time: bool = False, say: Callable[[str], None] = print,
                 timeout_s: float = 30.0) -> dict[str, Any]:
    """Announce one passage (module docstring); the keys of `movingmass announce --json`. The load enters
    ``entry_in_s`` from now (default: the time from the second gate to the beam at ``speed_m_s``, i.e. the
    passage goes out now) or at the graph time ``entry_at_s``.

    Raises:
        ConfigError: a speed the gates would refuse, or an entry too soon to be announced (named).
        RunError: no controller in the graph, or another passage is not over.
    """
    g = cfg.light_gates
    lead = g.distance_to_beam_m / speed_m_s            # second gate to entry
    if entry_in_s is not None and entry_at_s is not None:
        raise ConfigError('give --entry-in or --entry-at, not both')
    if entry_in_s is not None and entry_in_s < lead:
        raise ConfigError(f'--entry-in {entry_in_s:g}: at {speed_m_s:g} m/s the load passes the second gate '
                          f'{lead:.3f} s before it enters; the earliest entry is --entry-in {lead:.3f}')
    gate_event(cfg, speed_m_s, 0.0)             # a speed the gates refuse: said before joining the graph
    with joined(lambda context: Announcer(cfg, context, sim_time)) as (node, executor):
        deadline = time.monotonic() + timeout_s
        spin_until(executor, node.controller_listens, deadline,
                   f'the controller to subscribe {PASSAGE}: is the graph up in this ROS_DOMAIN_ID?')
        spin_until(executor, node.history_matched, deadline, f'the publishers of {PASSAGE}')
        for _ in range(_HISTORY_TURNS):         # their latched passages: delivered after the match, no signal
            executor.spin_once(timeout_sec=0.1)
        now = now_s(node)
        settle = cfg.controller.preview_settle_s
        entry = entry_at_s if entry_at_s is not None else now + (entry_in_s if entry_in_s is not None else lead)
        msg, t_second = announced_passage(cfg, mass_kg, speed_m_s, entry)
        if t_second < now - 0.05:
            raise ConfigError(f'--entry-at {entry:.3f}: the second gate would have fired {now - t_second:.3f} s ago')
        end = entry + cfg.beam.length_m / speed_m_s + settle

        def refuse_overlap() -> None:
            if (busy := overlapping(node.known, entry, end, settle)) is not None:
                off = seconds(busy.exit_stamp) + settle
                raise RunError(f'passage {busy.passage_id} is not over until {off - now_s(node):.2f} s from now '
                               '(exit plus controller.preview_settle_s) and this one would be on the beam with it: '
                               'announce after it')

        refuse_overlap()
        spin_until(executor, lambda: now_s(node) >= t_second, deadline + (t_second - now),
                   'the time of the second gate')
        refuse_overlap()                        # one announced while this one waited
        node.pub.publish(node.auth.sign(PASSAGE, decided_now(msg, node)))
        say(f'passage {msg.passage_id} announced: {mass_kg:g} kg at {msg.speed:.3f} m/s, enters at '
            f'{seconds(msg.entry_stamp):.3f} s, leaves at {seconds(msg.exit_stamp):.3f} s')
        try:                                    # latched until the load is over (another announce sees it)
            spin_until(executor, lambda: now_s(node) >= end, time.monotonic() + (end - now_s(node)) + timeout_s,
                       'the end of the passage')
        except KeyboardInterrupt:
            say('stopped before the passage was over: it stays announced to the nodes that have it')
    return {'passage_id': msg.passage_id, 'mass_kg': mass_kg, 'speed_m_s': msg.speed,
            'entry_s': seconds(msg.entry_stamp), 'exit_s': seconds(msg.exit_stamp),
            'decided_s': seconds(msg.header.stamp)}
