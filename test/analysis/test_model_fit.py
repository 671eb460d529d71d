"""`movingmass replay BAG --simulate`: the model against the measurement of recorded runs."""

import json

import matplotlib.image
import pytest
from cli_runs import movingmass  # test/conftest.py puts test/support on the path


@pytest.mark.parametrize('control', ['tv', 'preview'])
def test_a_simulated_bag_is_fitted_by_its_own_model_within_1_percent(recorded_runs, control):
    out = json.loads(movingmass(None, 'replay', recorded_runs[control]['bag'], '--simulate', '--json').stdout)
    assert out['simulated_control'] == control
    assert set(out['fit_nrmse']) == {'0.15', '0.25', '0.35'}
    assert all(0.0 <= v < 0.01 for v in out['fit_nrmse'].values()), out['fit_nrmse']
    assert out['simulated_peak_deflection']['0.25'] == pytest.approx(
        recorded_runs[control]['peak_deflection']['0.25'], rel=0.01)


def test_another_controller_gives_what_that_controller_gave_and_the_figure_overlays_both(recorded_runs, tmp_path):
    figure = tmp_path / 'fit.png'
    out = json.loads(movingmass(None, 'replay', recorded_runs['preview']['bag'], '--simulate', '--control', 'none',
                                '--figure', figure, '--json').stdout)
    assert out['simulated_peak_deflection']['0.25'] == pytest.approx(
        recorded_runs['none']['peak_deflection']['0.25'], rel=0.01)
    assert out['fit_nrmse']['0.25'] > 1.0                    # no control is far from the preview run measured
    image = matplotlib.image.imread(figure)
    assert image.shape[1] >= 800 and image[..., :3].std() > 0.05


def test_control_without_simulate_is_refused(recorded_runs):
    res = movingmass(None, 'replay', recorded_runs['tv']['bag'], '--control', 'none', check=False)
    assert res.returncode == 2 and '--simulate' in res.stderr
