"""The controller's decisions without ROS (core.control_loop): a passage fed tick by tick as the node feeds
it gives the offline simulator's identified mass and model verdict; a series' steps set the mode and end
after the load; passages are taken once; the parameters' run-time changes; stale commands. Each test
states its figure."""

import numpy as np
import pytest

from movingmass_ros.core.control import Passage
from movingmass_ros.core.control_loop import ControlLoop
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.simulate import passages_of, simulate
from movingmass_ros.series import SeriesCursor, SeriesPlan

T = 0.015


@pytest.fixture(scope='module')
def schedule(cfg):
    return GainSchedule.build(cfg)


class _Ports:
    """What the loop does on its own: the modes it sets, the notes it says, the masses it publishes."""

    def __init__(self):
        self.modes, self.notes, self.masses = [], [], []


def _loop(cfg, schedule, ports, mode='none', **over):
    cfg = cfg.updated({'controller.mode': mode, **over})
    loop = ControlLoop(cfg, schedule, lambda _start: None, stale_after_s=0.03, deadline_s=0.01, lockstep=True,
                       say=ports.notes.append, publish_mass=ports.masses.append)
    loop.set_mode = lambda m: (ports.modes.append(m), loop.request(m))
    return loop


def _estimate(n):
    return ModalEstimate(np.zeros(n), np.zeros(n), True, (0, 1, 2), '')


def _no_problem():
    return ''


def test_a_no_control_passage_fed_tick_by_tick_gives_the_offline_identified_mass_and_a_fitted_model(cfg, schedule):
    """As the node does: each tick's sample, then its state answered with 0 V, then the pair. The mass is the
    offline simulator's (same samples, same identifier) to 1e-9 and within 5 % of the truth; the model check
    says the passage fitted (the 8-mode truth against the 3-mode model, 1 um noise)."""
    mass, speed = 0.371, 0.45
    scenario = Scenario.single(cfg, mass, speed)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=4, identify=True)
    offline = run.metrics()['identified_mass_kg']
    ports = _Ports()
    loop = _loop(cfg, schedule, ports)
    pending = list(passages_of(cfg, scenario.loads))
    voltages = []
    for k, t in enumerate(run.t):
        t = float(t)
        while pending and pending[0][0] <= t:
            decided, passage = pending.pop(0)
            assert loop.offer(passage, decided, _no_problem) == ''
        loop.begin_tick(k, t)
        assert loop.sample(k, t, t, run.w[k], [True] * 3) is None      # mode none: answered on the state
        cmd = loop.state(k, t, t, _estimate(cfg.controller.n_modes))
        loop.sent(k, cmd, t)
        loop.pair(k, voltage=cmd.voltage)
        voltages.append(cmd.voltage)
    assert max(map(abs, voltages)) == 0.0
    assert len(ports.masses) == 1 and ports.masses[0].passage_id == 1
    assert ports.masses[0].mass_kg == pytest.approx(offline, rel=1e-9)
    assert ports.masses[0].mass_kg == pytest.approx(mass, rel=0.05)
    fitted = [text for level, text in ports.notes if text.startswith('model check: no-control passage 1 fitted')]
    assert len(fitted) == 1 and loop.laws.model_refusal == ''


def test_a_series_step_runs_its_control_from_the_next_tick_until_the_load_settled_then_none(cfg, schedule):
    ports = _Ports()
    loop = _loop(cfg, schedule, ports, mode='ti')
    plan = SeriesPlan.grid([0.371], [0.5], ['tv', 'none'], 1, series_id='s1')
    loop.start_series(SeriesCursor(plan), len(plan.steps), preview=False)
    loop.start_series(SeriesCursor(plan), len(plan.steps), preview=False)     # latched again: nothing new
    assert ports.modes == ['none']
    loop.begin_tick(0, 0.0)
    assert loop.mode == 'none'
    passage = Passage(1, 1.0, 0.5, 0.371, cfg.beam.length_m)
    assert loop.offer(passage, 0.5, _no_problem) == ''
    assert ports.modes == ['none', 'tv'] and loop.mode == 'none'     # from the next tick
    loop.begin_tick(1, 0.515)
    assert loop.mode == 'tv'
    end = passage.exit_s + cfg.controller.preview_settle_s
    loop.begin_tick(2, end - 0.01)
    assert loop.mode == 'tv'
    loop.begin_tick(3, end + 0.01)                                   # over: none from this very tick
    assert ports.modes == ['none', 'tv', 'none'] and loop.mode == 'none'
    assert any('passage 1 is step 1 of 2: tv' in text for _level, text in ports.notes)


