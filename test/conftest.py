"""Test-wide environment: DDS stays on loopback, every test that starts nodes gets its own domain."""

import itertools
import os
import tempfile

import pytest

# Before anything imports rclpy: no DDS traffic may leave loopback on these machines.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 200 + 1))
os.environ.setdefault('ROS_LOG_DIR', tempfile.mkdtemp(prefix='movingmass-roslog-'))

_BASE_DOMAIN = int(os.environ['ROS_DOMAIN_ID'])
_domains = itertools.count()


@pytest.fixture
def ros_domain() -> int:
    """A DDS domain id of this test alone (1..232, the range Fast DDS's default port map allows)."""
    return (_BASE_DOMAIN + 7 * next(_domains)) % 232 + 1


@pytest.fixture
def ros_env(ros_domain: int) -> dict[str, str]:
    """Environment for child processes that start ROS nodes in this test's domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(ros_domain)
    env['PYTHONUNBUFFERED'] = '1'
    return env
