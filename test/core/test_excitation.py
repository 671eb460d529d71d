"""core/excitation.py: the test signals (their spectra against the band, their bounds, their fades) and the law
that plays them on the empty beam and refuses with a load."""

import numpy as np
import pytest

from movingmass_ros.core.control import Passage
from movingmass_ros.core.excitation import ExcitationLaw, multisine_frequencies, multisine_period_s, signal
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.simulate import simulate
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import EXCITATION_SIGNALS


def _excite(cfg, **values):
    return cfg.updated({f'controller.excitation_{k}': v for k, v in values.items()})


@pytest.mark.parametrize('kind', EXCITATION_SIGNALS)
def test_every_signal_stays_within_its_amplitude_and_starts_and_ends_at_zero(cfg, kind):
    c = _excite(cfg, signal=kind, amplitude_v=1.5, duration_s=12.0, band_hz=[3.0, 30.0])
    u = signal(c)
    assert u.size == round(12.0 / c.controller.period_s)
    assert np.max(np.abs(u)) <= 1.5 + 1e-12 and np.max(np.abs(u)) > 1.0, np.max(np.abs(u))
    assert u[0] == 0.0 and u[-1] == 0.0


def test_the_multisine_puts_its_power_on_its_lines_in_the_band(cfg):
    """Two whole periods of 10 s: the spectrum's lines are the multiples of 0.1 Hz in [3, 30] Hz, nothing between
    (a periodic signal without leakage; the fades excepted, so measured on the middle periods)."""
    c = _excite(cfg, signal='multisine', amplitude_v=1.0, duration_s=40.0, period_s=10.0, band_hz=[3.0, 30.0],
                ramp_s=0.5)
    u = signal(c)
    T = c.controller.period_s
    period = multisine_period_s(c)
    n = round(period / T)
    assert n == 667                                         # 10 s as whole ticks (10.005 s)
    middle = u[n:3 * n]                                     # periods 2 and 3: no fade
    spectrum = np.abs(np.fft.rfft(middle)) ** 2
    f = np.fft.rfftfreq(middle.size, T)
    lines = multisine_frequencies((3.0, 30.0), period)
    on = np.isin(np.round(f, 9), np.round(lines, 9))
    assert on.sum() == lines.size == 270
    share = spectrum[on].sum() / spectrum.sum()
    assert share > 0.999, f'{share:.5f} of the power on the lines (bound 0.999)'


@pytest.mark.parametrize(('values', 'message'), [
    ({'band_hz': [5.0, 40.0]}, r'excitation_band_hz \[5.0, 40.0\].*33.3'),
    ({'band_hz': [10.0, 5.0]}, 'f_min < f_max'),
    ({'amplitude_v': 5.0}, 'excitation_amplitude_v 5 V: beyond shaker.voltage_limit_v'),
    ({'duration_s': 0.5}, 'shorter than its two fades'),
    ({'band_hz': [3.01, 3.09]}, 'no multiple'),
])
def test_a_signal_that_cannot_be_played_is_refused_naming_the_value(cfg, values, message):
    with pytest.raises(ConfigError, match=message):
        signal(_excite(cfg, **values))


def test_the_law_plays_the_signal_and_ends_at_zero_volts(cfg):
    c = _excite(cfg, duration_s=3.0)
    law, u = ExcitationLaw(c), signal(c)
    T = c.controller.period_s
    cmds = [law.step(5.0 + k * T) for k in range(u.size + 5)]
    assert np.allclose([cmd.voltage for cmd in cmds[:u.size]], u)
    assert {cmd.mode for cmd in cmds[1:u.size - 1]} == {'excite'}
    assert all(cmd.voltage == 0.0 and cmd.reason == 'excitation done' for cmd in cmds[u.size:])


def test_a_load_announced_during_the_signal_ramps_it_to_zero_and_ends_it(cfg):
    c = _excite(cfg, duration_s=20.0, ramp_s=0.3)
    law = ExcitationLaw(c)
    T = c.controller.period_s
    passage = Passage(1, 4.0, 0.3, 0.4, 0.6)
    volts, reasons = [], []
    for k in range(400):
        t = k * T
        cmd = law.step(t, None, [passage] if t >= 3.0 else [])
        volts.append(cmd.voltage)
        reasons.append(cmd.reason)
    first = round(3.0 / T)
    assert reasons[first].startswith('excitation refused: passage 1') and abs(volts[first - 1]) > 0.0
    ramp = np.abs(volts[first:first + round(0.3 / T) + 1])
    assert np.all(np.diff(ramp) <= 1e-12) and ramp[-1] == 0.0, ramp
    assert all(v == 0.0 for v in volts[first + round(0.3 / T):])     # for good: the signal does not resume


def test_the_simulated_empty_beam_answers_the_excitation(cfg):
    """Offline, control excite on the empty beam: the voltage is the signal, the beam moves (the first mode
    near 25 Hz lies in the band)."""
    c = _excite(cfg, duration_s=4.0, band_hz=[5.0, 33.0], amplitude_v=1.0)
    run = simulate(c, Scenario((), 4.5), 'excite', noise_m=1e-6, seed=1)
    n = signal(c).size
    assert np.allclose(run.u[:n], signal(c)) and np.all(run.u[n:] == 0.0)
    assert np.max(np.abs(run.w_true)) > 20e-6, np.max(np.abs(run.w_true))
