"""`movingmass series` at the rig (no --sim): the command joins a running graph, publishes the plan,
announces each planned mass, waits for each passage and its bag, and writes the report. The rig here is
the simulated graph (a process per node, lockstep) whose controller and recorder wait for a plan before
the plant starts, as the operator waits to be told which ball to roll; the command is a process of its
own in the graph's domain, with the run's key."""

import subprocess
import sys
import threading

import pytest

from movingmass_ros import params
from movingmass_ros.analysis.replay import load_run
from movingmass_ros.run.graph import run_graph
from movingmass_ros.run.launcher import RunKey
from movingmass_ros.run.series import PRE_TRIGGER_S
from movingmass_ros.series import SeriesPlan

pytestmark = pytest.mark.integration


def test_series_at_the_rig_follows_the_running_graph(tmp_path, ros_domain, ros_env):
    cfg = params.load()
    plan = SeriesPlan.grid([0.371], [0.55], ['none', 'tv'], 1, 'rig_test')
    domain = ros_domain
    run_dir = tmp_path / 'run'
    result: dict = {}
    settings = {'controller': {'expect_series': True},
                'recorder': {'expect_series': True, 'pre_trigger_s': PRE_TRIGGER_S}}
    key = RunKey()           # the rig's key: the series process inherits it (never on a disk)

    def graph():
        try:
            result.update(run_graph(cfg, plan.scenario(cfg, PRE_TRIGGER_S, 1.0), record_root=tmp_path / 'bags',
                                    split='passage', run_dir=run_dir, domain=domain, settings=settings,
                                    timeout_s=240, key=key))
        except Exception as err:      # reported by the assertion below
            result['error'] = repr(err)

    thread = threading.Thread(target=graph)
    thread.start()
    try:
        res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'series', '--mass', '0.371', '--speed',
                              '0.55', '--control', 'none', 'tv', '--series-id', 'rig_test', '--clock', 'lockstep',
                              '--runs-root', tmp_path / 'out', '--set', f'security.key_file={key.path}'],
                             env=ros_env, capture_output=True, text=True, timeout=240, check=False,
                             pass_fds=(key.fd,))
    finally:
        thread.join(timeout=300)
        key.close()
    assert 'error' not in result, result.get('error')
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    lines = res.stdout.splitlines()
    assert '[1/2] roll the 0.371 kg ball at 0.55 m/s (none, repeat 1)' in lines
    assert '[2/2] roll the 0.371 kg ball at 0.55 m/s (tv, repeat 1)' in lines
    assert result['missed_ticks'] == 0 and len(result['bags']) == 2
    recorded = [line.split('recorded ')[1] for line in lines if line.startswith('  recorded ')]
    assert recorded == sorted(result['bags'], key=lambda b: load_run(b).series[1])
    for i, bag in enumerate(recorded):
        run = load_run(bag)
        assert run.series[:2] == ('rig_test', i) and run.requested_mode == plan.steps[i].control
    assert 'replay reproduces 2 of 2 passages' in res.stdout
    assert (tmp_path / 'out' / 'rig_test' / 'report' / 'summary.csv').is_file()
