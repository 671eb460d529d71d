"""The configuration a bag recorded, as replay reads it, also from bags older than some parameters."""

from pathlib import Path

import pytest
import yaml

from movingmass_ros import params
from movingmass_ros.analysis.replay import config_of
from movingmass_ros.errors import BagError


def _metadata(values: dict) -> dict[str, str]:
    tree: dict = {}
    for name, value in values.items():
        group, key = name.split('.', 1)
        tree.setdefault(group, {})[key] = list(value) if isinstance(value, tuple) else value
    return {'parameters_yaml': yaml.safe_dump({'/**': {'ros__parameters': tree}})}


def test_a_bag_recorded_before_a_parameter_existed_gets_the_value_it_ran_with():
    values = params.load().flat()
    for key in params.BEFORE_THEY_EXISTED:
        del values[key]
    values['controller.mode'] = 'off'                  # and before 'none' replaced 'off'
    cfg = config_of(_metadata(values), Path('old-bag'))
    assert cfg.controller.preview_rate_weight == 0.0 and cfg.controller.mode == 'none'
    assert cfg.controller.preview_guard_nyquist_v == params.BEFORE_THEY_EXISTED['controller.preview_guard_nyquist_v']


def test_a_recorded_value_is_kept_and_a_parameter_missing_otherwise_is_an_error_naming_it():
    values = params.load().flat()
    assert config_of(_metadata(values), Path('bag')).digest() == params.load().digest()
    del values['beam.length_m']
    with pytest.raises(BagError, match=r'beam\.length_m: missing'):
        config_of(_metadata(values), Path('bag'))
