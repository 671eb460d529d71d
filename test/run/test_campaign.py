"""The fault campaign on the real graph: every case of docs/reliability.md meets its expectation."""

import pytest

from movingmass_ros.run.campaign import CASES, run_campaign


@pytest.fixture(scope='session')
def outcomes(tmp_path_factory, next_domain):
    return run_campaign(tmp_path_factory.mktemp('faults'), next_domain)


@pytest.mark.integration
@pytest.mark.parametrize('case', CASES, ids=[c.name for c in CASES])
def test_the_loop_meets_the_expectation_of_each_fault(outcomes, case):
    outcome = outcomes[case.name]
    assert outcome.ok, f'{case.fault}: expected {case.expected}; measured {outcome.measured}'
