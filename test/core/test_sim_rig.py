"""core/sim_rig.py: the simulated rig's gate pulses and masses of a scenario, the lasers' raw sample times."""

import numpy as np
import pytest

from movingmass_ros.core.plant import Scenario, gate_lead_s
from movingmass_ros.core.sim_rig import raw_sample_times, scenario_events
from movingmass_ros.errors import ConfigError


def test_the_raw_sample_rate_must_give_whole_samples_a_tick(cfg):
    assert np.allclose(raw_sample_times(cfg), np.arange(15) * 1e-3)
    assert raw_sample_times(cfg.updated({'simulation.raw_rate_hz': 0.0})).size == 0
    with pytest.raises(ConfigError, match=r'simulation.raw_rate_hz 700 Hz: 10.5 samples per 15 ms tick'):
        raw_sample_times(cfg.updated({'simulation.raw_rate_hz': 700.0}))


def test_each_load_announces_its_mass_at_its_first_pulse_and_the_gates_fire_spacing_over_speed_apart(cfg):
    speed = 0.4
    scenario = Scenario.single(cfg, 0.371, speed)
    entry = scenario.loads[0].entry_s
    events = scenario_events(cfg, scenario)
    first = entry - gate_lead_s(cfg, speed)
    assert [e[1:3] for e in events] == [('mass', 0), ('gate', 0), ('gate', 1)]
    assert events[0][0] == events[1][0] == pytest.approx(first) and events[0][3] == 0.371
    assert events[2][0] - events[1][0] == pytest.approx(cfg.light_gates.spacing_m / speed)
    assert entry - events[2][0] == pytest.approx(cfg.light_gates.distance_to_beam_m / speed)
