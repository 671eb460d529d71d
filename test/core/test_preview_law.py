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


def test_a_short_gap_in_the_samples_holds_the_last_voltage_and_a_long_one_ramps_to_zero(cfg, design):
    """controller.preview_coast_s (0.1 s): a stalled host mid-passage must not step the feedforward to 0 V;
    after it the voltage ramps to 0 V over controller.preview_release_s (1 s)."""
    scenario = Scenario.single(cfg, 0.509, 0.3)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    law = PreviewLaw(cfg.updated({'controller.preview_guard_deflection': 1e9}), design)   # samples of an open loop
    announced = passages_of(cfg, scenario.loads)
    mid = int(np.searchsorted(run.t, scenario.loads[0].entry_s + 0.5 * 0.6 / 0.3))
    for k in range(mid):
        cmd = law.step(float(run.t[k]), run.w[k], [True] * 3, announced)
    assert abs(cmd.voltage) > 1.0, cmd.voltage                          # the feedforward carries the load
    coast, release = cfg.controller.preview_coast_s, cfg.controller.preview_release_s
    held, ramping = law.stale(0.07), law.stale(coast + 0.25 * release)
    dropped = law.stale(coast + release + 0.015)
    assert held.voltage == cmd.voltage and held.stale and 'held' in held.reason
    assert ramping.voltage == pytest.approx(0.75 * cmd.voltage) and 'ramping' in ramping.reason, ramping
    assert dropped.voltage == 0.0 and dropped.mode == 'none' and dropped.stale, dropped
    after = law.step(float(run.t[mid]), run.w[mid], [True] * 3, announced)   # the next sample continues the law
    assert abs(after.voltage - cmd.voltage) < 0.2, (after.voltage, cmd.voltage)


def _passage_with_a_gap(cfg, design, mass, speed, start, ticks):
    """Peaks at the sensors (m, at the ticks) of a preview passage whose samples stop for ``ticks`` ticks from
    ``start`` (a fraction of the passage): each missed tick gets the law's stale command, as the node sends
    it, and the plant integrates it."""
    from movingmass_ros.core.plant import SampledPlant

    T = cfg.controller.period_s
    scenario = Scenario.single(cfg, mass, speed)
    plant = SampledPlant(cfg, scenario)
    k0 = int((scenario.loads[0].entry_s + start * cfg.beam.length_m / speed) / T)
    law, announced = PreviewLaw(cfg, design), passages_of(cfg, scenario.loads)
    x, u_prev, peak = np.zeros(plant.model.n_states), 0.0, np.zeros(3)
    for k in range(plant.n_ticks):
        w = plant.C_sensors @ x
        peak = np.maximum(peak, np.abs(w))
        t = float(plant.t[k])
        cmd = law.stale((k - k0 + 1) * T) if k0 <= k < k0 + ticks else law.step(t, w, [True] * 3, announced)
        x, u_prev = plant.step(k, x, cmd.voltage, u_prev), cmd.voltage
    none = simulate(cfg, scenario, 'none').w_true
    return peak, np.max(np.abs(none), axis=0)


@pytest.mark.parametrize('mass, speed', [(0.509, 0.3), (0.261, 0.6)])
def test_samples_that_stop_mid_passage_never_leave_the_beam_worse_than_no_control(cfg, design, mass, speed):
    """Samples gone for 0.15 s (past the coast), 0.6 s (mid-ramp) or for good (1.2 s) from 0.2 or 0.5 of
    the passage: at every sensor below no control's peak (a step to 0 V after the coast: 140-150 %). When
    they come back the filter predicts through the ticks it missed with the voltages commanded then."""
    worst = []
    for start in (0.2, 0.5):
        for ticks in (10, 40, 80):
            peak, none = _passage_with_a_gap(cfg, design, mass, speed, start, ticks)
            worst.append((float(np.max(peak / none)), start, ticks))
    assert max(worst)[0] < 1.0, f'{mass} kg at {speed} m/s: worst {max(worst)[0]:.1%} of no control ' \
                                f'(gap from {max(worst)[1]} of the passage, {max(worst)[2]} ticks); at most 100 %'