def test_a_passage_is_taken_once_the_same_again_is_nothing_other_values_or_bad_gates_are_refused(cfg, schedule):
    ports = _Ports()
    loop = _loop(cfg, schedule, ports, mode='tv')
    p = Passage(4, 1.0, 0.5, 0.371, cfg.beam.length_m)
    asked = []
    assert loop.offer(Passage(3, 1.0, 0.5, 0.371, cfg.beam.length_m), 0.5, lambda: 'gate 2 before gate 1') \
        == 'gate 2 before gate 1'
    assert loop.offer(p, 0.5, lambda: asked.append(1) or '') == ''
    assert loop.offer(p, 0.5, lambda: asked.append(2) or '') == ''       # latched again: the gates not asked
    other = Passage(4, 1.0, 0.6, 0.371, cfg.beam.length_m)
    assert 'announced before with other values' in loop.offer(other, 0.5, _no_problem)
    assert asked == [1] and list(loop.passages) == [4] and loop.passages[4].speed_m_s == 0.5


def test_run_time_parameters_change_the_laws_and_say_so(cfg, schedule):
    ports = _Ports()
    loop = _loop(cfg, schedule, ports, mode='tv')
    assert loop.set_parameter('controller.mode', 'ti') == ('info', 'mode -> ti') and loop.mode == 'tv'
    loop.begin_tick(0, 0.0)
    assert loop.mode == 'ti' and loop.laws.law.mode == 'ti'
    assert loop.set_parameter('controller.post_passage', 'none') is None
    assert loop.laws.law.post_passage == loop.laws.preview.post_passage == 'none'
    assert loop.set_parameter('controller.gain_mass_kg', 0.3)[1] == 'time-varying gain: of 0.3 kg for every load'
    assert loop.laws.law.gain_mass == 0.3
    assert loop.set_parameter('controller.mass_source', 'identified')[1].startswith('mass source -> identified')


def test_no_state_for_stale_after_s_gives_a_stale_zero_volt_command_every_period(cfg, schedule):
    ports = _Ports()
    loop = _loop(cfg, schedule, ports, mode='ti')
    assert loop.stale(1.0) is None                                   # nothing came yet: the shaker is idle
    loop.begin_tick(0, 0.0)
    cmd = loop.state(0, 0.0, 0.0, _estimate(cfg.controller.n_modes))
    loop.sent(0, cmd, 0.0)
    assert loop.stale(0.02) is None
    first = loop.stale(0.031)
    assert first is not None and first.stale and first.voltage == 0.0
    loop.sent(0, first, 0.031)
    assert loop.stale(0.035) is None and loop.stale(0.031 + 0.015) is not None
    assert loop.stats.invalid == 2                                   # the two stale periods


def test_while_the_shaker_driver_says_it_is_not_active_the_commands_are_0_v_with_the_reason(cfg, schedule):
    from movingmass_ros.core.control_loop import DRIVER_INACTIVE

    ports = _Ports()
    loop = _loop(cfg, schedule, ports, mode='ti')
    estimate = ModalEstimate(np.array([1e-4, 0.0, 0.0]), np.zeros(3), True, (0, 1, 2), '')
    loop.begin_tick(0, 0.0)
    on = loop.state(0, 0.0, 0.0, estimate)
    loop.sent(0, on, 0.0)
    assert on.voltage != 0.0
    assert loop.status(0, on.voltage, inactive=True) == ''
    assert ports.notes[-1] == ('error', f'{DRIVER_INACTIVE} (lifecycle): commanding 0 V until it is active again')
    loop.begin_tick(1, T)
    off = loop.state(1, T, T, estimate)
    assert off.voltage == 0.0 and off.reason.startswith(DRIVER_INACTIVE) and off.mode == 'none'
    loop.sent(1, off, T)
    loop.status(1, 0.0, inactive=False)
    loop.begin_tick(2, 2 * T)
    assert loop.state(2, 2 * T, 2 * T, estimate).voltage != 0.0 and ports.notes[-1][0] == 'info'
