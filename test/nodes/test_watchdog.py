"""nodes/watchdog.py: a periodic check on its own thread."""

import threading
import time

import pytest

from movingmass_ros.nodes.watchdog import WatchdogThread, next_due


def test_the_check_runs_on_its_own_thread_while_the_caller_blocks_and_stops_on_request():
    calls: list[str] = []
    watchdog = WatchdogThread(0.01, lambda: calls.append(threading.current_thread().name), 'probe')
    watchdog.start()
    time.sleep(0.2)                                   # the caller blocks; the checks go on
    watchdog.stop()
    count = len(calls)
    time.sleep(0.05)
    assert count >= 3 and set(calls) == {'probe'}, f'{count} checks in 0.2 s (at least 3), threads {set(calls)}'
    assert len(calls) == count and not watchdog.running, 'a check after stop()'


def test_an_overrunning_check_skips_the_periods_it_missed():
    assert next_due(1.0, 1.004, 0.01) == pytest.approx(1.01)       # on time: the next point
    assert next_due(1.0, 1.055, 0.01) == pytest.approx(1.06)       # 5 periods missed: not made up
    assert next_due(1.0, 1.06, 0.01) == pytest.approx(1.07)        # exactly on a point: the one after


def test_a_period_that_is_not_positive_is_refused_with_its_value():
    with pytest.raises(ValueError, match=r"period 0\.0 s"):
        WatchdogThread(0.0, lambda: None, 'probe')
