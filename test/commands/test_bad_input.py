"""Bad input on the command line: one line on stderr that names the file and the reason, exit 2, no
traceback, nothing written, and before any long work (the commands run in this process through cli.main)."""

import time

import pytest

from movingmass_ros.cli import main

ONE_LOAD = ('--mass', '0.4', '--speed', '0.3')


@pytest.fixture
def binary(tmp_path):
    """A PNG's first bytes: what a careless operator gives as a parameter file."""
    path = tmp_path / 'figure.png'
    path.write_bytes(b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe')
    return path


def _fails(capsys, tmp_path, *argv, within_s=5.0):
    before = sorted(tmp_path.rglob('*'))
    started = time.monotonic()
    code = main(list(map(str, argv)))
    took = time.monotonic() - started
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, f'exit {code}, expected 2: {err}'
    assert len(lines) == 1, f'{len(lines)} lines on stderr, expected 1:\n{err}'
    assert 'Traceback' not in err
    assert sorted(tmp_path.rglob('*')) == before, 'a file was written'
    assert took < within_s, f'refused after {took:.1f} s: the check must come before the work'
    return lines[0]


@pytest.mark.parametrize('argv', [('simulate', *ONE_LOAD, '--params'), ('params', '--check'),
                                  ('sim-run', *ONE_LOAD, '--params')], ids=['simulate', 'params', 'sim-run'])
def test_a_binary_parameter_file_is_named_as_not_text(capsys, tmp_path, binary, argv):
    line = _fails(capsys, tmp_path, *argv, binary)
    assert f'{binary}: not a text file' in line and 'parameter file' in line, line


@pytest.mark.parametrize('argv', [('simulate', *ONE_LOAD, '--plot'), ('gains', '--mass', '0.4', '--speed', '0.3',
                                                                      '--plot'),
                                  ('stability', '--mass', '0.4', '--speed', '0.3', '--plot')],
                         ids=['simulate', 'gains', 'stability'])
def test_an_unsupported_figure_extension_is_refused_before_the_run(capsys, tmp_path, argv):
    target = tmp_path / 'x.txt'
    line = _fails(capsys, tmp_path, *argv, target, within_s=2.0)
    assert f'--plot {target}: unsupported figure format .txt' in line and '.png' in line, line
    assert not target.exists()


def test_a_scenario_that_is_not_yaml_gives_one_line_with_its_line_number(capsys, tmp_path):
    bad = tmp_path / 'scenario.yaml'
    bad.write_text('loads: [ {mass_kg: 0.4\n  - x: : y\n')
    line = _fails(capsys, tmp_path, 'simulate', '--scenario', bad)
    assert line.startswith(f'movingmass simulate: {bad}: line 2 not valid YAML (scenario): '), line


def test_a_binary_scenario_is_named_as_not_text(capsys, tmp_path, binary):
    line = _fails(capsys, tmp_path, 'simulate', '--scenario', binary)
    assert f'{binary}: not a text file' in line and 'scenario' in line, line


@pytest.mark.parametrize('argv', [('replay',), ('report',), ('bag', 'info'), ('bag', 'recover'),
                                  ('export', '--format', 'csv', '--out', 'OUT')],
                         ids=['replay', 'report', 'bag-info', 'bag-recover', 'export'])
def test_a_bag_path_that_does_not_exist_is_said_to_not_exist(capsys, tmp_path, argv):
    missing = tmp_path / 'no_such_bag'
    argv = [str(tmp_path / 'out') if a == 'OUT' else a for a in argv]
    line = _fails(capsys, tmp_path, *argv[:2], missing, *argv[2:]) if argv[0] == 'bag' else \
        _fails(capsys, tmp_path, argv[0], missing, *argv[1:])
    assert line.endswith(f'{missing}: does not exist'), line
    assert 'recover' not in line.split(':', 1)[1], line


def test_an_excitation_the_ticks_cannot_play_is_refused_naming_the_band(capsys, tmp_path):
    err = _fails(capsys, tmp_path, 'simulate', '--control', 'excite', '--set', 'controller.excitation_band_hz=[5,50]')
    assert 'controller.excitation_band_hz [5.0, 50.0]' in err and '33.3' in err, err


def test_commission_refuses_an_out_that_is_a_file_and_a_negative_noise_before_any_run(capsys, tmp_path):
    existing = tmp_path / 'report.md'
    existing.write_text('kept')
    line = _fails(capsys, tmp_path, 'commission', '--sim', '--out', existing)
    assert f'--out {existing}: exists and is not a directory' in line, line
    line = _fails(capsys, tmp_path, 'commission', '--sim', '--out', tmp_path / 'day1', '--noise=-1e-6')
    assert '--noise -1e-06' in line, line


def test_commission_at_the_rig_refuses_what_only_the_simulated_rig_has(capsys, tmp_path):
    for option in (('--speed', '0.3'), ('--truth-set', 'shaker.force_constant=13.8')):
        line = _fails(capsys, tmp_path, 'commission', '--out', tmp_path / 'day1', *option)
        assert f'{option[0]}: only with --sim' in line, line
    assert not (tmp_path / 'day1').exists()


def test_announce_refuses_a_speed_the_gates_reject_and_an_entry_too_soon_before_joining_a_graph(capsys, tmp_path):
    line = _fails(capsys, tmp_path, 'announce', '--mass', '0.371', '--speed', '3')
    assert '--speed 3: the light gates would reject it: speed 3 m/s outside 0.15-1.5 m/s' in line, line
    line = _fails(capsys, tmp_path, 'announce', '--mass', '0.371', '--speed', '0.5', '--entry-in', '0.01')
    assert '--entry-in 0.01: at 0.5 m/s the load passes the second gate 0.100 s before it enters' in line, line


def test_live_is_refused_at_the_rig_and_a_port_out_of_range_before_any_graph(capsys, tmp_path):
    line = _fails(capsys, tmp_path, 'series', *ONE_LOAD, '--control', 'tv', '--live')
    assert '--live: --sim only; at the rig the live view runs with the graph' in line, line
    with pytest.raises(SystemExit) as exited:      # argparse's own refusal: usage, then the reason
        main(['sim-run', *ONE_LOAD, '--live', '70000'])
    err = capsys.readouterr().err
    assert exited.value.code == 2 and 'argument --live: 70000 is not a port (0..65535; 0: a free one)' in err, err


def test_series_announce_is_refused_in_simulation_and_below_the_gate_to_beam_time(capsys, tmp_path):
    line = _fails(capsys, tmp_path, 'series', '--sim', *ONE_LOAD, '--control', 'tv', '--announce')
    assert '--announce: the rig only; the simulated rig announces its passages by its light gates' in line, line
    line = _fails(capsys, tmp_path, 'series', '--mass', '0.4', '--speed', '0.2', '--control', 'tv', '--announce', '0.1')
    assert '--announce 0.1: at 0.2 m/s the load passes the second gate 0.250 s before it enters' in line, line
