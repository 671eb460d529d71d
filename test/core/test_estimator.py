"""Modal estimator: exact on the modes it models, degrades with lost sensors, refuses bad layouts."""

import numpy as np
import pytest

from movingmass_ros.core.estimator import ModalEstimator, mode_shape_matrix
from movingmass_ros.errors import ModelError


def _estimator(cfg, **kw):
    args = {'positions_m': cfg.sensors.positions_m, 'length_m': 0.6, 'n_modes': 3, 'period_s': 0.015,
            'lowpass_order': 10, 'lowpass_cutoff_hz': 10.0, 'max_condition_number': 1000.0, **kw}
    return ModalEstimator(**args)


def test_static_modal_state_is_recovered_exactly(cfg):
    est = _estimator(cfg)
    q = np.array([-1.2e-3, 2e-4, -5e-5])
    w = mode_shape_matrix(cfg.sensors.positions_m, 0.6, 3) @ q
    for _ in range(100):
        out = est.step(w, [True] * 3)
    np.testing.assert_allclose(out.q, q, rtol=1e-12)
    np.testing.assert_allclose(out.qdot, 0.0, atol=1e-15)
    assert out.valid and out.status == '' and out.sensors == (0, 1, 2)


def test_slow_ramp_gives_its_rate_after_the_filter_delay(cfg):
    est = _estimator(cfg)
    psi = mode_shape_matrix(cfg.sensors.positions_m, 0.6, 3)
    rate = np.array([1e-3, -2e-4, 0.0])  # m/s
    for k in range(200):
        out = est.step(psi @ (rate * k * 0.015), [True] * 3)
    np.testing.assert_allclose(out.qdot, rate, rtol=1e-6, atol=1e-12)


def test_lost_sensor_degrades_to_fewer_modes_and_recovers(cfg):
    est = _estimator(cfg)
    psi = mode_shape_matrix(cfg.sensors.positions_m, 0.6, 3)
    q = np.array([-1e-3, 1e-4, 0.0])
    w = psi @ q
    est.step(w, [True] * 3)
    out = est.step(np.array([w[0], np.nan, w[2]]), [True, True, True])  # NaN despite "valid"
    assert out.valid and out.sensors == (0, 2)
    assert np.isfinite(out.q[:2]).all() and np.isnan(out.q[2])
    assert 'invalid sensor 1 (0.25 m)' in out.status and '2 of 3 modes' in out.status
    for _ in range(est.settle_ticks - 1):
        out = est.step(w, [True] * 3)
        assert out.sensors == (0, 2) and 'settling sensor 1' in out.status
    out = est.step(w, [True] * 3)
    assert out.sensors == (0, 1, 2) and out.status == ''


def test_no_valid_sensor_means_no_estimate(cfg):
    out = _estimator(cfg).step(np.zeros(3), [False] * 3)
    assert not out.valid and np.isnan(out.q).all() and 'no modes' in out.status


def test_ill_conditioned_layout_is_refused_with_its_condition_number(cfg):
    with pytest.raises(ModelError, match=r'condition number (inf|[0-9.e+]+) for 3 modes'):
        _estimator(cfg, positions_m=(0.15, 0.15, 0.35))  # singular: two sensors in one place
    with pytest.raises(ModelError, match=r'condition number [0-9.e+]+ .*max_condition_number'):
        _estimator(cfg, positions_m=(0.15, 0.1501, 0.35))  # nearly so: cond ~ 1e4
    assert _estimator(cfg).condition_number == pytest.approx(3.70, abs=0.01)  # the rig's layout


def test_a_deflection_beyond_the_plausible_range_is_an_invalid_sensor(cfg):
    est = _estimator(cfg, max_deflection_m=0.01)
    est.step(np.zeros(3), [True] * 3)
    out = est.step(np.array([0.0, 0.05, np.inf]), [True] * 3)
    assert out.sensors == (0,) and 'invalid sensor 1 (0.25 m), 2 (0.35 m)' in out.status


def test_a_short_gap_is_bridged_by_interpolation_and_a_long_one_restarts(cfg):
    """Two lost samples of a ramp: the bridged estimate equals the one that saw every sample."""
    psi = mode_shape_matrix(cfg.sensors.positions_m, 0.6, 3)
    ramp = [psi @ np.array([-1e-5 * k, 2e-6 * k, 0.0]) for k in range(60)]
    full, bridged = _estimator(cfg, max_bridged_ticks=2), _estimator(cfg, max_bridged_ticks=2)
    for k, w in enumerate(ramp):
        a = full.step(w, [True] * 3)
        if k not in (40, 41):
            b = bridged.step(w, [True] * 3, 3 if k == 42 else 1)
    np.testing.assert_allclose(b.qdot, a.qdot, rtol=1e-12, atol=1e-15)
    out = bridged.step(ramp[-1], [True] * 3, 4)                  # three lost samples: start again
    assert not out.valid and 'settling sensor 0' in out.status
    for _ in range(bridged.settle_ticks - 1):
        out = bridged.step(ramp[-1], [True] * 3)
    assert out.valid and out.status == ''
