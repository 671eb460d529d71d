"""core/preview_limit.py: the preview plan's feedforward inside the voltage limit, against the LQ it replaces
and against an independent evaluation of the cost."""

import numpy as np
import pytest

from movingmass_ros.core.beam import Load
from movingmass_ros.core.preview import PreviewDesign, _augment
from movingmass_ros.core.preview_limit import constrained_voltages, nominal, within_limit


@pytest.fixture(scope='module')
def problem(cfg):
    """The maps and weights of a heavy, slow load's plan (0.509 kg at 0.3 m/s), and its LQ gains."""
    design = PreviewDesign(cfg)
    loads = (Load(0.509, 0.3, 0.3),)
    maps = design.maps(loads, design.horizon(loads, 0.0))
    A, B = _augment(maps)
    Q, s = design._weights(design.dim)
    return design.riccati(maps), A, B, Q, s, design.r + design.r_rate, design._terminal()


def _cost(U, A, B, Q, s, R, F):
    """The LQ cost of the voltages U from rest, by simulating them (not by the QP's matrices)."""
    xi = np.zeros(A.shape[1])
    xi[-1] = 1.0
    total = 0.0
    for j, u in enumerate(U):
        total += xi @ Q @ xi + 2 * u * (xi @ s) + R * u * u
        xi = A[j] @ xi + B[j] * u
    return total + xi @ F @ xi


def test_with_a_bound_it_does_not_reach_the_qp_gives_the_lq_plans_own_voltages(problem):
    gains, A, B, Q, s, R, F = problem
    _xi, u_lq = nominal(gains, A, B)
    U, _ = constrained_voltages(A, B, Q, s, R, F, 100.0)
    err = np.max(np.abs(U - u_lq)) / np.max(np.abs(u_lq))
    assert err < 1e-6, f'QP against the Riccati plan: {err:.1e} of the peak voltage (bound 1e-6)'
    assert within_limit(gains, A, B, Q, s, R, F, 100.0).gains is gains     # inside the bound: left as it is


def test_a_binding_bound_keeps_every_voltage_and_costs_less_than_clipping_the_lq_plan(problem):
    gains, A, B, Q, s, R, F = problem
    _xi, u_lq = nominal(gains, A, B)
    bound = 0.7 * np.max(np.abs(u_lq))
    limited = within_limit(gains, A, B, Q, s, R, F, bound)
    assert limited.constrained and np.max(np.abs(limited.voltage)) <= bound + 1e-9
    qp, clipped = _cost(limited.voltage, A, B, Q, s, R, F), _cost(np.clip(u_lq, -bound, bound), A, B, Q, s, R, F)
    assert qp <= clipped, f'QP cost {qp:.4g} against the clipped LQ voltages {clipped:.4g}'
    # the plan's gains, run from rest on the model, play the QP's voltages (the feedforward column is right)
    _xi, played = nominal(limited.gains, A, B)
    assert np.max(np.abs(played - limited.voltage)) < 1e-9 * bound
    assert np.array_equal(limited.gains[:, :-1], gains[:, :-1])        # the feedback is the LQ's


def test_the_design_plans_inside_a_lower_limit_and_not_at_the_nominal_one(cfg):
    loads = [Load(0.509, 0.3, 0.3)]
    assert not PreviewDesign(cfg).plan(loads, 0.0).constrained                 # needs 2.5 V of 4
    low = PreviewDesign(cfg.updated({'shaker.voltage_limit_v': 2.0}))
    plan = low.plan(loads, 0.0)
    _xi, u = nominal(plan.gains, *_augment(plan.maps))
    assert plan.constrained and np.max(np.abs(u)) <= 2.0 + 1e-9, np.max(np.abs(u))
