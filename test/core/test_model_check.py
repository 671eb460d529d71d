"""core/model_check.py: the model's fit to a no-control passage, and preview refused on a model that does not
explain it. The measured passages come from the simulator's truth plant (8 modes, 1 um noise), the model
is the controller's (3 modes)."""

import numpy as np
import pytest

from movingmass_ros.core.model_check import ModelCheck, nrmse
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import MODEL_CHECK, PreviewLaw
from movingmass_ros.core.simulate import passages_of, simulate
from movingmass_ros.truth import truth_config


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


def _judge(cfg, design, run, scenario, flip=None, voltage=0.0):
    """Feed a no-control run to a model check tick by tick (sensor ``flip`` read with the wrong sign)."""
    check = ModelCheck(design, cfg.controller.preview_model_nrmse)
    announced = passages_of(cfg, scenario.loads)
    verdicts = []
    for k, t in enumerate(run.t):
        w = run.w[k].copy()
        if flip is not None:
            w[flip] = -w[flip]
        verdicts.append(check.observe(announced, float(t), w, [True] * w.size, voltage))
    return [v for v in verdicts if v is not None], check


def test_nrmse_against_a_direct_computation():
    rng = np.random.default_rng(3)
    measured = rng.normal(size=(50, 2))
    simulated = measured + 0.1 * rng.normal(size=(50, 2))
    simulated[4, 1] = np.nan
    second = np.delete(simulated[:, 1] - measured[:, 1], 4)
    want = [np.sqrt(np.mean((simulated[:, 0] - measured[:, 0]) ** 2)) / np.ptp(measured[:, 0]),
            np.sqrt(np.mean(second ** 2)) / np.ptp(np.delete(measured[:, 1], 4))]
    assert nrmse(simulated, measured) == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize(('mass', 'speed'), [(0.43, 0.27), (0.29, 0.62)])
def test_a_right_model_and_one_merely_off_fit_and_keep_preview(cfg, design, mass, speed):
    scenario = Scenario.single(cfg, mass, speed)
    for over, bound in (({}, 0.05), ({'beam.flexural_rigidity_n_m2': 0.6 * cfg.beam.flexural_rigidity_n_m2}, 0.3)):
        run = simulate(cfg, scenario, 'none', truth=truth_config(cfg, over), noise_m=1e-6, seed=2)
        verdicts, check = _judge(cfg, design, run, scenario)
        assert len(verdicts) == 1 and check.refusal == '', verdicts
        worst = max(verdicts[0].nrmse)
        assert worst <= bound, f'{over or "the model"}: NRMSE {worst:.3f} (bound {bound})'


def test_a_laser_read_with_the_wrong_sign_refuses_preview_naming_the_sensor(cfg, design):
    scenario = Scenario.single(cfg, 0.371, 0.45)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    verdicts, check = _judge(cfg, design, run, scenario, flip=1)
    assert len(verdicts) == 1 and max(verdicts[0].nrmse) > cfg.controller.preview_model_nrmse, verdicts
    assert check.refusal.startswith(MODEL_CHECK) and 'at 0.25 m' in check.refusal, check.refusal


def test_a_passage_with_voltage_on_the_shaker_is_not_judged(cfg, design):
    scenario = Scenario.single(cfg, 0.371, 0.45)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    verdicts, check = _judge(cfg, design, run, scenario, flip=1, voltage=0.1)
    assert verdicts == [] and check.verdict is None


@pytest.mark.parametrize(('post_passage', 'mode'), [('none', 'none'), ('ti', 'preview')])
def test_preview_refused_by_the_check_runs_the_post_passage_law(cfg, design, post_passage, mode):
    """With the refusal set, a passage gets no plan: 0 V (post_passage none) or the empty-beam law (ti), the
    reason in every tick of it."""
    scenario = Scenario.single(cfg, 0.371, 0.45)
    run = simulate(cfg, scenario, 'none', noise_m=1e-6, seed=2)
    law = PreviewLaw(cfg.updated({'controller.post_passage': post_passage}), design)
    law.model_refusal = 'model check: (the test)'
    announced = passages_of(cfg, scenario.loads)
    cmds = [law.step(float(t), run.w[k], [True] * 3, announced) for k, t in enumerate(run.t)]
    load = scenario.loads[0]
    during = [c for c, t in zip(cmds, run.t, strict=True) if load.entry_s <= t <= load.exit_s(0.6)]
    assert during and all(c.reason.startswith(MODEL_CHECK) and c.mode == mode for c in during), during[0]
    if post_passage == 'none':
        assert all(c.voltage == 0.0 for c in during)
    else:
        assert any(c.voltage != 0.0 for c in during)

