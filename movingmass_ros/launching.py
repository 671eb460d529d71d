"""What launch/sim.launch.py and launch/rig.launch.py share (imported by launch files only).

- Arguments that describe themselves and check their values before any node starts (choices; a
  number that is not a positive number is refused with its name and value).
- Every node is required: when its process exits the launch ends. Exit code 0 (a node whose work
  is done, e.g. the simulated plant after its scenario, or one stopped by the launch) ends it
  cleanly; any other code (a node refusing to start: one log line names the bad value) ends it as a
  failure, so ``ros2 launch`` exits 1 and no half graph keeps running or recording.
- A node's parameters: the parameter file, then the launch's overrides. The node's namespace is given ('/'),
  so launch_ros writes the overrides under the node's own name: with the wildcard ``/**`` it would use
  otherwise, a section of the node in the file (config/rig.yaml's ``recorder:``) would beat them (rcl applies
  a node's wildcard entries before its own).
- The live view (``live:=true``) is the one node that is not required: a viewer's server that fails or
  exits is logged and the rig runs on (it is never on the control path).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.launch_context import LaunchContext
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription, logging
from movingmass_ros.graph import GraphNode

PACKAGE = 'movingmass_ros'
CLOCK_CHOICES = ('lockstep', 'realtime')


def default_params_file() -> str:
    """The installed config/rig.yaml (share/movingmass_ros/config/rig.yaml)."""
    return str(Path(get_package_share_directory(PACKAGE)) / 'config' / 'rig.yaml')


def argument(name: str, default: str, description: str, choices: Sequence[str] | None = None) -> DeclareLaunchArgument:
    """A launch argument with its description (``--show-args``) and, if given, its allowed values."""
    if choices is not None:
        return DeclareLaunchArgument(name, default_value=default, description=description, choices=list(choices))
    return DeclareLaunchArgument(name, default_value=default, description=description)


def positive_or_nan(context: LaunchContext, name: str) -> float:
    """A launch argument that is a number > 0, or empty (NaN: the node's default).

    Raises:
        ValueError: anything else, naming the argument and its value (the launch stops before any node).
    """
    text = LaunchConfiguration(name).perform(context).strip()
    if not text:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f'{name}:={text}: expected a number > 0') from None
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name}:={text}: expected a number > 0')
    return value


def flag(context: LaunchContext, name: str) -> bool:
    """A true/false launch argument.

    Raises:
        ValueError: neither true nor false.
    """
    text = LaunchConfiguration(name).perform(context).strip().lower()
    if text not in ('true', 'false'):
        raise ValueError(f'{name}:={text}: expected true or false')
    return text == 'true'


LOST_EXIT_STATUS = 255
"""The code launch reports for a child whose status it lost: on Python 3.11 asyncio's child watcher logs
"Unknown child process pid N, will report returncode 255" when something else reaped the child first, as
``Popen.send_signal`` does (it polls) when launch forwards a SIGINT to a node that has just exited. Our
nodes never exit with 255 (0, or 2 for a refused configuration)."""


def _end_launch_on_exit(name: str) -> Callable[[Any, LaunchContext], list[Shutdown]]:
    """The handler of node ``name``'s exit: any exit ends the launch, a non-zero code with an error.

    Once the launch is shutting down (Ctrl-C, or another node's exit), nothing is added: the nodes are
    stopping anyway, and a second Shutdown makes launch signal processes that are exiting by themselves.
    A code of :data:`LOST_EXIT_STATUS` then is launch's loss, not the node's: logged, not an error."""
    def on_exit(event: Any, context: LaunchContext) -> list[Any]:
        if context.is_shutdown and event.returncode in (0, LOST_EXIT_STATUS):
            if event.returncode == LOST_EXIT_STATUS:
                logging.get_logger('launch').warning(
                    f'{name}: launch lost its exit status while shutting down (reported {LOST_EXIT_STATUS}, '
                    f'"Unknown child process"); see its own log for how it ended')
            return []
        if event.returncode != 0:
            raise RuntimeError(f'required node {name} exited with code {event.returncode}: ending the launch')
        return [Shutdown(reason=f'{name} exited (code 0)')]
    return on_exit


def required_nodes(graph: Sequence[GraphNode], parameters: Mapping[str, list[Any]]) -> list[Any]:
    """A Node action per graph node (its parameters: ``parameters[name]``) and the handler that ends
    the launch when that node's process exits."""
    actions: list[Any] = []
    for node in graph:
        action = Node(package=PACKAGE, executable=node.name, name=node.name, namespace='/', output='screen',
                      parameters=parameters[node.name])
        actions += [action, RegisterEventHandler(OnProcessExit(target_action=action,
                                                               on_exit=_end_launch_on_exit(node.name)))]
    return actions


LIVE_ARGUMENT = ('live', 'false', 'true: the live view for Foxglove (live_view: ws://live_view.host:live_view.port '
                 'of the parameter file, default ws://127.0.0.1:8765; layout config/movingmass.layout.json)',
                 ('true', 'false'))


def live_view(context: LaunchContext, parameters: list[Any]) -> list[Any]:
    """The live view's Node action when ``live:=true`` (not required: its exit does not end the launch)."""
    if not flag(context, 'live'):
        return []
    return [Node(package=PACKAGE, executable='live_view', name='live_view', namespace='/', output='screen',
                 parameters=parameters)]


def description(arguments: Sequence[DeclareLaunchArgument],
                nodes: Callable[[LaunchContext], list[Any]]) -> LaunchDescription:
    """The arguments, then the nodes built from their checked values."""
    return LaunchDescription([*arguments, OpaqueFunction(function=nodes)])
