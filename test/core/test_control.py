"""The control law: modes, fallbacks, fail-safe, saturation, the final tick."""

import numpy as np
import pytest

from movingmass_ros.core.control import ControlLaw, Passage, passage_problem
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.schedule import GainSchedule


@pytest.fixture(scope='module')
def schedule(cfg):
    return GainSchedule.build(cfg)


def _est(q1=-1e-3, valid=True, nan_mode=None):
    q = np.array([q1, 1e-4, 0.0])
    qd = np.array([-1e-3, 0.0, 0.0])
    if nan_mode is not None:
        q[nan_mode] = qd[nan_mode] = np.nan
    return ModalEstimate(q, qd, valid, (0, 1, 2), '' if valid else 'invalid sensor 0')


def test_modes_and_the_law_they_apply(cfg, schedule):
    law = ControlLaw(cfg, schedule)
    p = Passage(1, 1.0, 0.55, 0.509, 0.6)
    law.set_mode('none')
    assert law.step(1.2, _est(), [p]).voltage == 0.0
    law.set_mode('ti')
    cmd = law.step(1.2, _est(), [p])
    assert cmd.mode == 'ti' and cmd.voltage == pytest.approx(-schedule.ti_gain[:2] @ [-1e-3, 1e-4]
                                                             - schedule.ti_gain[3] * -1e-3)
    law.set_mode('tv')
    cmd = law.step(1.2, _est(), [p])
    tau = (1.2 - 1.0) / (0.6 / 0.55)
    assert cmd.mode == 'tv' and cmd.reason == '' and cmd.passage_id == 1
    np.testing.assert_array_equal(cmd.gain, schedule.gain(0.509, 0.55, tau))
    assert cmd.load_position_m == pytest.approx(0.2 * 0.55)
    assert (cmd.schedule_mass_kg, cmd.schedule_speed_m_s) == (0.509, 0.55)
    with pytest.raises(ValueError, match='mode'):
        law.set_mode('fast')


def test_a_fixed_gain_mass_gives_every_load_that_mass_s_gain(cfg, schedule):
    """controller.gain_mass_kg (paper Figs 14-15): the 0.509 kg load gets the 0.261 kg gain; a load of
    unknown mass is controlled with it too; NaN: scheduled again."""
    law = ControlLaw(cfg.updated({'controller.gain_mass_kg': 0.261, 'controller.mode': 'tv'}), schedule)
    tau = (1.2 - 1.0) / (0.6 / 0.55)
    for mass in (0.509, float('nan')):
        cmd = law.step(1.2, _est(), [Passage(1, 1.0, 0.55, mass, 0.6)])
        assert cmd.mode == 'tv' and cmd.schedule_mass_kg == 0.261
        np.testing.assert_array_equal(cmd.gain, schedule.gain(0.261, 0.55, tau))
    assert not np.array_equal(schedule.gain(0.261, 0.55, tau), schedule.gain(0.509, 0.55, tau))
    law.gain_mass = float('nan')
    np.testing.assert_array_equal(law.step(1.2, _est(), [Passage(1, 1.0, 0.55, 0.509, 0.6)]).gain,
                                  schedule.gain(0.509, 0.55, tau))


@pytest.mark.parametrize(('passages', 'reason'), [
    ([], 'no load on the beam'),
    ([Passage(2, 1.0, 0.55, float('nan'), 0.6)], 'mass unknown'),
    ([Passage(3, 1.0, 0.55, 2.0, 0.6)], 'outside the gain schedule'),
])
def test_tv_falls_back_to_the_post_passage_law_with_a_reason(cfg, schedule, passages, reason):
    law = ControlLaw(cfg, schedule)
    law.set_mode('tv')
    cmd = law.step(1.2, _est(), passages)
    assert cmd.requested_mode == 'tv' and cmd.mode == cfg.controller.post_passage and reason in cmd.reason
    np.testing.assert_array_equal(cmd.gain, schedule.ti_gain)


@pytest.mark.parametrize('estimate', [_est(valid=False), _est(nan_mode=1), None])
def test_invalid_state_commands_zero_volts(cfg, schedule, estimate):
    law = ControlLaw(cfg, schedule)
    law.set_mode('ti')
    cmd = law.step(0.0, estimate, [])
    assert cmd.voltage == 0.0 and cmd.mode == 'none' and cmd.reason.startswith('state invalid')


def test_unused_nan_states_do_not_stop_the_loop(cfg, schedule):
    law = ControlLaw(cfg, schedule)
    law.set_mode('ti')
    cmd = law.step(0.0, _est(nan_mode=2), [])  # q3 is not fed back: two sensors suffice
    assert cmd.mode == 'ti' and cmd.voltage != 0.0


def test_saturation_keeps_the_unsaturated_value(cfg, schedule):
    law = ControlLaw(cfg, schedule)
    law.set_mode('ti')
    cmd = law.step(0.0, _est(q1=-10.0), [])
    assert abs(cmd.voltage) == cfg.shaker.voltage_limit_v and abs(cmd.voltage_unsaturated) > cmd.voltage


