"""Stability along the passage: the paper's margins on the design model, and the sampled loop."""

import numpy as np
import pytest

from movingmass_ros.core.stability import passage_poles, sampled_loop


@pytest.fixture(scope='module')
def continuous(cfg):
    return cfg.updated({'controller.design': 'continuous'})


def test_paper_margins_on_the_design_model(continuous):
    """Paper 5.2: reduced order [q1, q2, qdot1] stable at 0.509 kg / 0.55 m/s, unstable at 5.6 m/s
    where the full-state controller stays stable; heavy masses destabilise it at 0.55 m/s."""
    reduced = continuous
    full = continuous.updated({'controller.states': ['all']})
    assert passage_poles(reduced, 0.509, 0.55).max_real < 0
    assert passage_poles(reduced, 0.5, 5.6).max_real > 0
    assert passage_poles(full, 0.5, 5.6).max_real < 0
    assert passage_poles(reduced, 6.5, 0.55).max_real > 0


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
