"""The simulated lasers: offset, seeded noise and quantisation; the noise drawn ahead for a stack of runs is the
noise their reads would have drawn one by one."""

import numpy as np

from movingmass_ros.core.sensors import SimulatedSensors


def test_a_reading_is_the_truth_plus_offset_and_noise_rounded_to_the_quantum():
    offset = np.array([1e-5, 0.0, -2e-5])
    quiet = SimulatedSensors(tuple(offset), 0.0, 1.2e-6, seed=1)
    w = np.array([1.0e-4, -3.3e-4, 7.77e-4])
    got = quiet.read(w)
    np.testing.assert_array_equal(got, 1.2e-6 * np.round((w + offset) / 1.2e-6))
    assert np.max(np.abs(got - w - offset)) <= 0.6e-6
    noisy = SimulatedSensors((0.0, 0.0, 0.0), 1e-6, 0.0, seed=2)
    spread = np.std([noisy.read(w) - w for _ in range(4000)])
    print(f'noise std {spread:.3e} m (configured 1e-6)')
    assert abs(spread - 1e-6) < 0.05e-6


def test_the_noise_drawn_ahead_is_what_the_reads_draw_one_by_one():
    truth = np.random.default_rng(0).normal(0.0, 1e-3, (50, 3))
    one_by_one = SimulatedSensors((1e-5, 0.0, 0.0), 1e-6, 1.2e-6, seed=7)
    ahead = SimulatedSensors((1e-5, 0.0, 0.0), 1e-6, 1.2e-6, seed=7)
    noise = ahead.noise_ahead(50, 3)
    assert noise is not None and noise.shape == (50, 3)
    np.testing.assert_array_equal(np.array([one_by_one.read(w) for w in truth]), ahead.reading(truth, noise))
    assert SimulatedSensors((0.0,) * 3, 0.0, 0.0, seed=7).noise_ahead(50, 3) is None
