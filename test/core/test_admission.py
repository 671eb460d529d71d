"""core.admission: the ticks of a stream are admitted by their stamps, never adopted blindly."""

import math

import pytest

from movingmass_ros.core.admission import TickSequence, Verdict

T = 0.015


def _stream(seq, ticks, t0=10.0):
    return [seq.admit(k, t0 + k * T).verdict for k in ticks]


def test_a_regular_stream_is_admitted_tick_by_tick_and_repeats_and_history_are_told_apart():
    seq = TickSequence(T)
    assert _stream(seq, range(5)) == [Verdict.NEW] * 5
    assert seq.admit(4, 10.0 + 4 * T).verdict is Verdict.REPEAT          # a resent tick
    assert seq.admit(4, 10.5).verdict is Verdict.REPEAT                  # the same tick stamped later (a 0 V resend)
    assert seq.admit(2, 10.0 + 2 * T).verdict is Verdict.OLD             # latched history
    assert seq.admit(5 + 9, 10.0 + 14 * T).verdict is Verdict.NEW        # 9 samples lost: a gap, admitted


def test_a_tick_far_ahead_of_its_stamp_is_refused_and_the_real_stream_goes_on():
    seq = TickSequence(T)
    _stream(seq, range(10))
    bogus = seq.admit(10**12, 10.0 + 10 * T)
    assert bogus.verdict is Verdict.REFUSED and 'ahead of its stamp' in bogus.reason
    assert _stream(seq, range(10, 20)) == [Verdict.NEW] * 10
    assert seq.tick == 19


def test_a_stamp_jump_or_a_stamp_ahead_of_the_clock_is_refused():
    seq = TickSequence(T, max_gap_s=5.0)
    _stream(seq, range(3))
    jump = seq.admit(3 + round(1000.0 / T), 10.0 + 1000.0)
    assert jump.verdict is Verdict.REFUSED and 'jumps' in jump.reason
    ahead = seq.admit(3, 10.0 + 3 * T, now_s=10.0 + 2 * T - 0.5, max_lead_s=0.1)
    assert ahead.verdict is Verdict.REFUSED and 'ahead of the clock' in ahead.reason
    for stamp in (math.nan, math.inf, -1.0):
        assert seq.admit(3, stamp).verdict is Verdict.REFUSED
    assert seq.admit(3, 10.0 + 3 * T, now_s=10.0 + 3 * T, max_lead_s=0.1).verdict is Verdict.NEW


def test_a_restarted_source_is_followed_after_confirm_consistent_messages_but_one_message_never_rebases():
    seq = TickSequence(T, confirm=3)
    _stream(seq, range(100))
    # a restarted plant: ticks from 0 again on a newer time base
    restart = [seq.admit(k, 50.0 + k * T) for k in range(4)]
    assert [a.verdict for a in restart] == [Verdict.REFUSED, Verdict.REFUSED, Verdict.NEW, Verdict.NEW]
    assert 're-based' in restart[2].reason and seq.tick == 3
    # single bogus messages interleaved with the real stream never build a chain
    for k in range(4, 20):
        assert seq.admit(k, 50.0 + k * T).verdict is Verdict.NEW
        assert seq.admit(10**9 + k, 50.0 + k * T + 0.001).verdict is Verdict.REFUSED


def test_the_period_must_be_positive():
    with pytest.raises(ValueError, match='period_s'):
        TickSequence(0.0)
