"""core/tare.py: the rest position from the last readings, and a tare refused while a load is about."""

import pytest

from movingmass_ros.core.tare import RestWindow, occupied


def test_the_rest_is_the_mean_of_the_last_readings_of_each_sensor():
    window = RestWindow(2, samples=4)
    window.add(0, [9.0, 1.0, 2.0, 3.0, 4.0])           # the first falls out of the window
    window.add(1, [-1.0, -3.0])
    assert window.rest() == ([pytest.approx(2.5), pytest.approx(-2.0)], '')
    window.drop(1)
    assert window.rest()[1] == 'too few valid readings to tare (sensor 1: 0 readings of 4)'
    window.clear()
    window.add(0, [1.0, 1.0])
    rest, why = window.rest()
    assert rest == [] and why == 'too few valid readings to tare (sensor 1: 0 readings of 4)'


def test_a_load_announced_or_on_the_beam_within_the_window_refuses_the_tare():
    loads = [('load 1 (0.371 kg)', 2.0, 3.7)]
    assert occupied(loads, 0.5, 1.0) == '' and occupied(loads, 4.0, 4.5) == ''
    assert occupied(loads, 3.5, 4.0).startswith('load 1 (0.371 kg) is announced or on the beam from 2.00 s to 3.70 s')
    assert occupied(loads, 1.6, 2.1) != ''           # the window reaches its first gate pulse
