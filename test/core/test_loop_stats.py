"""Loop statistics: missed deadlines are counted, never absorbed."""

import math

import pytest

from movingmass_ros.core.loop_stats import LoopStats


def test_gaps_and_late_states_count_as_missed():
    stats = LoopStats(deadline_s=0.015)
    for k in range(10):
        stats.arrival(k, 0.015 * k + 0.001, 0.015 * k)
        stats.computed(1e-4, True)
    stats.arrival(12, 0.015 * 12 + 0.001, 0.015 * 12)   # ticks 10 and 11 never came
    stats.arrival(13, 0.015 * 13 + 0.030, 0.015 * 13)   # 30 ms late
    stats.computed(2e-4, False)
    assert stats.ticks == 12 and stats.missed == 3 and stats.invalid == 1
    window = stats.take_window(0.2)
    assert window.period_min == pytest.approx(0.015)
    assert window.compute_max == pytest.approx(2e-4)
    empty = stats.take_window(0.3)  # a window without ticks reports no numbers, not the last ones
    assert math.isnan(empty.period_mean) and math.isnan(empty.compute_max)
    assert empty.window_s == pytest.approx(0.1)
