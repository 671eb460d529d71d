"""movingmass commission --sim: the first day on simulated rigs whose shaker the model gets wrong, each step a
run of the real graph (lockstep)."""

import json
import subprocess
import sys

import pytest
import yaml

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _commission(env, tmp_path, *extra):
    res = subprocess.run([sys.executable, '-m', 'movingmass_ros.cli', 'commission', '--sim', '--out',
                          str(tmp_path / 'day1'), '--json', *map(str, extra)], env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.stdout, res.stderr[-3000:]
    return res.returncode, json.loads(res.stdout)


def test_a_rig_whose_shaker_is_three_times_the_models_is_identified_and_controlled(ros_env, tmp_path):
    """The issue's case: gamma x3 (13.8 N/A), the default load 0.371 kg at 0.3 m/s, 1 um noise. Identified:
    the static gain within 5 %, the first pole within 0.5 %, the next two within 2 %; preview designed on
    the identified overlay: 0.25 m <= 10 %, every sensor <= 25 %, the beam <= 35 % of no control, |u| <= 3.2 V."""
    code, out = _commission(ros_env, tmp_path, '--truth-set', 'shaker.force_constant=13.8')
    assert code == 0 and not out['refused'], out['refused']
    found, truth = out['identified'], out['truth']
    gain_error = found['static_gain_n_per_v'] / truth['static_gain_n_per_v'] - 1
    f_error = [a / b - 1 for a, b in zip(found['frequencies_hz'], truth['frequencies_hz'], strict=True)]
    assert abs(gain_error) < 0.05, f'static gain {found["static_gain_n_per_v"]:.4g} N/V, truth 13.8: {gain_error:+.2%}'
    assert abs(f_error[0]) < 0.005 and max(map(abs, f_error[1:])) < 0.02, f_error
    rel = out['relative_percent']
    assert rel['0.25'] <= 10 and max(rel[x] for x in ('0.15', '0.25', '0.35')) <= 25 and rel['beam'] <= 35, rel
    controlled = next(p for p in out['passages'] if p['control'] == 'preview')
    assert controlled['peak_voltage'] <= 3.2, controlled['peak_voltage']
    overlay = yaml.safe_load((tmp_path / 'day1' / 'identified.yaml').read_text())
    assert overlay['/**']['ros__parameters']['shaker']['force_constant'] == pytest.approx(
        found['parameters']['shaker.force_constant'])
    report = (tmp_path / 'day1' / 'report.md').read_text()
    assert '## The sensors at rest' in report and 'preview designed on the identified model' in report
    rest = out['rest']['0.25']
    assert abs(rest['offset_m']) < 1e-6 and 0.2e-6 < rest['noise_m'] < 2e-6, rest


def test_commissioning_refuses_to_design_on_a_model_that_does_not_fit_the_no_control_passage(ros_env,
                                                                                               tmp_path):
    """The model guard on the identified model: a limit below the fit's NRMSE refuses preview, says why,
    runs no controlled passage, exit 1. (A 15 s excitation, as at the rig's test: the refusal does not depend on
    how well the model was identified.)"""
    code, out = _commission(ros_env, tmp_path, '--set', 'controller.preview_model_nrmse=1e-6', '--set',
                            'controller.excitation_duration_s=15.0', '--set', 'controller.excitation_period_s=5.0')
    assert code == 1 and 'worse than controller.preview_model_nrmse' in out['refused'], out['refused']
    assert [p['control'] for p in out['passages']] == ['none'] and out['relative_percent'] == {}
    assert 'no preview designed' in (tmp_path / 'day1' / 'report.md').read_text()
