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


def test_a_tare_subtracts_the_mean_of_the_window_from_then_on_and_keeps_its_offset_when_refused():
    import numpy as np

    from movingmass_ros.core.tare import Tare

    rng = np.random.default_rng(2)
    tare = Tare(3, samples=40, window_s=0.6, loads=[('load 1 (0.371 kg)', 5.0, 7.0)])
    rest = np.array([1e-4, -5e-5, 2e-5])
    for _ in range(40):
        tare.take(rest + rng.normal(0.0, 1e-6, 3), [True, True, True])
    done, said = tare.request(1.0)
    assert done and said.startswith('rest +0.') and ' mm subtracted, now ' in said, said
    assert np.allclose(tare.offset, rest, atol=5e-7)          # 1 um noise over 40 readings
    for _ in range(40):
        tare.take(rng.normal(0.0, 1e-6, 3), [True, True, True])
    done, said = tare.request(5.3)
    assert not done and said.startswith('load 1 (0.371 kg) is announced or on the beam'), said
    assert np.allclose(tare.offset, rest, atol=5e-7)
    tare.take(np.array([0.0, np.nan, 0.0]), [True, True, True])     # a NaN breaks sensor 1's window
    assert tare.request(9.0) == (False, 'too few valid readings to tare (sensor 1: 0 readings of 40)')
