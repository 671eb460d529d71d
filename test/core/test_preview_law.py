"""core/preview_law.py: ticks without a plan, and ticks without a sample."""

import numpy as np
import pytest

from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import PreviewLaw
from movingmass_ros.core.simulate import passages_of, simulate


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


def test_a_passage_preview_cannot_plan_for_runs_the_empty_beam_law_without_failing(cfg, design):
    """A passage of unknown mass (found with the model check: a tick without a plan for an announced passage
    raised in the law, which the node turned into 0 V for the tick)."""
    scenario = Scenario.single(cfg, 0.371, 0.45)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    law = PreviewLaw(cfg, design)
    announced = [(t, p.__class__(p.passage_id, p.entry_s, p.speed_m_s, float('nan'), p.length_m))
                 for t, p in passages_of(cfg, scenario.loads)]
    cmds = [law.step(float(t), run.w[k], [True] * 3, announced) for k, t in enumerate(run.t)]
    assert any('mass unknown' in c.reason for c in cmds) and all(c.mode == 'preview' for c in cmds)


def test_a_short_gap_in_the_samples_holds_the_last_voltage_and_a_long_one_commands_zero(cfg, design):
    """controller.preview_coast_s (0.1 s): a stalled host mid-passage must not step the feedforward to 0 V."""
    scenario = Scenario.single(cfg, 0.509, 0.3)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    law = PreviewLaw(cfg.updated({'controller.preview_guard_deflection': 1e9}), design)   # samples of an open loop
    announced = passages_of(cfg, scenario.loads)
    mid = int(np.searchsorted(run.t, scenario.loads[0].entry_s + 0.5 * 0.6 / 0.3))
    for k in range(mid):
        cmd = law.step(float(run.t[k]), run.w[k], [True] * 3, announced)
    assert abs(cmd.voltage) > 1.0, cmd.voltage                          # the feedforward carries the load
    held, dropped = law.stale(0.07), law.stale(cfg.controller.preview_coast_s + 0.015)
    assert held.voltage == cmd.voltage and held.stale and 'held' in held.reason
    assert dropped.voltage == 0.0 and dropped.mode == 'none' and dropped.stale, dropped
    after = law.step(float(run.t[mid]), run.w[mid], [True] * 3, announced)   # the next sample continues the law
    assert abs(after.voltage - cmd.voltage) < 0.2, (after.voltage, cmd.voltage)
