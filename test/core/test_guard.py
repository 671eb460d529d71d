"""The stability guard: loads the scheduled loop cannot hold are refused before they reach the beam."""

import numpy as np
import pytest
from scipy.signal import cont2discrete

from movingmass_ros.core.control import ControlLaw, Passage
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.guard import StabilityGuard
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.stability import sampled_loop


def _guard(cfg):
    schedule = GainSchedule.build(cfg)
    return schedule, StabilityGuard(cfg, schedule)


def test_the_rig_configuration_is_predicted_stable_over_the_gate_speed_range(cfg):
    _, guard = _guard(cfg)
    g = cfg.light_gates
    for m in cfg.loads.masses_kg:
        for v in (g.min_speed_m_s, 0.55, g.max_speed_m_s):
            assert guard.passage_rho(m, v) < 1.0 and guard.check(m, v) == ''
    assert guard.ti_reason() == ''
    for mass, speed in ((0.5, 0.0), (0.5, -0.3), (0.5, float('nan')), (0.0, 0.3), (float('inf'), 0.3)):
        assert 'no prediction' in guard.check(mass, speed)          # refused, no division by zero


def test_the_hold_matches_scipys_zero_order_hold(cfg):
    _, guard = _guard(cfg)
    A = guard.model.unloaded_A()
    Phi, Gamma = guard._hold(A[None])
    Ad, Bd, *_ = cont2discrete((A, guard.model.B[:, None], np.eye(A.shape[0]), 0), cfg.controller.period_s, 'zoh')
    np.testing.assert_allclose(Phi[0], Ad, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Gamma[0], Bd[:, 0], rtol=1e-10, atol=1e-15)


def test_continuous_full_state_gain_is_refused_like_the_full_analysis_predicts(cfg):
    full = cfg.updated({'controller.design': 'continuous', 'controller.states': ['all']})
    _, guard = _guard(full)
    assert guard.passage_rho(0.509, 0.55) > 5 and 'predicted unstable' in guard.check(0.509, 0.55)
    assert 'time-invariant loop predicted unstable' in guard.ti_reason()
    assert not sampled_loop(full, 0.509, 0.55).stable          # the truth-model analysis agrees


def test_heavy_load_is_refused_and_the_law_falls_back_with_the_reason(cfg):
    """Paper 5.2: at 0.55 m/s the scheduled loop goes unstable for masses of several kilograms."""
    heavy = cfg.updated({'controller.schedule_masses_kg': [0.25, 0.55, 4.0, 8.0]})
    schedule, guard = _guard(heavy)
    assert guard.check(4.0, 0.55) == '' and 'predicted unstable at 8 kg' in guard.check(8.0, 0.55)
    law = ControlLaw(heavy.updated({'controller.mode': 'tv'}), schedule, guard)
    estimate = ModalEstimate(np.full(3, 1e-4), np.zeros(3), True, (0, 1, 2), '')
    cmd = law.step(0.5, estimate, [Passage(1, 0.0, 0.55, 8.0, heavy.beam.length_m)])
    assert cmd.mode == 'ti' and 'passage 1: loop predicted unstable at 8 kg' in cmd.reason
    np.testing.assert_array_equal(cmd.gain, schedule.ti_gain)
    assert law.step(0.5, estimate, [Passage(2, 0.0, 0.55, 4.0, heavy.beam.length_m)]).mode == 'tv'


def test_an_unstable_time_invariant_law_becomes_zero_volts(cfg):
    full = cfg.updated({'controller.design': 'continuous', 'controller.states': ['all'], 'controller.mode': 'ti'})
    schedule, guard = _guard(full)
    cmd = ControlLaw(full, schedule, guard).step(0.0, ModalEstimate(np.full(3, 1e-4), np.zeros(3), True, (0, 1, 2), ''))
    assert cmd.mode == 'none' and cmd.voltage == 0.0 and 'predicted unstable' in cmd.reason


@pytest.mark.parametrize('speed', [0.3, 0.55])
def test_guard_and_truth_model_analysis_agree_on_the_rig(cfg, speed):
    _, guard = _guard(cfg)
    assert (guard.passage_rho(0.509, speed) < 1.0) == sampled_loop(cfg, 0.509, speed).stable
