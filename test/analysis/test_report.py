"""`movingmass report` over recorded runs: the table's numbers, the replay verdicts, the figures."""

import json
from pathlib import Path

import matplotlib.image
import pytest
from cli_runs import movingmass  # test/conftest.py puts test/support on the path

from movingmass_ros.analysis.tables import PAPER


@pytest.fixture(scope='module')
def report(recorded_runs, tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    bags = [recorded_runs[c]['bag'] for c in ('none', 'ti', 'tv', 'preview')]
    res = movingmass(None, 'report', *bags, '--out', out, '--json', '--quiet')
    return out, json.loads(res.stdout)


def test_the_table_is_computed_from_the_recorded_samples(report, recorded_runs):
    _, result = report
    (row,) = result['rows']
    assert (row['mass_kg'], row['speed_m_s']) == (0.509, 0.55)
    peak = {c: recorded_runs[c]['peak_deflection']['0.25'] for c in ('none', 'ti', 'tv', 'preview')}
    assert row['peak_m'] == pytest.approx(peak, rel=1e-12)
    assert row['relative_percent'] == pytest.approx({c: 100 * peak[c] / peak['none'] for c in peak})
    assert (row['paper_percent']['ti'], row['paper_percent']['tv']) == PAPER[0.55][0.509]


def test_every_run_is_replayed_and_reproduced(report):
    _, result = report
    assert sorted(r['mode'] for r in result['runs']) == ['none', 'preview', 'ti', 'tv']
    assert all(r['reproduced'] and r['missed_ticks'] == 0 for r in result['runs'])


def test_the_figures_exist_are_images_and_the_markdown_shows_them(report):
    out, result = report
    names = sorted(p.rsplit('/', 1)[-1] for p in result['figures'])
    assert names == ['deflection_0.509kg_0.550mps.png', 'gains_0.550mps.png', 'poles_0.509kg_0.550mps.png',
                     'voltage_0.509kg_0.550mps.png']
    markdown = (out / 'report.md').read_text()
    for name in names:
        image = matplotlib.image.imread(out / name)
        assert image.shape[1] >= 800 and image.shape[0] >= 400, name
        assert image[..., :3].std() > 0.05, name            # not blank
        assert f']({name})' in markdown
    assert '| 0.55 | 0.509 |' in markdown and 'reproduced' in markdown


def test_a_runs_directory_is_read_as_its_bags(recorded_runs, tmp_path):
    root = Path(recorded_runs['tv']['bag']).parent
    res = movingmass(None, 'report', root, '--out', tmp_path / 'r', '--json', '--quiet')
    assert len(json.loads(res.stdout)['runs']) == 4


def test_a_path_that_is_not_a_bag_is_named(tmp_path):
    res = movingmass(None, 'report', tmp_path, '--out', tmp_path / 'r', check=False)
    assert res.returncode == 2
    assert res.stderr.strip() == f'movingmass report: {tmp_path}: not a bag (no run_0.mcap) and no bags in it'
