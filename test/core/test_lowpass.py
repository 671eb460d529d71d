"""The streaming filter equals scipy's sosfilt on the same samples, however they are chunked."""

import numpy as np
import pytest
import scipy.signal

from movingmass_ros.core.lowpass import LowPass


@pytest.mark.parametrize('order', [2, 10])
def test_sample_by_sample_equals_sosfilt(order):
    rng = np.random.default_rng(3)
    x = rng.normal(size=(500, 3))
    lp = LowPass.butterworth(order, 10.0, 1 / 0.015, channels=3)
    y = np.array([lp.step(row) for row in x])
    ref = scipy.signal.sosfilt(lp.sos, x, axis=0)
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-14)


def test_reset_of_one_channel_restarts_only_that_channel():
    lp = LowPass.butterworth(4, 10.0, 66.7, channels=2)
    for _ in range(20):
        lp.step(np.ones(2))
    lp.reset(0)
    out = lp.step(np.ones(2))
    fresh = LowPass.butterworth(4, 10.0, 66.7, channels=1).step(np.ones(1))
    assert out[0] == pytest.approx(fresh[0])
    assert out[1] != pytest.approx(fresh[0])


def test_paper_filter_settles_and_attenuates_the_first_mode():
    lp = LowPass.butterworth(10, 10.0, 1 / 0.015, channels=1)
    assert 10 < lp.settle_samples() < 80
    _w, h = scipy.signal.sosfreqz(lp.sos, worN=[10.0, 24.0], fs=1 / 0.015)
    assert abs(h[0]) == pytest.approx(2**-0.5, rel=1e-6)  # -3 dB at f_3dB
    assert abs(h[1]) < 1e-3  # mode 1 with the shaker (~24 Hz) is gone from qdot
