"""Shared fixtures of the core tests: the rig's configuration."""

import pytest

from movingmass_ros import params


@pytest.fixture(scope='session')
def cfg():
    return params.load()
