"""Preview laws stepped as a stack: each passage is the passage stepped alone, to rounding, whatever happens in
the others (a guard that opens one loop, a sensor lost in one sample, a sample missed)."""

import math

import numpy as np
import pytest

from movingmass_ros.core.divergence import OPENED
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import PreviewLaw
from movingmass_ros.core.preview_stack import PreviewStack
from movingmass_ros.core.simulate import Belief, passages_of, simulate, simulate_previews
from movingmass_ros.truth import truth_config

ROUNDING = 1e-9
"""Of the peak deflection (and in V): the stacked operations round apart from a single law's, 5e-15 of the peak
measured on a stable loop, up to 6e-13 on one that runs away until its guard opens it."""


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


def test_each_stacked_passage_is_the_passage_simulated_alone(cfg, design):
    """A shaker 4x the model: the deflection guard opens the loops of two beliefs of five, the others run to the
    end; every passage of the stack has the deflection, voltages, modes and reasons of `simulate` alone."""
    truth = truth_config(cfg, {'shaker.force_constant': 4.0 * cfg.shaker.force_constant})
    scenario = Scenario.single(cfg, 0.371, 0.45)
    plant = SampledPlant(truth, scenario)
    runs = [(Belief(m, v), seed) for m, v in ((1.0, 1.0), (0.8, 1.0), (1.2, 0.95), (0.8, 1.05), (1.2, 1.05))
            for seed in (3, 4)]
    stacked = simulate_previews(cfg, scenario, runs, plant=plant, preview=design, noise_m=1e-6)
    opened = []
    for (belief, seed), got in zip(runs, stacked, strict=True):
        alone = simulate(cfg, scenario, 'preview', plant=plant, preview=design, noise_m=1e-6, seed=seed, belief=belief)
        peak = np.abs(alone.w_fine).max()
        dw = np.abs(got.w_fine - alone.w_fine).max() / peak
        du = max(np.abs(got.u - alone.u).max(), np.abs(got.u_unsat - alone.u_unsat).max())
        print(f'{belief}, seed {seed}: deflection {dw:.1e} of the peak apart, voltage {du:.1e} V (bound {ROUNDING})')
        assert dw <= ROUNDING and du <= ROUNDING
        assert got.reasons == alone.reasons and np.array_equal(got.mode, alone.mode)
        assert np.abs(got.q_hat - alone.q_hat).max() <= ROUNDING * np.abs(alone.q_hat).max()
        assert got.peak_beam == pytest.approx(alone.peak_beam, rel=ROUNDING)
        assert got.metrics()['ticks'] == alone.metrics()['ticks']
        opened.append(any(r.endswith(OPENED) for r in got.reasons))
    assert 0 < sum(opened) < len(opened), opened     # the stack's laws took different paths


def test_a_stack_steps_a_lost_sensor_and_a_missed_sample_as_each_law_alone(cfg, design):
    """Three laws fed one passage's samples, one of them with a sensor lost at tick 50, and every law missing the
    sample of tick 80: the stack falls back to each filter's own step there, and its voltages are still those
    of the three laws stepped one by one."""
    scenario = Scenario.single(cfg, 0.371, 0.3)
    reference = simulate(cfg, scenario, 'preview', preview=design, noise_m=1e-6)
    beliefs = (Belief(), Belief(1.2, 0.95), Belief(0.8, 1.05))
    announced = [passages_of(cfg, scenario.loads, b) for b in beliefs]
    alone = [PreviewLaw(cfg, design) for _ in beliefs]
    stack = PreviewStack([PreviewLaw(cfg, design) for _ in beliefs])
    valid = np.ones(3, dtype=bool)
    worst = 0.0
    for k, t in enumerate(reference.t):
        if k == 80:
            continue
        w = np.repeat(reference.w[k][None], len(beliefs), axis=0)
        if k == 50:
            w[1, 2] = math.nan
        known = [[(tg, p) for tg, p in a if tg <= t] for a in announced]
        tick = stack.step(float(t), w, valid, known)
        for i, law in enumerate(alone):
            cmd = law.step(float(t), w[i], valid, known[i])
            worst = max(worst, abs(cmd.voltage - tick.voltage[i]),
                        abs(cmd.voltage_unsaturated - tick.voltage_unsaturated[i]))
            assert cmd.mode == tick.mode[i] and cmd.reason == tick.reason[i], (k, i)
            assert cmd.state_ok == tick.state_ok[i]
    print(f'voltages {worst:.1e} V apart over {reference.t.size - 1} ticks (bound {ROUNDING} V)')
    assert worst <= ROUNDING
