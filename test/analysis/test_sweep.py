"""The sweep: each row is the passage `simulate` gives alone, however the work is shared or split."""

import math

import pytest

from movingmass_ros import params
from movingmass_ros.analysis.sweep import Grid, sweep
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.simulate import Belief, simulate
from movingmass_ros.errors import ConfigError

# Two seeds: their passages share the group's preview plans and its one no-control reference
GRID = Grid(masses_kg=(0.371,), speeds_m_s=(0.55,), controls=('none', 'tv', 'preview'), mass_errors=(0.0, 0.2),
            speed_errors=(-0.05,), sets=(('controller.preview_r_weight', (0.2, 0.4)),), seeds=2, noise_m=1e-6)
ROUNDING = 1e-9
"""A group's preview passages are stepped together (core.preview_stack), whose stacked operations round apart from
a passage's own (test/core/test_preview_stack.py: up to 6e-13 of the peak)."""


@pytest.fixture(scope='module')
def cfg():
    return params.load()


@pytest.fixture(scope='module')
def result(cfg):
    return sweep(cfg, GRID, jobs=1)


def test_every_row_is_the_passage_simulated_alone(cfg, result):
    assert result.meta['passages'] == 2 * 2 * (1 + 2 * 2) == len(result.rows)
    for row in result.rows:
        run_cfg = cfg.updated({'controller.preview_r_weight': row['controller.preview_r_weight']})
        scenario = Scenario.single(run_cfg, row['mass_kg'], row['speed_m_s'])
        belief = Belief(1.0 + row['belief_mass_error'], 1.0 + row['belief_speed_error'])
        alone = simulate(run_cfg, scenario, row['control'], noise_m=1e-6, seed=row['seed'], belief=belief)
        none = simulate(run_cfg, scenario, 'none', noise_m=1e-6, seed=row['seed'])
        metrics, reference = alone.metrics(), none.metrics()
        assert row['peak_m'] == pytest.approx(list(metrics['peak_deflection_truth_on_beam'].values()), rel=ROUNDING)
        assert row['peak_beam_m'] == pytest.approx(metrics['peak_deflection_beam'], rel=ROUNDING)
        assert row['peak_beam_pct'] == pytest.approx(100 * metrics['peak_deflection_beam']
                                                     / reference['peak_deflection_beam'], rel=ROUNDING)
        assert row['peak_voltage_v'] == pytest.approx(metrics['peak_voltage'], rel=ROUNDING) and row['stable']


def test_two_processes_give_the_same_rows(cfg, result):
    assert sweep(cfg, GRID, jobs=2).rows == result.rows


def test_the_totals_add_up(cfg, result):
    ticks = {}
    for r in result.rows:
        ticks[r['mass_kg'], r['speed_m_s']] = Scenario.single(cfg, r['mass_kg'], r['speed_m_s'])
    per_passage = math.ceil(ticks[0.371, 0.55].duration_s / 0.015 - 1e-9) * 0.015
    groups = 2                          # the two --set values: each simulates its no-control passage once
    simulated = result.meta['passages'] - groups * (GRID.seeds - 1)
    print(f'{simulated} of {result.meta["passages"]} passages simulated, {result.simulated_s:.2f} s')
    assert result.simulated_s == pytest.approx(simulated * per_passage)
    assert result.rtf == pytest.approx(result.simulated_s / result.wall_s)


@pytest.mark.parametrize(('change', 'message'), [
    ({'controls': ('fast',)}, "control 'fast'"),
    ({'mass_errors': (-1.5,)}, '--belief-mass-error -1.5'),
    ({'seeds': 0}, '--seeds 0'),
    ({'masses_kg': ()}, '--mass'),
])
def test_a_bad_grid_is_refused_naming_the_value(change, message):
    values = {'masses_kg': (0.3,), 'speeds_m_s': (0.5,), 'controls': ('tv',), **change}
    with pytest.raises(ConfigError, match=message):
        Grid(**values)


def test_a_truth_axis_is_a_column_and_each_row_the_passage_on_that_plant(cfg):
    """--truth-set shaker.force_constant=...: the plant alone changes (the controller designs on the model);
    a row per truth, each the passage `simulate --truth-set` gives."""
    from movingmass_ros.truth import truth_config

    grid = Grid(masses_kg=(0.509,), speeds_m_s=(0.3,), controls=('preview',), noise_m=1e-6,
                truths=(('shaker.force_constant', (2.3, 4.6, 13.8)),))
    result = sweep(cfg, grid, jobs=1)
    assert result.truth_names == ('shaker.force_constant',) and result.meta['passages'] == 3 * 2
    assert [r['truth.shaker.force_constant'] for r in result.rows] == [2.3, 4.6, 13.8]
    scenario = Scenario.single(cfg, 0.509, 0.3)
    for row in result.rows:
        truth = truth_config(cfg, {'shaker.force_constant': row['truth.shaker.force_constant']})
        alone = simulate(cfg, scenario, 'preview', noise_m=1e-6, seed=row['seed'], truth=truth).metrics()
        assert row['peak_beam_m'] == pytest.approx(alone['peak_deflection_beam'], rel=ROUNDING)
    pct = {r['truth.shaker.force_constant']: r['peak_beam_pct'] for r in result.rows}
    # the model's shaker; half as strong (4 V against its limit); three times: three different passages, each
    # far below no control over the beam
    assert len(set(pct.values())) == 3 and max(pct.values()) < 35.0, pct
