"""Shaker output: saturation, and the watchdog ramps to 0 V when commands stop."""

import math

import pytest

from movingmass_ros.core.shaker import (
    FAULT_LATE,
    FAULT_NONFINITE,
    FAULT_SATURATED,
    FAULT_STALE,
    OK,
    RAMPING,
    TRIPPED,
    ShakerOutput,
)


def test_saturation_and_nonfinite_commands():
    out = ShakerOutput(4.0, 0.05, 0.03)
    assert out.command(2.5, 0.0).voltage == 2.5
    sat = out.command(-7.0, 0.015)
    assert sat.voltage == -4.0 and sat.faults == FAULT_SATURATED
    bad = out.command(math.nan, 0.03)
    assert bad.voltage == 0.0 and bad.faults == FAULT_NONFINITE
    assert out.command(1.0, 0.045, age_s=0.004).command_age_s == 0.004   # the command's age when applied


def test_watchdog_ramps_to_zero_and_recovers():
    out = ShakerOutput(4.0, 0.05, 0.03)
    assert out.tick(0.0).watchdog == TRIPPED  # nothing commanded yet: 0 V
    out.command(3.0, 1.0)
    assert out.tick(1.04).voltage == 3.0 and out.tick(1.04).watchdog == OK
    mid = out.tick(1.065)
    assert mid.watchdog == RAMPING and mid.faults == FAULT_STALE and mid.voltage == pytest.approx(1.5)
    end = out.tick(1.085)
    assert end.watchdog == TRIPPED and end.voltage == 0.0 and end.command_age_s == pytest.approx(0.085)
    assert out.command(1.0, 1.2).voltage == 1.0 and out.tick(1.21).watchdog == OK


def test_a_command_older_than_the_timeout_is_refused_and_the_output_held():
    out = ShakerOutput(4.0, 0.05, 0.03)
    first = out.command(2.0, 0.0, age_s=0.07)                 # nothing applied yet: 0 V, tripped
    assert (first.voltage, first.watchdog, first.faults) == (0.0, TRIPPED, FAULT_STALE | FAULT_LATE)
    out.command(2.0, 1.0, age_s=0.01)
    held = out.command(-3.0, 1.015, age_s=0.06)
    assert (held.voltage, held.watchdog, held.faults, held.command_age_s) == (2.0, OK, FAULT_LATE, 0.06)
    assert out.command_v == 2.0 and out.tick(1.07).watchdog == RAMPING   # the refused one did not refresh it
    assert out.command(1.0, 1.1, age_s=math.nan).voltage == 1.0         # unknown age: applied
