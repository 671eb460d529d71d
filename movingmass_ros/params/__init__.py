"""The parameter table: declared once, used by the nodes, the CLI and the offline simulator.

Each :class:`ParamSpec` names a parameter (dotted, as in ``config/rig.yaml``), its type, unit,
bounds and description. :func:`validate` turns a flat ``{name: value}`` mapping into a typed
:class:`RigConfig` and checks what spans several parameters (sensor layout, actuator placement,
filter against the sampling rate). :func:`load` reads a ROS 2 parameter file for code that runs
without ROS; the nodes hand rclpy the same table through ``movingmass_ros.nodes.parameters``.
Every physical parameter is required: a missing value is an error, never a silent default.
"""

from movingmass_ros.errors import ConfigError
from movingmass_ros.params.checks import check_value, node_settings, parse_state_names, state_names, validate
from movingmass_ros.params.config import (
    BeamParams,
    ControllerParams,
    EstimatorParams,
    LightGateParams,
    LoadParams,
    RigConfig,
    SchedulingParams,
    SecurityParams,
    SensorParams,
    ShakerParams,
    SimulationParams,
    short_hash,
)
from movingmass_ros.params.docs import markdown_tables
from movingmass_ros.params.files import (
    flatten,
    load,
    parameter_file,
    parse_override,
    read_parameter_file,
)
from movingmass_ros.params.schema import (
    CONTROLS,
    EXCITATION_SIGNALS,
    MODE_OF_CODE,
    MODES,
    NODE_SPECS,
    REQUIRED,
    SPEC_BY_NAME,
    SPECS,
    STATE_NAMES_HELP,
    ParamSpec,
)
from movingmass_ros.params.versions import ADDED, SCHEMA_VERSION, upgrade

__all__ = [
    'ADDED', 'CONTROLS', 'EXCITATION_SIGNALS', 'MODES', 'MODE_OF_CODE', 'NODE_SPECS', 'REQUIRED', 'SCHEMA_VERSION',
    'SPECS', 'SPEC_BY_NAME', 'STATE_NAMES_HELP', 'BeamParams', 'ConfigError', 'ControllerParams', 'EstimatorParams',
    'LightGateParams', 'LoadParams', 'ParamSpec', 'RigConfig', 'SchedulingParams', 'SecurityParams', 'SensorParams',
    'ShakerParams', 'SimulationParams', 'check_value', 'flatten', 'load', 'markdown_tables', 'node_settings',
    'parameter_file', 'parse_override', 'parse_state_names', 'read_parameter_file', 'short_hash', 'state_names',
    'upgrade', 'validate',
]
