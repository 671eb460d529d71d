"""movingmass_ros.launching's exit handler, on launch's own context and event (the ROS 2 CLI tier)."""

import pytest

pytestmark = pytest.mark.roscli
# launch_ros, not launch: this tree's launch/ folder imports as a namespace package called launch
pytest.importorskip('launch_ros', reason='launch_ros cannot be imported (the ROS 2 command-line tools are not '
                                         'installed)')

from launch.actions import Shutdown  # noqa: E402
from launch.events.process import ProcessExited  # noqa: E402

import launch  # noqa: E402
from movingmass_ros.launching import LOST_EXIT_STATUS, _end_launch_on_exit  # noqa: E402


def _exited(code: int) -> ProcessExited:
    return ProcessExited(returncode=code, action=None, name='sim_plant-1', cmd=['sim_plant'], cwd=None, env=None,
                         pid=4242)


def _context(shutting_down: bool) -> launch.LaunchContext:
    context = launch.LaunchContext()
    context._set_is_shutdown(shutting_down)
    return context


def test_a_node_that_ends_while_the_launch_runs_ends_it():
    (action,) = _end_launch_on_exit('sim_plant')(_exited(0), _context(False))
    assert isinstance(action, Shutdown)


@pytest.mark.parametrize('code', [1, 2, LOST_EXIT_STATUS, -9])
def test_a_node_that_fails_while_the_launch_runs_fails_it_with_its_code(code):
    with pytest.raises(RuntimeError, match=f'sim_plant exited with code {code}'):
        _end_launch_on_exit('sim_plant')(_exited(code), _context(False))


@pytest.mark.parametrize('code', [0, LOST_EXIT_STATUS])
def test_during_a_shutdown_a_clean_exit_or_a_lost_status_adds_nothing(code):
    assert _end_launch_on_exit('sim_plant')(_exited(code), _context(True)) == []


@pytest.mark.parametrize('code', [1, 2, -9])
def test_during_a_shutdown_a_failure_still_fails_the_launch(code):
    with pytest.raises(RuntimeError, match=f'code {code}'):
        _end_launch_on_exit('sim_plant')(_exited(code), _context(True))
