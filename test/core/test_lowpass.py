"""The streaming filter equals scipy's sosfilt on the same samples, however they are chunked."""

import numpy as np
import pytest
import scipy.signal

from movingmass_ros.core.lowpass import LowPass, butterworth_sos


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


@pytest.mark.parametrize('order', range(1, 11))
@pytest.mark.parametrize(('cutoff_hz', 'fs_hz'), [(10.0, 1 / 0.015), (3.0, 100.0), (16.6, 66.7)])
def test_the_design_equals_scipy_butter(order, cutoff_hz, fs_hz):
    ours = butterworth_sos(order, cutoff_hz, fs_hz)
    ref = scipy.signal.butter(order, cutoff_hz, btype='low', output='sos', fs=fs_hz)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-13)


@pytest.mark.parametrize('order', [3, 7])
def test_near_nyquist_the_sections_differ_from_scipy_but_the_filter_is_the_same(order):
    ours = butterworth_sos(order, 30.0, 66.7)          # scipy moves the odd zero to the real pole here
    ref = scipy.signal.butter(order, 30.0, btype='low', output='sos', fs=66.7)
    freqs = np.linspace(0.0, 33.3, 200)
    np.testing.assert_allclose(scipy.signal.sosfreqz(ours, worN=freqs, fs=66.7)[1],
                               scipy.signal.sosfreqz(ref, worN=freqs, fs=66.7)[1], rtol=1e-10, atol=1e-13)


def test_settling_is_read_off_the_impulse_response_of_sosfilt():
    lp = LowPass.butterworth(10, 10.0, 1 / 0.015, channels=1)
    impulse = np.zeros(4096)
    impulse[0] = 1.0
    tail = np.cumsum(np.abs(scipy.signal.sosfilt(lp.sos, impulse))[::-1])[::-1]
    assert lp.settle_samples() == int(np.argmax(tail < 0.01 * tail[0]))


@pytest.mark.parametrize(('order', 'cutoff_hz'), [(0, 10.0), (2, 0.0), (2, 40.0)])
def test_a_design_outside_its_range_is_refused_with_the_values(order, cutoff_hz):
    with pytest.raises(ValueError, match=f'order {order} .* cutoff {cutoff_hz}'):
        butterworth_sos(order, cutoff_hz, 66.7)
