"""What the simulated rig can do wrong: sensor and light-gate faults of a scenario."""

import math

import numpy as np
import pytest

from movingmass_ros.core.faults import OUT_OF_RANGE_M, Faults, GateFault, SensorFault
from movingmass_ros.errors import ConfigError
from movingmass_ros.scenario import scenario_from_dict, scenario_to_dict


def test_sensor_faults_corrupt_only_their_sensors_and_their_time():
    f = Faults(sensors=(SensorFault('nan', 1.0, 0.03, (1,)), SensorFault('error', 2.0, math.inf, ()),
                        SensorFault('out_of_range', 0.5, 0.015, (2,)), SensorFault('stop', 3.0, 0.015)))
    w = np.array([1e-3, 2e-3, 3e-3])
    assert f.apply_sensors(0.985, w)[1:] == ([True] * 3, True)
    out, valid, publish = f.apply_sensors(1.0, w)
    assert math.isnan(out[1]) and out[0] == 1e-3 and valid == [True] * 3 and publish
    assert f.apply_sensors(0.5, w)[0][2] == OUT_OF_RANGE_M
    assert f.apply_sensors(1.03, w)[0][1] == 2e-3                 # over after 0.03 s
    out, valid, _ = f.apply_sensors(2.5, w)
    assert np.isnan(out).all() and valid == [False] * 3          # an error code: NaN and invalid
    assert not f.apply_sensors(3.0, w)[2] and f.apply_sensors(3.015, w)[2] is True


@pytest.mark.parametrize(('fault', 'expected'), [
    (GateFault('drop_first', 0), [(1.0, 'mass', 0, 0.5), (1.2, 'gate', 1, 0.0)]),
    (GateFault('drop_second', 0), [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 0, 0.0)]),
    (GateFault('reverse', 0), [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 1, 0.0), (1.2, 'gate', 0, 0.0)]),
    (GateFault('double', 0), [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 0, 0.0), (1.2, 'gate', 1, 0.0),
                              (1.005, 'gate', 0, 0.0)]),
    (GateFault('speed', 0, 2.0), [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 0, 0.0), (1.1, 'gate', 1, 0.0)]),
    (GateFault('reverse', 1), [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 0, 0.0), (1.2, 'gate', 1, 0.0)]),
])
def test_gate_faults_change_one_loads_pulses(fault, expected):
    events = [(1.0, 'mass', 0, 0.5), (1.0, 'gate', 0, 0.0), (1.2, 'gate', 1, 0.0)]   # 0.1 m at 0.5 m/s
    out = Faults(gates=(fault,)).apply_gates(0, events, 0.1, 0.5)
    assert [e[1:] for e in out] == [e[1:] for e in expected]
    assert [e[0] for e in out] == pytest.approx([e[0] for e in expected], abs=1e-12)


def test_scenario_faults_round_trip_and_bad_ones_are_named(cfg):
    doc = {'loads': [{'mass_kg': 0.5, 'speed_m_s': 0.55, 'entry_s': 0.6}],
           'faults': {'sensors': [{'kind': 'inf', 'start_s': 0.9, 'duration_s': float('inf'), 'sensors': [0]}],
                      'gates': [{'kind': 'speed', 'load': 0, 'factor': 3.0}]}}
    scenario = scenario_from_dict(doc, cfg)
    assert scenario.faults.sensors[0] == SensorFault('inf', 0.9, math.inf, (0,))
    assert scenario_from_dict(scenario_to_dict(scenario, cfg), cfg) == scenario
    for bad, message in [({'sensors': [{'kind': 'smoke', 'start_s': 1, 'duration_s': 1}]}, 'faults.sensors[0].kind'),
                         ({'sensors': [{'kind': 'nan', 'start_s': 1, 'duration_s': 0}]}, 'duration_s = 0'),
                         ({'sensors': [{'kind': 'nan', 'start_s': 1, 'duration_s': 1, 'sensors': [3]}]},
                          'expected indices 0..2'),
                         ({'gates': [{'kind': 'reverse', 'load': 1}]}, 'faults.gates[0].load = 1')]:
        with pytest.raises(ConfigError, match=message.replace('[', r'\[').replace(']', r'\]')):
            scenario_from_dict({**doc, 'faults': bad}, cfg)
