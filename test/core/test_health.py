"""core/health.py: a stream's level by the age of its last message, a rate between two reports."""

import math

import pytest

from movingmass_ros.core.health import ERROR, OK, STALE, STREAM_ERROR_TICKS, STREAM_STALE_S, RateMeter, stream_level

T = 0.015


def test_a_stream_is_ok_while_it_comes_error_after_some_periods_without_and_stale_once_gone():
    assert stream_level(None, T) == (STALE, 'no sample yet')
    assert stream_level(2 * T, T) == (OK, '')
    assert stream_level(STREAM_ERROR_TICKS * T, T) == (ERROR, f'no sample for {STREAM_ERROR_TICKS * T * 1e3:.0f} ms')
    assert stream_level(STREAM_STALE_S - 1e-3, T)[0] == ERROR
    assert stream_level(STREAM_STALE_S, T) == (STALE, f'no sample for {STREAM_STALE_S:.1f} s')


def test_the_rate_is_the_events_since_the_last_report_over_the_time_between():
    meter = RateMeter()
    assert math.isnan(meter.rate(10.0))
    meter.count += 66
    assert meter.rate(11.0) == pytest.approx(66.0)
    meter.count += 33
    assert meter.rate(11.5) == pytest.approx(66.0)
    assert meter.rate(12.5) == 0.0                     # nothing came in the last second
