"""`movingmass series --sim`: a whole series in one start of the real graph (a process per node,
lockstep), a bag per passage with its step, the controller running each step's control, the report."""

import csv
import os
from pathlib import Path

import numpy as np
import pytest
from cli_runs import movingmass  # test/conftest.py puts test/support on the path

from movingmass_ros.analysis.replay import load_run
from movingmass_ros.analysis.report import SUMMARY_COLUMNS

pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope='module')
def series(module_ros_env, tmp_path_factory):
    """Two loads x none/tv x two repeats, 1 um noise: `movingmass series --sim --json`."""
    import json
    root = tmp_path_factory.mktemp('series')
    cache = os.environ.get('MOVINGMASS_TEST_SCHEDULE_CACHE')
    res = movingmass(module_ros_env, 'series', '--sim', '--mass', '0.261', '0.509', '--speed', '0.55', '--control',
                     'none', 'tv', '--repeats', '2', '--noise', '1e-6', '--seed', '3', '--series-id', 'test_series',
                     '--note', 'ci', '--runs-root', root, *(['--schedule-cache', cache] if cache else []), '--json')
    return json.loads(res.stdout)


def test_one_graph_start_and_a_bag_per_passage(series):
    assert series['graph_starts'] == 1 and series['missed_ticks'] == 0
    assert {'passages', 'wall_s', 'report'} <= set(series)
    got = [(p['mass_kg'], p['speed_m_s'], p['control'], p['repeat']) for p in series['passages']]
    assert got == [(m, 0.55, c, r) for m in (0.261, 0.509) for r in (1, 2) for c in ('none', 'tv')]
    assert len({p['bag'] for p in series['passages']}) == 8
    for i, p in enumerate(series['passages']):
        run = load_run(p['bag'])
        assert run.series == ('test_series', i, run.series[2]) and run.series[2].control == p['control']
        assert run.metadata['series_note'] == 'ci' and run.requested_mode == p['control']
        assert run.label() == (p['mass_kg'], 0.55)
        assert len(run.passages) == 1                 # one passage per bag
        assert p['reproduced']


def test_controller_runs_the_step_control_only_for_its_passage(series):
    """No control up to the announcement of the passage and from preview_settle_s after its exit; the
    step's control from before the load enters the beam to its exit, as the recorded commands say (and
    replay follows). The switch comes with the announcement, which travels beside the ticks (gates,
    light_gate, controller): on a loaded machine it lands 1-3 ticks after its decision, still 3 or more
    ticks before the entry (6 ticks after the decision at 0.55 m/s)."""
    for p in series['passages']:
        run = load_run(p['bag'])
        decided, passage = run.passages[0]
        span = run.commanded           # a bag's edge tick may come without its command (RecordedRun.commanded)
        requested, t = np.array(run.requested)[span], run.t[span]
        assert span.stop - span.start >= len(run.t) - 2
        before = t <= decided
        after = t > passage.exit_s + run.cfg.controller.preview_settle_s + run.cfg.controller.period_s
        assert set(requested[before]) <= {'none'} and set(requested[after]) <= {'none'}
        during = (t >= passage.entry_s - 3 * run.cfg.controller.period_s) & (t < passage.exit_s)
        assert set(requested[during]) == {p['control']}
        if p['control'] == 'none':
            assert np.nanmax(np.abs(run.u_command)) == 0.0


def test_repeats_draw_their_own_noise_and_tv_matches_its_repeat(series):
    peaks = {(p['mass_kg'], p['control'], p['repeat']): p['peak_deflection'] for p in series['passages']}
    for m in (0.261, 0.509):
        for c in ('none', 'tv'):
            a, b = peaks[(m, c, 1)], peaks[(m, c, 2)]
            assert a != b and abs(a - b) < 0.01 * a      # other noise, the same passage within 1 %
    assert peaks[(0.509, 'none', 1)] > 1.8 * peaks[(0.261, 'none', 1)]


def test_report_summary_groups_the_repeats(series):
    rows = list(csv.DictReader(Path(series['report']).with_name('summary.csv').open()))
    assert list(rows[0]) == list(SUMMARY_COLUMNS)
    assert {(r['mass_kg'], r['control'], r['n']) for r in rows} == {
        (m, c, '2') for m in ('0.261', '0.509') for c in ('none', 'tv')}
    for r in rows:
        assert float(r['min_pct']) <= float(r['mean_pct']) <= float(r['max_pct'])
        if r['control'] == 'none':
            assert abs(float(r['mean_pct']) - 100.0) < 1.0


def test_a_run_that_keeps_no_streams_must_be_recorded():
    """Without the observer's copy of the samples and commands, the bags are the run's only record."""
    from movingmass_ros import params
    from movingmass_ros.core.plant import Scenario
    from movingmass_ros.run.graph import run_graph
    cfg = params.load()
    with pytest.raises(ValueError, match='streams=False needs a recorded run'):
        run_graph(cfg, Scenario.single(cfg, 0.371, 0.55), streams=False)
