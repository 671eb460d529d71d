"""What every node shares: topics and QoS, parameters from the table, time conversion, main().

Nodes are thin: they declare the parameters of ``movingmass_ros.params`` (the same table the CLI
validates), convert messages to the core's arrays and back, and call the core objects' ``step``.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
import rclpy.experimental
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from movingmass_ros import params
from movingmass_ros.auth import Authenticator, load_key
from movingmass_ros.dds import use_profile
from movingmass_ros.errors import MovingMassError
from movingmass_ros.nodes.signals import StopRequest, print_stacks_on_signal
from movingmass_ros.params import RigConfig
from movingmass_ros.paths import default_config
from movingmass_ros.runtime.realtime import freeze_heap, use_fifo

# Topics of the graph (docs/graph.md has the table).
DEFLECTION = '/beam/deflection'
TRUTH = '/sim/deflection_true'
RAW = '/beam/deflection_raw'      # the lasers' samples between the ticks (BeamDeflectionRaw)
MODAL_STATE = '/beam/modal_state'
GATE_PULSE = '/gate/pulse'
PASSAGE = '/load/passage'
MASS = '/load/mass'
COMMAND = '/shaker/command'
STATUS = '/shaker/status'
DIAGNOSTICS = '/controller/diagnostics'
RECORDER_STATUS = '/recorder/status'
RUN_INFO = '/run_info'
START = '/sim/start'
SERIES = '/series/plan'
PASSAGE_SOURCES = ('light_gate', 'announce', 'series')
"""The nodes that publish passages: the light gate, and without it `movingmass announce` and `series --announce`."""

# Periodic data: reliable, a deep queue so a slow subscriber loses nothing in lockstep, and transient
# local: a subscriber that matches late (discovery can take seconds) still gets the last 200 samples.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Events a late subscriber must still get (a passage announced before the controller matched).
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

_ROS_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER, bool: Parameter.Type.BOOL,
              str: Parameter.Type.STRING, 'float[]': Parameter.Type.DOUBLE_ARRAY, 'str[]': Parameter.Type.STRING_ARRAY}


def _descriptor(spec: params.ParamSpec) -> ParameterDescriptor:
    """The parameter's description, unit and limits. Strings are dynamically typed: ROS 2 reads values
    as YAML 1.1, so `mode: off` arrives as a boolean, and the table's check (params.check_value) then
    says so in words instead of rclpy's bare type mismatch."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    return ParameterDescriptor(description=spec.description + unit, read_only=spec.read_only,
                               additional_constraints=spec.limits_text(), dynamic_typing=spec.type is str)


def _plain(value: Any) -> Any:
    return list(value) if not isinstance(value, (str, bytes)) and hasattr(value, '__len__') else value


def _declare(node: Node, name: str, spec: params.ParamSpec, default: Any) -> Any:
    """Declare one parameter and return its value (None when required and not given)."""
    try:
        if spec.type is str:
            node.declare_parameter(name, None if default is params.REQUIRED else default, _descriptor(spec))
        elif default is params.REQUIRED:
            node.declare_parameter(name, _ROS_TYPES[spec.type], _descriptor(spec))
        else:
            node.declare_parameter(name, _plain(default), _descriptor(spec))
        return _plain(node.get_parameter(name).value)
    except ParameterUninitializedException:
        return None
    except (InvalidParameterTypeException, InvalidParameterValueException) as err:
        hint = ' (write floating-point values with a decimal point, e.g. 1000.0)' if spec.type in (float, 'float[]') \
            else ''
        raise params.ConfigError(f'{name}: {err}{hint}') from None


# Parameters rclpy declares on every node that must not change while it runs: use_sim_time switches the
# node's clock, and with it the shaker watchdog, the late-command check and every stamp comparison.
FROZEN = ('use_sim_time',)


def _refuse_frozen(changed: list[Parameter]) -> SetParametersResult:
    for p in changed:
        if p.name in FROZEN:
            return SetParametersResult(successful=False, reason=f'{p.name} cannot change while the node runs (it '
                                       'switches the clock the watchdog and the stamp checks use): restart the node')
    return SetParametersResult(successful=True)


def declare_rig(node: Node) -> RigConfig:
    """Declare every shared parameter and return the validated configuration; from now on the
    parameters of ``FROZEN`` refuse run-time changes.

    Raises:
        ConfigError: a missing, mistyped or out-of-range value (named).
    """
    values = {}
    for spec in params.SPECS:
        value = _declare(node, spec.name, spec, spec.default)
        if value is not None:
            values[spec.name] = value
    node.add_on_set_parameters_callback(_refuse_frozen)
    return params.validate(values, source=f'parameters of node {node.get_name()}')


def authenticator(cfg: RigConfig) -> Authenticator:
    """The control path's authenticator of this configuration (``security.key_file``).

    Raises:
        ConfigError: the key file cannot be read or created.
    """
    return Authenticator(load_key(cfg.security.key_file))


def declare_settings(node: Node, table: str | None = None) -> dict[str, Any]:
    """Declare the node's own settings (``params.NODE_SPECS[table]``, default: the node's name)."""
    table = table or node.get_name()
    values = {spec.name: _declare(node, spec.name, spec, spec.default) for spec in params.NODE_SPECS[table]}
    return params.node_settings(table, values)


def on_parameter_change(node: Node, apply: Callable[[str, Any], None]) -> None:
    """Validate run-time parameter changes against the table; ``apply`` them once accepted."""
    def check(changed: list[Parameter]) -> SetParametersResult:
        for p in changed:
            spec = params.SPEC_BY_NAME.get(p.name)
            if spec is None:
                continue
            try:
                params.check_value(spec, _plain(p.value))
            except params.ConfigError as err:
                return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def after(changed: list[Parameter]) -> None:
        for p in changed:
            apply(p.name, _plain(p.value))

    node.add_on_set_parameters_callback(check)
    node.add_post_set_parameters_callback(after)


