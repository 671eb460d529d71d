"""When the simulated plant integrates a tick and publishes the next, without ROS (``nodes.sim_plant``).

- **Lockstep**: tick k's messages go out (:meth:`Pace.published`, with the stamps of its gate-2 pulses
  that a light gate will answer); the plant advances once the shaker's status of tick k came
  (:meth:`Pace.status`) and the light gate answered each of those pulses (:meth:`Pace.gate_answer`). Without
  an answer the tick is sent again every ``resend_s`` and, after ``timeout_s``, advanced anyway (a missed
  tick, :meth:`Pace.watch`). Times are the wall clock's (s): the plant waits for the graph, not for time.
- **Real time**: the ticks whose time has come on the node's clock are integrated at once, in order
  (:meth:`Pace.due`); those published a period or more after their time are counted late.
"""

from __future__ import annotations

import math
from enum import Enum


class Phase(Enum):
    """The plant's phase: waiting for the graph, running its scenario, done."""

    WAITING = 'waiting'
    RUNNING = 'running'
    DONE = 'done'


class Pace:
    """The pacing of one plant run.

    Args:
        lockstep: lockstep (else real time).
        period_s: the control period.
        resend_s: lockstep: a tick without its answers is sent again after this long.
        timeout_s: lockstep: a tick without its answers is advanced after this long (missed).
    """

    def __init__(self, lockstep: bool, period_s: float, resend_s: float, timeout_s: float) -> None:
        self.lockstep = lockstep
        self.period = period_s
        self.resend = resend_s
        self.timeout = timeout_s
        self.phase = Phase.WAITING
        self.answered = False            # lockstep: the shaker status of the tick out has come
        self.gate_answers: set[int] = set()   # lockstep: stamps (ns) of its gate-2 pulses not answered yet
        self.sent_s = 0.0                # when the tick out was first sent
        self.last_sent_s = 0.0           # and last sent
        self.missed = 0                  # lockstep: ticks advanced without their answers
        self.late = 0                    # real time: ticks published a period or more after their time

    def published(self, now_s: float, gate_pulses: set[int]) -> None:
        """A new tick went out at ``now_s``; the light gate will answer the gate-2 pulses ``gate_pulses``."""
        self.sent_s = self.last_sent_s = now_s
        self.answered = False
        self.gate_answers = set(gate_pulses)

    def resent(self, now_s: float) -> None:
        """The tick out was sent again."""
        self.last_sent_s = now_s

    def status(self, tick: int, k: int) -> bool:
        """The shaker's status of ``tick`` came while tick ``k`` is out: whether the plant advances now."""
        if not (self.lockstep and self.phase is Phase.RUNNING and tick == k):
            return False
        self.answered = True
        return self.answered_all()

    def gate_answer(self, stamp_ns: int) -> bool:
        """The light gate answered the pulse stamped ``stamp_ns``: whether the plant advances now."""
        self.gate_answers.discard(stamp_ns)
        return self.answered_all()

    def answered_all(self) -> bool:
        """Lockstep: the tick out has every answer it waits for."""
        return self.phase is Phase.RUNNING and self.answered and not self.gate_answers

    def watch(self, now_s: float) -> str:
        """Lockstep, while running: 'missed' when the tick out is to be advanced without its answers (counted),
        'resend' when it is to be sent again, '' otherwise."""
        if not self.lockstep or self.phase is not Phase.RUNNING:
            return ''
        if now_s - self.sent_s > self.timeout:
            self.missed += 1
            return 'missed'
        return 'resend' if now_s - self.last_sent_s > self.resend else ''

    def lacking(self) -> str:
        """What the tick out still waits for, in words."""
        return 'shaker status' if not self.answered else 'light-gate answer to the gate-2 pulse on /load/passage'

    def due(self, elapsed_s: float, k: int) -> tuple[int, int]:
        """Real time, ``elapsed_s`` after the start with tick ``k`` out: how many ticks to integrate now (the
        last whose time has come: a tick is never published before its stamp, and a timer that fires a little
        early still publishes one), and how many of them are late (counted)."""
        behind = math.floor(elapsed_s / self.period) - (k + 1)
        self.late += max(0, behind)
        return max(0, behind) + 1, max(0, behind)
