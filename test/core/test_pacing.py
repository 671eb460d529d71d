"""core/pacing.py: the lockstep plant advances on the shaker's status and the gate's answers, resends, and
advances a tick without them after the timeout; the real-time plant integrates every tick that came due."""

from movingmass_ros.core.pacing import Pace, Phase

T = 0.015


def _running(lockstep=True):
    pace = Pace(lockstep, T, resend_s=0.2, timeout_s=1.0)
    pace.phase = Phase.RUNNING
    return pace


def test_a_lockstep_tick_advances_on_its_status_and_only_once_the_gate_answered_its_pulse():
    pace = _running()
    pace.published(10.0, set())
    assert not pace.status(4, 5) and pace.status(5, 5)          # an older tick's status does not advance
    pace.published(10.1, {123, 456})
    assert not pace.status(6, 6) and not pace.gate_answer(123)  # a pulse unanswered: wait
    assert pace.gate_answer(456) and pace.missed == 0


def test_a_lockstep_tick_without_answers_is_resent_then_missed_after_the_timeout():
    pace = _running()
    pace.published(0.0, set())
    assert pace.watch(0.1) == '' and pace.watch(0.25) == 'resend'
    pace.resent(0.25)
    assert pace.watch(0.3) == '' and pace.lacking() == 'shaker status'
    assert pace.watch(1.01) == 'missed' and pace.missed == 1
    pace.published(2.0, {7})
    pace.status(1, 1)
    assert pace.lacking() == 'light-gate answer to the gate-2 pulse on /load/passage'


def test_nothing_is_due_while_waiting_or_in_real_time_from_the_watch():
    waiting = Pace(True, T, 0.2, 1.0)
    assert waiting.watch(5.0) == '' and not waiting.status(0, 0)
    assert _running(lockstep=False).watch(5.0) == ''


def test_the_real_time_plant_integrates_every_tick_that_came_due_and_counts_the_late_ones():
    pace = _running(lockstep=False)
    assert pace.due(1.1 * T, 0) == (1, 0)          # on time: tick 1 is due
    assert pace.due(0.99 * T, 0) == (1, 0)         # a timer a little early still publishes its tick
    assert pace.due(4.1 * T, 1) == (3, 2) and pace.late == 2   # ticks 2-4 due at once, 2 and 3 late
