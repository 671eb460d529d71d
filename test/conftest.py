"""Test-wide environment: DDS stays on loopback, every test that starts nodes gets its own domain."""

import itertools
import os
import sys
import tempfile
from pathlib import Path

import pytest

from movingmass_ros.dds import use_profile

# Before anything imports rclpy: no DDS traffic may leave loopback on these machines.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 200 + 1))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='movingmass-roslog-'))
# sim-runs of the session share their gain schedules (keyed by the configuration's hash): 2 s each else.
os.environ.setdefault('MOVINGMASS_TEST_SCHEDULE_CACHE', tempfile.mkdtemp(prefix='movingmass-schedules-'))
use_profile(os.environ)      # as every process of the package: config/fastdds.xml

# Shared helpers of the tests (sample messages, the talker process).
sys.path.insert(0, str(Path(__file__).parent / 'support'))

_BASE_DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
_domains = itertools.count()


def _next_domain() -> int:
    """A DDS domain id no other test of this session uses (1..232, the range Fast DDS's default port map allows)."""
    return (_BASE_DOMAIN + 7 * next(_domains)) % 232 + 1


def _child_env(domain: int) -> dict[str, str]:
    """What sim-run gives its node processes (loopback discovery, this domain, the DDS profile)."""
    from movingmass_ros.run.launcher import ros_environment

    return ros_environment(domain)


@pytest.fixture(scope='session')
def next_domain():
    """A function that gives a fresh DDS domain per call (for a fixture that starts many runs)."""
    return _next_domain


@pytest.fixture
def ros_domain() -> int:
    """A DDS domain id of this test alone."""
    return _next_domain()


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for child processes that start ROS nodes in this test's domain."""
    return _child_env(ros_domain)


@pytest.fixture(scope='module')
def module_ros_env() -> dict[str, str]:
    """Like ros_env, for a module's shared fixtures (a domain of the module alone)."""
    return _child_env(_next_domain())


@pytest.fixture(scope='session')
def recorded_runs(tmp_path_factory) -> dict[str, dict]:
    """Recorded sim-runs (one process per node, lockstep) of 0.509 kg at 0.55 m/s under no control,
    time-invariant, time-varying and preview control: mode -> sim-run's JSON result (its 'bag' is the bag)."""
    from cli_runs import sim_run

    env = _child_env(_next_domain())
    root = tmp_path_factory.mktemp('recorded') / 'runs'
    runs = {c: sim_run(env, root, '--mass', '0.509', '--speed', '0.55', '--control', c)
            for c in ('none', 'ti', 'tv', 'preview')}
    for run in runs.values():
        assert run['recorder_error'] == '' and run['missed_ticks'] == 0
    return runs
