"""The `movingmass` command line: real processes, real output."""

import json
import subprocess
import sys

import pytest

from movingmass_ros.analysis.tables import PAPER

pytestmark = pytest.mark.slow

PARAM_KEYS = {'L', 'rhoA', 'EI', 'zeta', 'n_modes', 'x_sensors', 'x_a', 'k_a', 'c_a', 'alpha', 'beta', 'gamma',
              'Q', 'R', 'F', 'dt', 'u_max', 't_after'}


def _cli(*args, check=True):
    res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', *args], capture_output=True, text=True,
                         check=False, timeout=600)
    if check:
        assert res.returncode == 0, res.stderr
    return res


def test_help_lists_every_subcommand_and_each_has_help(capsys):
    """`movingmass --help` and `movingmass sim-run --help` as processes; every subcommand's help through
    cli.main in this process (the same parser, without an interpreter start per subcommand)."""
    from movingmass_ros.cli import build_parser, main

    (sub,) = [a for a in build_parser()._actions if a.dest == 'command']
    out = _cli('--help').stdout
    assert set(sub.choices) == {'simulate', 'table', 'gains', 'stability', 'sim-run', 'replay', 'report', 'play',
                                'bag', 'faults', 'params', 'sweep', 'export', 'series', 'identify', 'announce',
                                'check-sensors', 'commission', 'layout'}
    assert _cli('sim-run', '--help').stdout.startswith('usage: movingmass sim-run')
    for cmd in sub.choices:
        assert cmd in out
        with pytest.raises(SystemExit) as done:
            main([cmd, '--help'])
        text = capsys.readouterr().out
        assert done.value.code == 0 and text.startswith(f'usage: movingmass {cmd}') and len(text.splitlines()) > 5, cmd
        if cmd in ('simulate', 'table', 'gains', 'stability', 'sim-run'):
            assert '--params' in text, cmd


def test_simulate_json_has_the_documented_keys_and_is_deterministic():
    args = ('simulate', '--mass', '0.509', '--speed', '0.55', '--control', 'tv', '--states', 'q1,q2,q1dot',
            '--design', 'discrete', '--noise', '1e-6', '--seed', '3', '--json')
    first, second = json.loads(_cli(*args).stdout), json.loads(_cli(*args).stdout)
    assert first == second
    assert first['t_f'] == pytest.approx(0.6 / 0.55)
    assert set(first['peak_deflection']) == {'0.15', '0.25', '0.35'}
    assert set(first['peak_deflection_on_beam']) == {'0.15', '0.25', '0.35'}
    assert 0 < first['peak_deflection']['0.25'] < 5e-3
    assert first['peak_voltage'] >= 0 and first['control_energy'] >= 0
    assert set(first['params']) >= PARAM_KEYS
    assert first['controller']['design'] == 'discrete'
    assert first['controller']['states'] == ['q1', 'q2', 'q1dot']
    assert len(first['params']['Q']) == 7 and first['params']['dt'] == 0.015


def test_simulate_reports_the_truth_it_ran_on_and_sweep_writes_a_column_per_truth(tmp_path):
    base = ('simulate', '--mass', '0.509', '--speed', '0.3', '--control', 'none', '--json')
    assert json.loads(_cli(*base).stdout)['truth'] == {}
    truth = json.loads(_cli(*base, '--truth-set', 'shaker.force_constant=2.3').stdout)['truth']
    assert truth == {'shaker.force_constant': 2.3}
    res = _cli('sweep', '--mass', '0.509', '--speed', '0.3', '--control', 'preview', '--truth-set',
               'shaker.force_constant=2.3,4.6,13.8', '--out', tmp_path, '--no-figures', '--jobs', '1')
    with (tmp_path / 'sweep.csv').open() as f:
        header, *rows = [line.split(',') for line in f.read().splitlines()]
    column = header.index('truth.shaker.force_constant')
    assert [float(r[column]) for r in rows] == [2.3, 4.6, 13.8], res.stdout


def test_bad_arguments_give_one_line_and_exit_2(tmp_path):
    res = _cli('simulate', '--mass', '0.5', check=False)
    assert res.returncode == 2 and res.stderr.strip().splitlines() == ['movingmass simulate: --mass and --speed are '
                                                                      'required (or --scenario)']
    res = _cli('simulate', '--mass', '0.5', '--speed', '0.3', '--set', 'beam.length_m=-1', check=False)
    assert res.returncode == 2 and 'beam.length_m = -1.0: expected > 0.0 m' in res.stderr
    assert 'Traceback' not in res.stderr


