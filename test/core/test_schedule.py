"""Gain schedule: exact at its grid points, time-stretched to the speed, refuses foreign masses."""

import numpy as np
import pytest

from movingmass_ros.core.design import Design
from movingmass_ros.core.schedule import GainSchedule


@pytest.fixture(scope='module')
def schedule(cfg):
    return GainSchedule.build(cfg)


def test_grid_points_are_the_designed_gains(cfg, schedule):
    d = Design(cfg)
    direct = d.tv(0.371, 0.55, schedule.tau) * d.mask
    for i in (0, 500, 1999):
        np.testing.assert_allclose(schedule.gain(0.371, 0.55, schedule.tau[i]), direct[i], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(schedule.ti_gain, d.ti().K * d.mask)


def test_mass_interpolation_is_linear_between_grid_masses(schedule):
    tau = 0.4
    a, b = schedule.gain(0.322, 0.55, tau), schedule.gain(0.371, 0.55, tau)
    np.testing.assert_allclose(schedule.gain(0.3465, 0.55, tau), 0.5 * (a + b), rtol=1e-12)


def test_time_stretching_indexes_by_position_on_the_beam(schedule):
    """The same position x = tau L gives the same gain at any speed: stretched, not recomputed."""
    for tau in (0.1, 0.5, 0.93):
        np.testing.assert_array_equal(schedule.gain(0.509, 0.3, tau), schedule.gain(0.509, 0.55, tau))


@pytest.mark.parametrize('design', ['continuous', 'discrete'])
def test_stretched_gain_tracks_the_gain_designed_for_the_speed(cfg, design):
    """Paper Fig. 16: k1 stretched from the grid speed (0.55 m/s) against the gain designed for the
    actual speed. Exact at the grid speed and further off the further the speed; the continuous
    design's gain keeps its shape near the grid speed (docs/model.md reports the sweep 0.22-0.95 m/s)."""
    c = cfg.updated({'controller.design': design})
    d = Design(c)
    schedule = GainSchedule.build(c, masses=[0.509])
    tau = schedule.tau
    body = tau < 0.95  # the terminal layer scales with the hold period, not with the passage

    def error(v):
        exact = (d.tv(0.509, v, tau) * d.mask)[body, 0]
        stretched = np.array([schedule.gain(0.509, v, t)[0] for t in tau[body]])
        return np.abs(stretched - exact).max() / np.abs(exact).max()

    assert error(0.55) < 1e-12
    assert error(0.5) < error(0.8) < error(0.95)
    if design == 'continuous':
        assert error(0.3) < 0.1 and error(0.5) < 0.1


def test_mass_outside_the_grid_is_refused(schedule):
    assert schedule.covers(0.261) and schedule.covers(0.509) and not schedule.covers(0.6)
    with pytest.raises(ValueError, match='outside the schedule'):
        schedule.gain(0.6, 0.55, 0.5)


def test_clamp_reads_a_mass_within_the_tolerance_at_the_nearest_edge(schedule):
    assert schedule.clamp(0.5101, 0.02) == 0.509 and schedule.clamp(0.2575, 0.02) == 0.261
    assert schedule.clamp(0.4, 0.02) == 0.4                            # inside: unchanged
    assert schedule.clamp(0.53, 0.02) == 0.53 and not schedule.covers(0.53)   # beyond the tolerance: refused
    assert schedule.clamp(0.5101, 0.0) == 0.5101


def test_the_speed_axis_interpolates_between_two_designed_speeds_and_holds_beyond_them(cfg):
    """A schedule over two speeds (rig.yaml has one): at each grid speed the gain designed for it, between
    them the linear blend of the two at the same tau, outside them the nearest speed's gain."""
    two = cfg.updated({'controller.schedule_speeds_m_s': [0.3, 0.55]})
    s = GainSchedule.build(two, masses=[0.371, 0.509])
    d = Design(two)
    assert tuple(s.speeds) == (0.3, 0.55)
    for i in (100, 1000, 1900):
        tau = s.tau[i]
        for v in (0.3, 0.55):
            np.testing.assert_allclose(s.gain(0.509, v, tau), (d.tv(0.509, v, s.tau) * d.mask)[i], rtol=1e-12,
                                       atol=1e-12)
        w = (0.4 - 0.3) / (0.55 - 0.3)
        np.testing.assert_allclose(s.gain(0.509, 0.4, tau),
                                   (1 - w) * s.gain(0.509, 0.3, tau) + w * s.gain(0.509, 0.55, tau), rtol=1e-12)
        np.testing.assert_array_equal(s.gain(0.509, 0.2, tau), s.gain(0.509, 0.3, tau))
        np.testing.assert_array_equal(s.gain(0.509, 0.9, tau), s.gain(0.509, 0.55, tau))
    assert not np.allclose(s.gain(0.509, 0.3, 0.5), s.gain(0.509, 0.55, 0.5))