def test_continuous_design_leaves_the_straddling_tick_to_the_post_passage_law(cfg):
    c = cfg.updated({'controller.design': 'continuous'})
    sched = GainSchedule.build(c, masses=[0.509], speeds=[0.55])
    p = Passage(1, 0.0, 0.55, 0.509, 0.6)
    law = ControlLaw(c, sched)
    law.set_mode('tv')
    last = p.exit_s - 0.005  # its 15 ms hold would run 10 ms past t_f
    cmd = law.step(last, _est(), [p])
    assert cmd.mode == 'ti' and 'outlasts t_f' in cmd.reason
    sample = ControlLaw(c.updated({'controller.final_tick': 'sample'}), sched)
    sample.set_mode('tv')
    assert sample.step(last, _est(), [p]).mode == 'tv'


def test_a_passage_with_a_speed_that_is_not_finite_and_positive_or_a_bad_mass_cannot_be_built():
    for speed in (0.0, -0.3, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='speed'):
            Passage(1, 1.0, speed, 0.5, 0.6)
    with pytest.raises(ValueError, match='mass'):
        Passage(1, 1.0, 0.3, -0.5, 0.6)
    with pytest.raises(ValueError, match='entry'):
        Passage(1, float('nan'), 0.3, 0.5, 0.6)
    assert np.isnan(Passage(1, 1.0, 0.3, float('nan'), 0.6).mass_kg)       # unknown mass: allowed


def _announced(cfg, entry_s=2.0, speed=0.3):
    """What the light gates would announce for a load entering at entry_s: (passage, t1, t2, t_f, decided)."""
    g = cfg.light_gates
    t2 = entry_s - g.distance_to_beam_m / speed
    return Passage(1, entry_s, speed, 0.5, 0.6), t2 - g.spacing_m / speed, t2, 0.6 / speed, t2


def test_a_passage_the_gates_would_announce_is_accepted_and_each_inconsistency_is_named(cfg):
    g = cfg.light_gates
    p, t1, t2, tf, decided = _announced(cfg)
    now = decided + 0.004
    assert passage_problem(p, t1, t2, tf, decided, now, 0.0, g) == ''
    assert 'disagrees with its gate pulses' in passage_problem(p, t1 + 0.01, t2, tf, decided, now, 0.0, g)
    assert 'entry' in passage_problem(Passage(1, 2.2, 0.3, 0.5, 0.6), t1, t2, tf, decided, now, 0.0, g)
    assert 't_f' in passage_problem(p, t1, t2, 1.0, decided, now, 0.0, g)
    assert 'outside' in passage_problem(Passage(1, 2.0, 3.0, 0.5, 0.6), t1, t2, tf, decided, now, 0.0, g)
    assert 'passage id 0' in passage_problem(Passage(0, 2.0, 0.3, 0.5, 0.6), t1, t2, tf, decided, now, 0.0, g)
    # against the clock: from the future, arriving late, entering further ahead than the gates can see
    assert 'future' in passage_problem(p, t1, t2, tf, decided, decided - 0.5, 0.0, g)
    assert 'arrived' in passage_problem(p, t1, t2, tf, decided, decided + 0.37, 0.0, g)
    assert passage_problem(p, t1, t2, tf, decided, decided + 0.37, decided + 0.3, g) == ''   # latched, before start
    far, f1, f2, ftf, _ = _announced(cfg, entry_s=4.0)          # pulses "from the future", decided now
    assert 'ahead' in passage_problem(far, f1, f2, ftf, 2.0, 2.0, 0.0, g)


def test_a_mass_a_hair_beyond_the_schedule_gets_the_edge_gain_and_one_further_out_is_refused(cfg, schedule):
    """The paper's heaviest ball identified at 0.5101 kg (+0.2 %) and the lightest at 0.2605 kg keep the tv
    law with the edge's gain (controller.schedule_mass_tolerance, 2 %); 3 % beyond is refused."""
    law = ControlLaw(cfg, schedule)
    law.set_mode('tv')
    tau = (1.2 - 1.0) / (0.6 / 0.55)
    assert cfg.controller.schedule_mass_tolerance == 0.02
    for mass, edge in ((0.5101, 0.509), (0.509 * 1.02, 0.509), (0.2605, 0.261), (0.261 * 0.98, 0.261)):
        cmd = law.step(1.2, _est(), [Passage(1, 1.0, 0.55, mass, 0.6)])
        assert (cmd.mode, cmd.reason, cmd.schedule_mass_kg) == ('tv', '', edge), (mass, cmd.reason)
        np.testing.assert_array_equal(cmd.gain, schedule.gain(edge, 0.55, tau))
    for mass in (0.509 * 1.03, 0.261 * 0.97):
        cmd = law.step(1.2, _est(), [Passage(1, 1.0, 0.55, mass, 0.6)])
        assert cmd.mode == cfg.controller.post_passage and 'outside the gain schedule' in cmd.reason, mass
    strict = ControlLaw(cfg.updated({'controller.schedule_mass_tolerance': 0.0}), schedule)
    strict.set_mode('tv')
    assert 'outside the gain schedule' in strict.step(1.2, _est(), [Passage(1, 1.0, 0.55, 0.5101, 0.6)]).reason
