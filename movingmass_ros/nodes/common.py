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

from movingmass_ros import params
from movingmass_ros.dds import use_profile
from movingmass_ros.errors import MovingMassError
from movingmass_ros.params import RigConfig

# Topics of the graph (README has the table).
DEFLECTION = '/beam/deflection'
TRUTH = '/sim/deflection_true'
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
    unit = f' [{spec.unit}]' if spec.unit else ''
    return ParameterDescriptor(description=spec.description + unit, read_only=spec.read_only,
                               additional_constraints=spec.limits_text())


def _plain(value: Any) -> Any:
    return list(value) if not isinstance(value, (str, bytes)) and hasattr(value, '__len__') else value


def _declare(node: Node, name: str, spec: params.ParamSpec, default: Any) -> Any:
    """Declare one parameter and return its value (None when required and not given)."""
    try:
        if default is params.REQUIRED:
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


def declare_rig(node: Node) -> RigConfig:
    """Declare every shared parameter and return the validated configuration.

    Raises:
        ConfigError: a missing, mistyped or out-of-range value (named).
    """
    values = {}
    for spec in params.SPECS:
        value = _declare(node, spec.name, spec, spec.default)
        if value is not None:
            values[spec.name] = value
    return params.validate(values, source=f'parameters of node {node.get_name()}')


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


def now_s(node: Node) -> float:
    """The node's clock (ROS time: /clock with use_sim_time, else the system clock), s."""
    return node.get_clock().now().nanoseconds * 1e-9


def make_executor(context: rclpy.Context | None = None) -> rclpy.executors.Executor:
    """The executor that measured fastest here (toolchain note 5): rclpy's experimental EventsExecutor.

    Drive it with :func:`spin`: its own blocking ``spin()`` (rclpy 7.1.6) neither runs callbacks nor
    returns on this machine, while ``spin_once`` does both.
    """
    return rclpy.experimental.EventsExecutor(context=context)


def spin(executor: rclpy.executors.Executor, context: rclpy.Context | None = None) -> None:
    """Run callbacks until the context shuts down (Ctrl-C, SIGTERM, rclpy.shutdown)."""
    context = context if context is not None else rclpy.get_default_context()
    while context.ok():
        executor.spin_once(timeout_sec=0.1)


def run(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """main() of a node: init, build (a bad configuration is one line and exit 2), spin, clean shutdown."""
    use_profile(os.environ)
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        spin(executor)
    except MovingMassError as err:
        name = node.get_name() if node is not None else getattr(factory, 'NODE_NAME', 'node')
        rclpy.logging.get_logger(name).fatal(f'refusing to start: {err}')
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
