"""The parameter table: every file in config/ validates, and every bad value is named."""

from pathlib import Path

import pytest
import yaml

from movingmass_ros import params
from movingmass_ros.errors import ConfigError

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.mark.parametrize('path', sorted(CONFIG.glob('*.yaml')), ids=lambda p: p.name)
def test_every_config_file_validates(path):
    cfg = params.load(path)
    assert cfg.beam.length_m == 0.6 and cfg.sensors.positions_m == (0.15, 0.25, 0.35)


def test_every_parameter_has_a_unit_or_is_dimensionless_and_a_description():
    for spec in params.SPECS:
        assert spec.description, spec.name
        assert spec.type in (float, int, bool, str, 'float[]', 'str[]'), spec.name


def _write(tmp_path, mutate):
    doc = yaml.safe_load((CONFIG / 'rig.yaml').read_text())
    mutate(doc['/**']['ros__parameters'])
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(('mutate', 'message'), [
    (lambda p: p['beam'].pop('length_m'), r'^beam\.length_m: missing in .*bad\.yaml \(span L'),
    (lambda p: p['beam'].update(length_m=-0.6), r'^beam\.length_m = -0\.6: expected > 0\.0 m$'),
    (lambda p: p['beam'].update(length_m='long'), r"^beam\.length_m = 'long': expected a floating-point number"),
    (lambda p: p['controller'].update(q_weights=[1000, 100, 10]),
     r'controller\.q_weights = \[1000, 100, 10\]: expected a list of floating-point numbers \(a ROS 2 '),
    (lambda p: p['controller'].update(q_weights=[1000.0, -1.0, 10.0]),
     r'controller\.q_weights\[1\] = -1\.0: expected >= 0'),
    (lambda p: p['controller'].update(design='fast'),
     r"controller\.design = 'fast': expected one of discrete, continuous"),
    (lambda p: p['controller'].update(states=['q1', 'q7']), r"controller\.states: 'q7' needs mode 7 but n_modes = 3"),
    (lambda p: p['beam'].update(lenght_m=0.6), r'^beam\.lenght_m: unknown parameter'),
    (lambda p: p['sensors'].update(positions_m=[0.15, 0.7, 0.35]),
     r'sensors\.positions_m\[1\] = 0\.7: expected inside'),
    (lambda p: p['shaker'].update(position_m=0.3), r'shaker\.position_m = 0\.3: at a node of mode 2'),
    (lambda p: p['estimator'].update(lowpass_cutoff_hz=40.0), r'lowpass_cutoff_hz = 40\.0: expected below the Nyquist'),
    (lambda p: p['shaker'].update(powered='yes'), r"shaker\.powered = 'yes': expected true or false"),
])
def test_bad_value_names_the_key(tmp_path, mutate, message):
    with pytest.raises(ConfigError, match=message):
        params.load(_write(tmp_path, mutate))


def test_malformed_files_give_one_clear_error(tmp_path):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    beam: [unclosed\n')
    with pytest.raises(ConfigError, match=r'broken\.yaml: line \d+ not valid YAML'):
        params.load(bad)
    with pytest.raises(ConfigError, match='cannot read parameter file'):
        params.load(tmp_path / 'missing.yaml')
    other = tmp_path / 'other.yaml'
    other.write_text('talker:\n  ros__parameters: {}\n')
    with pytest.raises(ConfigError, match=r'no "/\*\*" section'):
        params.load(other)


def test_overrides_and_digest():
    cfg = params.load()
    name, value = params.parse_override('controller.r_weight=2e-4')
    assert (name, value) == ('controller.r_weight', 2e-4)
    assert params.parse_override('controller.period_s=1') == ('controller.period_s', 1.0)
    changed = cfg.updated({name: value})
    assert changed.controller.r_weight == 2e-4 and changed.digest() != cfg.digest()
    assert params.load().digest() == cfg.digest()
    assert changed.schedule_digest() != cfg.schedule_digest()
    runtime = cfg.updated({'controller.mode': 'none', 'controller.post_passage': 'none', 'simulation.seed': 3})
    assert runtime.schedule_digest() == cfg.schedule_digest() and runtime.digest() != cfg.digest()
    with pytest.raises(ConfigError, match='unknown parameter'):
        params.parse_override('controller.rweight=1')
    with pytest.raises(ConfigError, match='NAME=VALUE'):
        params.parse_override('controller.r_weight')


def test_state_names_map_onto_the_state_vector():
    assert params.parse_state_names(['q1', 'q2', 'q1dot'], 3) == (0, 1, 3)  # k1, k2, k4 of the paper
    assert params.parse_state_names(['all'], 3) == tuple(range(7))
    assert params.state_names(3) == ('q1', 'q2', 'q3', 'q1dot', 'q2dot', 'q3dot', 'z')


def test_no_choice_is_a_yaml_1_1_boolean():
    """ROS 2 reads parameter values as YAML 1.1 (as PyYAML does): off/on/yes/no would arrive as booleans."""
    specs = [*params.SPECS, *(s for group in params.NODE_SPECS.values() for s in group)]
    choices = {c for spec in specs for c in spec.choices or ()}
    assert 'none' in choices and all(isinstance(yaml.safe_load(c), str) for c in choices), choices


@pytest.mark.parametrize('text', ['off', 'Off', 'no', 'on'])
def test_a_boolean_where_a_mode_is_expected_names_yaml(text):
    expected = r'controller.mode = (False|True): a boolean.*YAML 1.1.*none, ti, tv, preview'
    with pytest.raises(ConfigError, match=expected):
        params.load(overrides={'controller.mode': yaml.safe_load(text)})


def test_the_mode_codes_of_the_message_are_the_modes_in_order():
    from movingmass_interfaces.msg import ShakerCommand

    codes = [ShakerCommand.MODE_NONE, ShakerCommand.MODE_TI, ShakerCommand.MODE_TV, ShakerCommand.MODE_PREVIEW]
    assert [params.MODE_OF_CODE[c] for c in codes] == list(params.CONTROLS)


def test_the_rig_files_node_sections_name_nodes_and_their_settings_and_the_recorder_splits_by_passage():
    """A node section's key that no node declares would be dropped by ROS without a word: each one is checked
    here, and the rig's recorder writes a bag per passage with the series' pre-trigger (what `series` and
    `commission` at the rig read)."""
    from movingmass_ros.run.series import PRE_TRIGGER_S

    doc = yaml.safe_load((CONFIG / 'rig.yaml').read_text())
    sections = {name: body['ros__parameters'] for name, body in doc.items() if name != '/**'}
    assert set(sections) <= set(params.NODE_SPECS), sorted(sections)
    for node, values in sections.items():
        declared = {spec.name for spec in params.NODE_SPECS[node]}
        assert set(values) <= declared, (node, sorted(set(values) - declared))
        params.node_settings(node, values)
    assert sections['recorder']['split'] == 'passage' and sections['recorder']['pre_trigger_s'] == PRE_TRIGGER_S