def to_time(t_s: float) -> Time:
    """ROS time of t_s seconds (t_s >= 0)."""
    sec = math.floor(t_s)
    nanosec = round((t_s - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=int(nanosec))


def seconds(stamp: Time) -> float:
    """Seconds of a ROS time."""
    return stamp.sec + 1e-9 * stamp.nanosec


def stamp_ns(stamp: Time) -> int:
    """A ROS time in integer ns (exact: to tell two stamps equal)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def now_s(node: Node) -> float:
    """The node's clock (ROS time: /clock with use_sim_time, else the system clock), s."""
    return node.get_clock().now().nanoseconds * 1e-9


def make_executor(context: rclpy.Context | None = None) -> rclpy.executors.Executor:
    """The executor that measured fastest here (toolchain note 5): rclpy's experimental EventsExecutor.

    Drive it with :func:`spin`: its own blocking ``spin()`` (rclpy 7.1.6) neither runs callbacks nor
    returns on this machine, while ``spin_once`` does both.
    """
    return rclpy.experimental.EventsExecutor(context=context)


def spin(executor: rclpy.executors.Executor, context: rclpy.Context | None = None,
         stop: StopRequest | None = None, finished: Callable[[], bool] | None = None) -> None:
    """Run callbacks until the context shuts down, ``stop`` is requested (SIGINT, SIGTERM) or
    ``finished()`` says the work is done.

    The EventsExecutor (rclpy 7.1.x) can raise a pybind11 RuntimeError ("Unable to convert call
    argument") from the turn that a shutdown of the context interrupts (found in 3 node logs of about
    650 runs here, at the stop of a completed run): once the context is down that is the end of
    spinning, not a failure; while it is up, the error is raised.
    """
    context = context if context is not None else rclpy.get_default_context()
    while context.ok() and not (stop is not None and stop.requested) and not (finished is not None and finished()):
        try:
            executor.spin_once(timeout_sec=0.1)
        except RuntimeError:
            if context.ok():
                raise


def stop_node(node: Node) -> None:
    """Release what the node holds (its ``close()``: a device's output to 0 V, a bag), then destroy it."""
    close = getattr(node, 'close', None)
    if close is not None:
        close()
    node.destroy_node()


def schedule_control_path(nodes: Sequence[Node]) -> None:
    """SCHED_FIFO for a process that runs a control-path node (class attribute ``CONTROL_PATH``), at
    its ``scheduling.fifo_priority`` (0: nothing); a machine that does not allow it gets a warning."""
    path = [node for node in nodes if getattr(node, 'CONTROL_PATH', False)]
    priority = max((node.get_parameter('scheduling.fifo_priority').value for node in path), default=0)
    if priority <= 0:
        return
    logger = path[0].get_logger()
    try:
        logger.info(use_fifo(priority))
    except PermissionError as err:
        logger.warning(f'scheduling.fifo_priority {priority}: not allowed here ({err}); the normal scheduler '
                       'is used (grant CAP_SYS_NICE or an rtprio limit, or set it to 0)')


def usage(program: str, names: Sequence[str], doc: str) -> str:
    """--help of a node process: what it does (``doc``), how to start it, the settings of its nodes."""
    try:
        rig = str(default_config())
    except MovingMassError:
        rig = 'RIG.yaml'
    lines = [doc.strip(), '', f'usage: ros2 run movingmass_ros {program} --ros-args --params-file {rig} '
             '[-p NAME:=VALUE ...]', '',
             'The rig parameters (beam, sensors, shaker, controller, ...) come from the parameter file:',
             '`movingmass params` prints them, docs/parameters.md has the tables.']
    for name in names:
        specs = params.NODE_SPECS.get(name, ())
        if specs:
            lines += ['', f'settings of {name} (section {name}.ros__parameters):']
            lines += [f'  {spec.name} ({spec.unit or getattr(spec.type, "__name__", spec.type)}, default '
                      f'{spec.default!r}): {spec.description}' for spec in specs]
    return '\n'.join(lines)


def run(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """main() of a node: see :func:`run_nodes`."""
    name = getattr(factory, 'NODE_NAME', 'node')
    return run_nodes([factory], args, sys.modules[factory.__module__].__doc__ or '', name)


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None, doc: str = '',
              program: str = '') -> int:
    """main() of a node process (one node, or several on one executor): init, build (a bad
    configuration is one line and exit 2), spin until SIGINT/SIGTERM (any number of them) or a node
    sets its ``finished``, close every node, shut down; SIGUSR1 prints every thread's stack to standard error
    (``nodes.signals``); ``-h``/``--help`` prints ``doc``, the usage of ``program`` and the nodes' settings."""
    argv = list(args if args is not None else sys.argv)
    if {'-h', '--help'} & set(rclpy.utilities.remove_ros_args(argv)):
        print(usage(program, [getattr(f, 'NODE_NAME', 'node') for f in factories], doc))  # noqa: T201 (--help)
        return 0
    use_profile(os.environ)
    stop = StopRequest().install()
    print_stacks_on_signal()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    building: Callable[[], Node] | None = None
    try:
        executor = make_executor()
        for building in factories:
            nodes.append(building())
            executor.add_node(nodes[-1])
        schedule_control_path(nodes)
        freeze_heap()
        spin(executor, stop=stop, finished=lambda: any(getattr(node, 'finished', False) for node in nodes))
    except MovingMassError as err:
        name = getattr(building, 'NODE_NAME', 'node')
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {err}')
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.ignore_from_now()
        for node in nodes:
            stop_node(node)
        rclpy.try_shutdown()
    return 0
