"""The fault campaign on the real graph: every case of docs/reliability.md meets its expectation."""

import pytest

from movingmass_ros.run.campaign import CASES, figures, run_campaign


@pytest.fixture(scope='session')
def outcomes(tmp_path_factory, next_domain):
    return run_campaign(tmp_path_factory.mktemp('faults'), next_domain)


@pytest.mark.integration
@pytest.mark.parametrize('case', CASES, ids=[c.name for c in CASES])
def test_the_loop_meets_the_expectation_of_each_fault(outcomes, case):
    outcome = outcomes[case.name]
    assert outcome.ok, f'{case.fault}: expected {case.expected}; measured {outcome.measured}'


def test_the_campaign_draws_what_the_shaker_got(outcomes, tmp_path):
    paths = figures(outcomes, tmp_path)
    assert {'sensor-inf-10', 'sensor-stop-10', 'controller-killed'} <= set(paths)
    assert all(p.stat().st_size > 10_000 for p in paths.values())
    trace = outcomes['sensor-stop-forever'].values['trace']
    after = [u for t, u in zip(trace['t'], trace['u'], strict=True) if t > 0.9 + 0.045]
    assert after and all(u == 0.0 for u in after)          # 0 V from two ticks after the stop to the end
