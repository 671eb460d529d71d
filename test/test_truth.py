"""The simulated rig's truth apart from the model: the overlay's file and names, and the offline plant that
integrates it while the controller designs on the model."""

import pytest

from movingmass_ros import params
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.simulate import simulate
from movingmass_ros.errors import ConfigError
from movingmass_ros.truth import read_truth, truth_config, truth_overlay


@pytest.fixture(scope='module')
def cfg():
    return params.load()


def test_a_truth_file_nested_or_flat_and_truth_sets_over_it(cfg, tmp_path):
    path = tmp_path / 'truth.yaml'
    path.write_text('shaker:\n  force_constant: 2.3\nbeam.damping_ratio: 0.06\nsimulation:\n  n_modes: 5\n')
    assert read_truth(path) == {'shaker.force_constant': 2.3, 'beam.damping_ratio': 0.06, 'simulation.n_modes': 5}
    overlay = truth_overlay(cfg, str(path), ['shaker.force_constant=13.8'])
    assert overlay['shaker.force_constant'] == 13.8
    truth = truth_config(cfg, overlay)
    assert (truth.shaker.force_constant, truth.beam.damping_ratio, truth.simulation.n_modes) == (13.8, 0.06, 5)
    assert cfg.shaker.force_constant != 13.8                     # the model is unchanged
    assert truth_overlay(cfg) == {} and truth_config(cfg, {}) is cfg
    (tmp_path / 'empty.yaml').write_text('')
    assert read_truth(tmp_path / 'empty.yaml') == {}


@pytest.mark.parametrize(('text', 'message'), [
    ('controller:\n  r_weight: 1.0\n', r'controller\.r_weight: not part of the truth'),
    ('shaker:\n  strength: 2\n', r'shaker\.strength: unknown parameter'),
    ('- 1\n- 2\n', 'expected a mapping'),
    ('shaker: {force_constant: 2.3\n', r'line 2 not valid YAML \(truth file\)'),
])
def test_a_bad_truth_file_is_named_with_the_reason(tmp_path, text, message):
    path = tmp_path / 'truth.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        read_truth(path)


def test_a_truth_value_out_of_range_and_a_truth_set_of_the_controller_are_refused(cfg):
    with pytest.raises(ConfigError, match=r'shaker\.force_constant = -1\.0'):
        truth_config(cfg, truth_overlay(cfg, '', ['shaker.force_constant=-1']))
    with pytest.raises(ConfigError, match=r'--truth-set: controller\.mode: not part of the truth'):
        truth_overlay(cfg, '', ['controller.mode=none'])


def test_the_plant_integrates_the_truth_and_the_controller_the_model(cfg):
    """No control does not depend on the shaker's force constant (0 V); preview does: on a shaker half as
    strong the same plan pushes half as hard, and the passage is the one a model of that shaker gives
    its plant when the controller still designs on the nominal model."""
    scenario = Scenario.single(cfg, 0.371, 0.45)
    weak = truth_config(cfg, {'shaker.force_constant': 0.5 * cfg.shaker.force_constant})
    none, none_weak = (simulate(cfg, scenario, 'none', truth=t).metrics() for t in (None, weak))
    assert none_weak['peak_deflection'] == none['peak_deflection']
    nominal = simulate(cfg, scenario, 'preview').metrics()
    on_weak = simulate(cfg, scenario, 'preview', truth=weak).metrics()
    assert on_weak['peak_deflection']['0.25'] > 2 * nominal['peak_deflection']['0.25']
    assert on_weak['peak_voltage'] > nominal['peak_voltage']       # the filter sees the shortfall and pushes more
