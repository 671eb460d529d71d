"""Mass identification from the deflection: against the model itself, three masses on the 8-mode
truth, the preview targets with a controller that starts from the prior, the disagreement report."""

import pytest

from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.simulate import Belief, simulate


@pytest.fixture(scope='module')
def design(cfg):
    return PreviewDesign(cfg)


def test_on_a_plant_that_is_the_model_the_fit_gives_the_mass_itself(cfg):
    """Truth = the controller's 3 modes, no noise, no control: what is left is the design maps'
    midpoint integration (and the prior's inertia, 0.6 kg against 0.385)."""
    same = cfg.updated({'simulation.n_modes': cfg.controller.n_modes})
    for mass in (0.3, 0.6):
        got = simulate(same, Scenario.single(same, mass, 0.4), 'none', noise_m=0.0, identify=True).metrics()
        assert got['identified_mass_kg'] == pytest.approx(mass, rel=2e-3)


@pytest.mark.parametrize('mass', [0.2, 0.4, 0.6])
def test_three_masses_are_identified_within_5_percent_by_a_quarter_of_the_passage(cfg, design, mass):
    speed = 0.45
    got = simulate(cfg, Scenario.single(cfg, mass, speed), 'preview', noise_m=1e-6, seed=5, preview=design,
                   mass_source='identified').metrics()
    assert got['identified_mass_kg'] == pytest.approx(mass, rel=0.05)
    assert got['identified_at_s'] <= 0.25 * 0.6 / speed + cfg.controller.period_s


@pytest.mark.parametrize(('mass', 'speed'), [(0.2, 0.6), (0.6, 0.25)])
def test_preview_starting_from_the_prior_and_identifying_meets_the_preview_targets(cfg, design, mass, speed):
    sc = Scenario.single(cfg, mass, speed)
    none = simulate(cfg, sc, 'none', noise_m=1e-6, seed=1).metrics()
    got = simulate(cfg, sc, 'preview', noise_m=1e-6, seed=1, preview=design, mass_source='identified').metrics()
    pct = {x: 100 * got['peak_deflection_truth'][x] / none['peak_deflection_truth'][x] for x in none['peak_deflection']}
    assert pct['0.25'] <= 10.0 and max(pct.values()) <= 25.0, pct
    assert 100 * got['peak_deflection_beam'] / none['peak_deflection_beam'] <= 35.0
    assert got['peak_voltage'] <= 3.2 and got['saturation_time'] == 0.0


def test_an_announced_mass_off_by_more_than_the_limit_is_reported_and_kept(cfg, design):
    sc = Scenario.single(cfg, 0.26, 0.55)
    wrong = simulate(cfg, sc, 'preview', preview=design, belief=Belief(0.4 / 0.26), identify=True)
    assert any('identified 0.26' in r and 'announced 0.400 kg' in r for r in wrong.reasons)
    near = simulate(cfg, sc, 'preview', preview=design, belief=Belief(1.1), identify=True)
    assert not any('identified' in r for r in near.reasons)