def test_table_shows_the_papers_numbers_beside_the_model_and_one_gain_against_the_schedule():
    out = json.loads(_cli('table', '--json', '--quiet', '--gain-mass', '0.371').stdout)
    assert len(out['rows']) == 6 and out['gain_mass_kg'] == 0.371
    for row in out['rows']:
        ti, tv = PAPER[row['speed_m_s']][row['mass_kg']]
        assert row['paper_percent'] == {'none': 100.0, 'ti': ti, 'tv': tv}
        assert row['relative_percent']['none'] == 100.0
        rel = row['relative_percent']
        if row['mass_kg'] == 0.371:            # its own gain: the scheduled run itself
            assert rel['tv_fixed'] == rel['tv']
        else:
            assert rel['tv_fixed'] != rel['tv']
    text = _cli('table', '--quiet').stdout
    assert '| 0.55 | 0.509 |' in text and '92.0' in text and '82.1' in text and 'gain of' not in text


def test_gains_and_stability_plots(tmp_path):
    _cli('gains', '--mass', '0.261', '0.509', '--speed', '0.3', '--plot', str(tmp_path / 'k.png'))
    assert (tmp_path / 'k.png').stat().st_size > 10_000
    out = json.loads(_cli('stability', '--mass', '0.509', '--speed', '0.55', '--design', 'continuous', '--json',
                          '--plot', str(tmp_path / 'p.png')).stdout)
    assert out['max_real_1_s'] < 0 and out['sampled']['stable']
    assert (tmp_path / 'p.png').stat().st_size > 10_000 and (tmp_path / 'p-sampled.png').is_file()
    grid = json.loads(_cli('stability', '--map', '--masses', '0.5', '6.5', '--speeds', '0.55', '5.6',
                           '--no-sampled', '--design', 'continuous', '--json').stdout)
    assert grid['max_real_1_s'][0][0] < 0 < grid['max_real_1_s'][0][1]


def test_sweep_writes_a_row_per_passage_its_totals_and_figures(tmp_path):
    out = tmp_path / 'sweep'
    res = _cli('sweep', '--mass', '0.261', '--speed', '0.55', '--control', 'none', 'preview', '--belief-mass-error',
               '-0.2', '0.2', '--seeds', '2', '--noise', '1e-6', '--jobs', '2', '--out', str(out))
    assert 'passages' in res.stdout and 'rtf' in res.stdout
    header, *rows = (out / 'sweep.csv').read_text().splitlines()
    assert header.split(',')[:8] == ['mass_kg', 'speed_m_s', 'control', 'belief_mass_error', 'belief_speed_error',
                                     'seed', 'noise_m', 'peak_0.15_m']
    assert 'peak_beam_pct' in header and 'stable' in header and len(rows) == 2 * (1 + 2)
    summary = json.loads((out / 'sweep.json').read_text())
    assert summary['passages'] == 6 and summary['rtf'] == pytest.approx(summary['simulated_s'] / summary['wall_s'])
    assert all((out / f).stat().st_size > 10_000 for f in ('reduction_vs_voltage.png', 'robustness.png'))
    bad = _cli('sweep', '--mass', '0.3', '--speed', '0.5', '--control', 'tv', '--set', 'controller.nope=1,2',
               '--out', str(tmp_path / 'bad'), check=False)
    assert bad.returncode == 2 and 'controller.nope' in bad.stderr and 'Traceback' not in bad.stderr


def test_simulate_excite_plays_the_test_signal_on_the_empty_beam():
    out = json.loads(_cli('simulate', '--control', 'excite', '--set', 'controller.excitation_duration_s=3',
                          '--set', 'controller.excitation_amplitude_v=0.8', '--json').stdout)
    assert out['control'] == 'excite' and out['scenario']['loads'] == [] and out['fallbacks'] == ['excitation done']
    assert 0.7 < out['peak_voltage'] <= 0.8 and out['ticks'] == 234, out['peak_voltage']   # ceil(3.5 s / 15 ms)
