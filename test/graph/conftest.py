"""`movingmass sim-run` as the graph tests call it: a child process in the test's DDS domain."""

import pytest
from cli_runs import sim_run as _sim_run  # test/conftest.py puts test/support on the path


@pytest.fixture
def sim_run(ros_env, tmp_path):
    """Run ``movingmass sim-run ARGS --json`` (bags under tmp_path/runs); its JSON result."""
    def run(*args):
        return _sim_run(ros_env, tmp_path / 'runs', *args)
    return run
