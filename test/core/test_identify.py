"""core/identify.py: the empty beam and the shaker identified from a multisine excitation's raw samples, on a
simulated rig whose truth is drawn at random apart from the model (the fit starts from config/rig.yaml)."""

import numpy as np
import pytest

from movingmass_ros.analysis.identification import simulated_spectra
from movingmass_ros.core import identify as idf
from movingmass_ros.truth import truth_config

SPREAD = {'beam.flexural_rigidity_n_m2': (0.9, 1.1), 'beam.damping_ratio': (0.5, 2.0),
          'shaker.force_constant': (0.4, 3.0), 'shaker.pole_rad_s': (0.7, 1.3), 'shaker.stiffness_n_m': (0.8, 1.2)}


def _measured(cfg, truth, seed):
    """The excitation (config/rig.yaml: 40 s multisine at 1 V) on the truth, the lasers at 1 kHz, 1 um noise."""
    return simulated_spectra(cfg, truth, 1e-6, seed)


@pytest.mark.parametrize('seed', [11])
def test_a_random_truth_is_identified_within_the_issues_bounds(cfg, seed):
    rng = np.random.default_rng(seed)
    flat = cfg.flat()
    overlay = {name: float(rng.uniform(*SPREAD[name]) * flat[name]) for name in SPREAD}
    truth = truth_config(cfg, overlay)
    data, u_max = _measured(cfg, truth, seed)
    found = idf.identify(cfg, data)
    f_true, zeta_true = idf.poles(truth, 8)
    err_f = np.abs(np.array(found.frequencies_hz) / f_true - 1)
    gain_true = truth.shaker.force_constant * truth.shaker.input_gain / truth.shaker.pole_rad_s
    err_gain = abs(found.static_gain_n_per_v / gain_true - 1)
    alpha = found.parameters['shaker.pole_rad_s']
    z_alpha = abs(alpha - truth.shaker.pole_rad_s) / found.uncertainty['shaker.pole_rad_s']
    text = (f'truth {overlay}: f {np.round(found.frequencies_hz, 2)} against {np.round(f_true, 2)}, zeta '
            f'{found.damping_ratio[0]:.4f} against {zeta_true[0]:.4f}, gain {found.static_gain_n_per_v:.4f} against '
            f'{gain_true:.4f} N/V, alpha {alpha:.0f} +- {found.uncertainty["shaker.pole_rad_s"]:.0f} against '
            f'{truth.shaker.pole_rad_s:.0f} rad/s')
    assert u_max <= 2.0 and cfg.controller.excitation_duration_s <= 60.0
    assert err_f[0] <= 0.005 and max(err_f[1:]) <= 0.02, text
    assert abs(found.damping_ratio[0] / zeta_true[0] - 1) <= 0.2, text
    assert err_gain <= 0.05 and z_alpha <= 3.0, text
    assert found.residual < 0.05, f'relative residual {found.residual:.3f} (bound 0.05)'


def test_too_short_an_excitation_is_refused_with_the_count_of_periods(cfg):
    from movingmass_ros.errors import ConfigError

    short = cfg.updated({'controller.excitation_duration_s': 25.0})
    with pytest.raises(ConfigError, match=r'1 whole multisine period\(s\) of 10.005 s after the first 1'):
        _measured(short, short, 1)


@pytest.mark.parametrize('uniform', [True, False], ids=['one grid', 'blocks stamped late, a sample lost'])
def test_the_coefficients_are_the_direct_sum_over_the_samples_times(cfg, uniform):
    """spectra's sums by chunks on a grid (core.identify.fourier_sums) against e^{-i 2 pi f t} summed over every
    sample's own time, on a 1 kHz stream of 15-sample blocks: on one grid, and with each block's stamp up to
    50 us late and one sample missing."""
    rng = np.random.default_rng(3)
    f = np.sort(rng.uniform(0.1, 500.0, 800))
    stamps = 0.015 * np.arange(300) + (0.0 if uniform else rng.uniform(0.0, 5e-5, 300))
    t = np.concatenate([s + np.arange(15) * 1e-3 for s in stamps])
    t = t if uniform else np.delete(t, 1000)
    w = rng.normal(size=(t.size, 3))
    direct = np.exp(-2j * np.pi * np.outer(f, t)) @ w
    chunked = idf.fourier_sums(f, t, w, 1e-3)
    error = float(np.abs(chunked - direct).max() / np.abs(direct).max())
    print(f'{t.size} samples, {f.size} lines: largest difference {error:.1e} of the largest coefficient')
    assert error < 1e-10
