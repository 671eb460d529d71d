"""`movingmass export`: recorded runs as CSV and MATLAB tables, read back with csv and scipy.io."""

import csv
import json

import numpy as np
import pytest
import scipy.io
from cli_runs import movingmass  # test/conftest.py puts test/support on the path

from movingmass_ros.io.bag import bag_topics, read_bag


@pytest.fixture(scope='module')
def bags(recorded_runs):
    return [recorded_runs[c]['bag'] for c in ('none', 'preview')]


def _recorded_deflections(bag):
    return np.array([list(m.msg.deflection) for m in read_bag(bag, ['/beam/deflection'])])


def test_csv_has_a_table_per_topic_with_every_message_and_the_metrics_per_bag(bags, recorded_runs, tmp_path):
    out = json.loads(movingmass(None, 'export', *bags, '--out', tmp_path, '--json').stdout)
    for bag in bags:
        name = bag.rstrip('/').rsplit('/', 1)[-1]
        topics = bag_topics(bag)
        files = {p.rsplit('/', 1)[-1] for p in out['files'][bag]}
        assert files == {t.strip('/').replace('/', '_') + '.csv' for t, (_, _, n) in topics.items() if n}
        for topic, (_, _, count) in topics.items():
            if not count:
                continue
            with (tmp_path / name / (topic.strip('/').replace('/', '_') + '.csv')).open() as f:
                rows = list(csv.DictReader(f))
            assert len(rows) == count, topic
            t = np.array([float(r['t']) for r in rows])
            assert t[0] >= 0.0 and np.all(np.diff(t) >= 0.0), topic
        with (tmp_path / name / 'beam_deflection.csv').open() as f:
            rows = list(csv.DictReader(f))
        got = np.array([[float(r[f'deflection[{i}]']) for i in range(3)] for r in rows])
        np.testing.assert_array_equal(got, _recorded_deflections(bag))
    with (tmp_path / 'metrics.csv').open() as f:
        metrics = list(csv.DictReader(f))
    assert [m['mode'] for m in metrics] == ['none', 'preview']
    assert float(metrics[1]['peak_deflection.0.25']) == pytest.approx(
        recorded_runs['preview']['peak_deflection']['0.25'], rel=1e-12)


def test_mat_opens_with_scipy_io_loadmat_with_a_struct_per_topic_and_the_metrics(bags, recorded_runs, tmp_path):
    movingmass(None, 'export', bags[1], '--format', 'mat', '--out', tmp_path)
    name = bags[1].rstrip('/').rsplit('/', 1)[-1]
    data = scipy.io.loadmat(tmp_path / f'{name}.mat', simplify_cells=True)
    deflection = data['beam_deflection']
    got = np.column_stack([deflection[f'deflection_{i}'] for i in range(3)])
    np.testing.assert_array_equal(got, _recorded_deflections(bags[1]))
    command = data['shaker_command']
    assert len(command['voltage']) == bag_topics(bags[1])['/shaker/command'][2]
    assert {'reason', 'tick', 'gain_0', 't'} <= set(command) and 'MODE_PREVIEW' not in command
    assert isinstance(command['reason'][0], str)
    assert data['metrics']['mode'] == 'preview'
    assert data['metrics']['peak_deflection_0_25'] == pytest.approx(
        recorded_runs['preview']['peak_deflection']['0.25'], rel=1e-12)


def test_a_directory_that_is_not_a_bag_is_one_clear_error(tmp_path):
    res = movingmass(None, 'export', str(tmp_path), '--out', tmp_path / 'out', check=False)
    assert res.returncode == 2 and str(tmp_path) in res.stderr and 'Traceback' not in res.stderr
