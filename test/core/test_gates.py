"""Light gates: passages from two pulses, and every implausible event rejected with its reason."""

import math

import pytest

from movingmass_ros.core.gates import FIRST, SECOND, PassageDetector


@pytest.fixture
def gates():
    return PassageDetector(spacing_m=0.1, distance_to_beam_m=0.05, min_speed_m_s=0.15, max_speed_m_s=1.5,
                           dead_time_s=0.02, length_m=0.6)


def test_two_pulses_make_a_passage(gates):
    assert gates.pulse(FIRST, 1.0) is None
    ev = gates.pulse(SECOND, 1.0 + 0.1 / 0.55)
    assert ev.valid and ev.passage_id == 1 and ev.reason == ''
    assert ev.speed_m_s == pytest.approx(0.55)
    assert ev.entry_s == pytest.approx(1.0 + 0.15 / 0.55)
    assert ev.traverse_s == pytest.approx(0.6 / 0.55)
    assert gates.pulse(FIRST, 3.0) is None
    assert gates.pulse(SECOND, 3.2).passage_id == 2


@pytest.mark.parametrize(('pulses', 'reason'), [
    ([(SECOND, 1.0)], 'gate 2 without gate 1'),
    ([(FIRST, 1.0), (FIRST, 1.5)], 'gate 1 twice without gate 2'),
    ([(FIRST, 1.0), (SECOND, 1.005)], 'speed 20 m/s outside 0.15-1.5 m/s'),
    ([(FIRST, 1.0), (SECOND, 1.9)], 'speed 0.111 m/s outside'),
    ([(FIRST, 1.0), (FIRST, 1.01)], 'gate 1 triggered again within the dead time'),
])
def test_implausible_events_are_rejected_with_a_reason(gates, pulses, reason):
    events = [gates.pulse(g, t) for g, t in pulses]
    rejected = [e for e in events if e is not None and not e.valid]
    assert rejected and reason in rejected[-1].reason
    assert rejected[-1].passage_id == 0 and math.isnan(rejected[-1].entry_s)


def test_a_lost_second_pulse_times_out(gates):
    gates.pulse(FIRST, 1.0)
    assert gates.poll(1.0 + gates.timeout_s - 0.01) is None
    ev = gates.poll(1.0 + gates.timeout_s + 0.01)
    assert not ev.valid and 'no gate 2 pulse' in ev.reason
    assert gates.pulse(SECOND, 2.0).reason.startswith('gate 2 without gate 1')  # the time base was not kept
