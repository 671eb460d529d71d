"""Scenario files."""

import pytest

from movingmass_ros import params
from movingmass_ros.errors import ConfigError
from movingmass_ros.scenario import load_scenario, scenario_from_dict, scenario_to_dict


def test_round_trip(tmp_path):
    cfg = params.load()
    path = tmp_path / 's.yaml'
    path.write_text('loads:\n  - {mass_kg: 0.261, speed_m_s: 0.55, entry_s: 1.2}\n'
                    '  - {mass_kg: 0.509, speed_m_s: 0.3, entry_s: 0.6}\nt_after_s: 0.5\n')
    sc = load_scenario(path, cfg)
    assert [ld.entry_s for ld in sc.loads] == [0.6, 1.2]
    assert sc.duration_s == pytest.approx(max(0.6 + 2.0, 1.2 + 0.6 / 0.55) + 0.5)
    again = scenario_from_dict(scenario_to_dict(sc, cfg), cfg)
    assert again == sc


@pytest.mark.parametrize(('doc', 'message'), [
    ({}, 'a list "loads"'),
    ({'loads': []}, 'no loads and no t_after_s > 0'),
    ({'loads': [{'mass_kg': 0.5, 'speed_m_s': 0.3}]}, r'loads\[0\]\.entry_s: missing'),
    ({'loads': [{'mass_kg': -0.5, 'speed_m_s': 0.3, 'entry_s': 1}]}, r'loads\[0\]\.mass_kg = -0\.5: expected > 0'),
    ({'loads': [{'mass_kg': 0.5, 'speed_m_s': 0.3, 'entry_s': 1, 'colour': 'red'}]}, r"loads\[0\]\.colour: unknown"),
    ({'loads': [{'mass_kg': 0.5, 'speed_m_s': 0.3, 'entry_s': 0}], 'after': 1}, "unknown key 'after'"),
    ({'loads': [{'mass_kg': 0.5, 'speed_m_s': 0.3, 'entry_s': 0.2}]},
     r'loads\[0\]\.entry_s = 0\.2: its first light-gate pulse would come at -0\.3 s'),
])
def test_bad_scenarios_name_the_field(doc, message):
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict(doc, params.load())


def test_an_empty_beam_scenario_lasts_its_t_after_s():
    cfg = params.load()
    sc = scenario_from_dict({'loads': [], 't_after_s': 40.5}, cfg)
    assert sc.loads == () and sc.duration_s == 40.5 and scenario_from_dict(scenario_to_dict(sc, cfg), cfg) == sc
