"""Stability along the passage: the paper's margins on the design model, and the sampled loop."""

import numpy as np
import pytest

from movingmass_ros.core.stability import passage_poles, sampled_loop


@pytest.fixture(scope='module')
def continuous(cfg):
    return cfg.updated({'controller.design': 'continuous'})


def test_the_continuous_reduced_order_loop_loses_stability_far_below_the_papers_limits(continuous):
    """Frozen poles of the continuous loop on the design model, reduced order [q1, q2, qdot1]: stable at
    the paper's 0.509 kg / 0.55 m/s, but the limits are thresholds far below the paper's 6.5 kg and
    5.6 m/s: between 0.65 and 0.68 kg at 0.55 m/s, between 1.15 and 1.2 m/s at 0.5 kg. The full-state
    gain is still stable at 0.5 kg / 5.6 m/s, as in the paper's Fig. 10."""
    reduced = continuous
    full = continuous.updated({'controller.states': ['all']})
    assert passage_poles(reduced, 0.509, 0.55).max_real < 0
    assert passage_poles(reduced, 0.65, 0.55).max_real < 0 < passage_poles(reduced, 0.68, 0.55).max_real
    assert passage_poles(reduced, 0.5, 1.15).max_real < 0 < passage_poles(reduced, 0.5, 1.2).max_real
    assert passage_poles(full, 0.5, 5.6).max_real < 0


def test_the_sampled_loop_with_the_estimator_has_limits_near_the_papers(continuous):
    """The loop that runs (continuous reduced-order gains through the 15 ms hold, the estimator with its
    filter, the 8-mode truth): growth per tick crosses 1 between 5.2 and 5.6 m/s at 0.5 kg (paper 5.6 m/s)
    and between 4 and 5 kg at 0.55 m/s (paper 6.5 kg)."""
    assert sampled_loop(continuous, 0.5, 5.2).growth < 1.0 < sampled_loop(continuous, 0.5, 5.6).growth
    assert sampled_loop(continuous, 4.0, 0.55).growth < 1.0 < sampled_loop(continuous, 5.0, 0.55).growth


def test_continuous_full_state_gain_is_unstable_through_the_hold(continuous):
    """The z entry of the continuous full-state gain (about 10) makes the 15 ms sampled loop diverge."""
    full = continuous.updated({'controller.states': ['all']})
    loop = sampled_loop(full, 0.509, 0.55, with_estimator=False)
    assert loop.growth > 2.0 and not loop.stable
    assert not sampled_loop(full, 0.509, 0.55).stable


@pytest.mark.parametrize('design', ['continuous', 'discrete'])
def test_reduced_order_sampled_loop_is_stable_with_the_estimator(cfg, design):
    loop = sampled_loop(cfg.updated({'controller.design': design}), 0.509, 0.55)
    assert loop.stable and loop.rho.max() < 1.0, (loop.growth, loop.rho.max())


def test_discrete_full_state_design_is_stable_through_the_hold(cfg):
    loop = sampled_loop(cfg.updated({'controller.states': ['all']}), 0.509, 0.55, with_estimator=False)
    assert loop.stable and np.all(loop.rho < 1.0)
