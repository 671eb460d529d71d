"""The series plan: the grid, its file, the simulated scenario, which passage runs which step."""

import pytest
import yaml

from movingmass_ros import params
from movingmass_ros.core.plant import gate_lead_s
from movingmass_ros.errors import ConfigError
from movingmass_ros.series import SeriesCursor, SeriesPlan, bag_metadata, load_plan, step_of_metadata


def test_grid_rolls_each_ball_through_every_controller_per_repeat():
    plan = SeriesPlan.grid([0.261, 0.509], [0.3], ['none', 'tv'], 2, 'lab', note='n')
    assert [(s.mass_kg, s.control, s.repeat) for s in plan.steps] == [
        (0.261, 'none', 1), (0.261, 'tv', 1), (0.261, 'none', 2), (0.261, 'tv', 2),
        (0.509, 'none', 1), (0.509, 'tv', 1), (0.509, 'none', 2), (0.509, 'tv', 2)]
    assert {s.note for s in plan.steps} == {'n'} and plan.series_id == 'lab'


@pytest.mark.parametrize(('args', 'named'), [
    (([], [0.3], ['tv'], 1), 'no mass'),
    (([0.3], [-1.0], ['tv'], 1), '-1.0'),
    (([0.3], [0.3], ['off'], 1), "'off'"),
    (([0.3], [0.3], ['tv'], 0), 'repeats 0'),
])
def test_grid_refuses_bad_values_by_name(args, named):
    with pytest.raises(ConfigError, match=named):
        SeriesPlan.grid(*args)


def test_plan_file(tmp_path):
    path = tmp_path / 'plan.yaml'
    path.write_text('series_id: s1\nmasses_kg: [0.371]\nspeeds_m_s: [0.3, 0.55]\ncontrols: [preview]\nrepeats: 3\n')
    plan = load_plan(path)
    assert plan.series_id == 's1' and len(plan.steps) == 6
    path.write_text('masses_kg: [0.371]\nspeeds_m_s: [0.3]\ncontrols: [off, tv]\n')
    with pytest.raises(ConfigError, match=r'YAML 1\.1'):         # off is a boolean in YAML 1.1
        load_plan(path)
    path.write_text(yaml.safe_dump({'masses_kg': [0.3], 'speeds_m_s': [0.3], 'controls': ['tv'], 'speed': 1}))
    with pytest.raises(ConfigError, match="unknown key 'speed'"):
        load_plan(path)


def test_simulated_loads_never_share_a_bag():
    """Each load's first gate pulse comes after the bag of the one before closed (exit + settle) plus the
    next bag's pre-trigger: the recorder never cuts a passage short."""
    cfg = params.load()
    plan = SeriesPlan.grid([0.261, 0.509], [0.3, 1.0], ['none', 'preview'], 1)
    pre, settle = 0.5, 1.0
    sc = plan.scenario(cfg, pre, settle)
    assert [ld.mass_kg for ld in sc.loads] == [s.mass_kg for s in plan.steps]
    L = cfg.beam.length_m
    for before, after in zip(sc.loads, sc.loads[1:], strict=False):
        assert after.entry_s - gate_lead_s(cfg, after.speed_m_s) > before.exit_s(L) + settle + pre
    assert sc.duration_s > sc.loads[-1].exit_s(L) + settle


def test_cursor_gives_the_kth_new_passage_step_k():
    plan = SeriesPlan.grid([0.3], [0.3], ['none', 'tv'], 1)
    cursor = SeriesCursor(plan)
    assert cursor.take(4) == (0, plan.steps[0])
    assert cursor.take(4) == (0, plan.steps[0])     # the same announcement again: the same step
    assert cursor.take(7) == (1, plan.steps[1])
    assert cursor.take(9) is None and cursor.done == 2


def test_bag_metadata_round_trip():
    plan = SeriesPlan.grid([0.261], [0.55], ['ti', 'preview'], 2, 'x', note='amp B')
    meta = bag_metadata(plan, 3)
    assert all(isinstance(v, str) for v in meta.values())
    assert step_of_metadata(meta) == ('x', 3, plan.steps[3])
    assert step_of_metadata({'run_id': 'y'}) is None


def test_every_simulated_passage_has_the_whole_pre_trigger_before_its_first_gate_pulse():
    """The first load too: its first pulse comes pre_trigger_s after the start (its bag began 0.6 s before the
    entry at 0.3 m/s, the others 1.7 s, with the series' 1.2 s pre-trigger)."""
    cfg = params.load()
    plan = SeriesPlan.grid([0.261, 0.509], [0.3, 0.55], ['none'], 1)
    for pre in (0.05, 1.2):
        sc = plan.scenario(cfg, pre, 1.0)
        first_pulses = [ld.entry_s - gate_lead_s(cfg, ld.speed_m_s) for ld in sc.loads]
        assert first_pulses[0] >= max(pre, cfg.simulation.t_before_s) - 1e-12, (pre, first_pulses[0])
        bag_starts = [t - pre for t in first_pulses]
        assert min(bag_starts) >= 0.0
