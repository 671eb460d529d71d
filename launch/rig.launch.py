"""The rig: `ros2 launch movingmass_ros rig.launch.py laser_ports:=/dev/ttyUSB0,/dev/ttyUSB1,/dev/ttyUSB2`.

A thin mirror of movingmass_ros.graph.RIG: lasers on RS422 (sensor_driver), light gates and shaker
amplifier on NI-DAQmx (pip install nidaqmx and the NI-DAQmx runtime). Every node runs on the system
clock. A node that exits (a laser port that does not open, a DAQ channel that does not exist) ends
the launch, exit 1: no half rig keeps running. `--show-args` describes every argument.
"""

from launch.substitutions import LaunchConfiguration

from movingmass_ros.graph import RIG, rig_settings
from movingmass_ros.launching import (
    LIVE_ARGUMENT,
    argument,
    default_params_file,
    description,
    flag,
    live_view,
    required_nodes,
)
from movingmass_ros.params import CONTROLS, NODE_SPECS


def _default(node, name):
    value = next(spec.default for spec in NODE_SPECS[node] if spec.name == name)
    return ','.join(value) if isinstance(value, tuple) else value


ARGUMENTS = [
    argument('laser_ports', _default('sensor_driver', 'ports'),
             'serial devices of the lasers, comma-separated, in the order of sensors.positions_m'),
    argument('gate_counter', _default('light_gate', 'nidaqmx_counter'), 'NI-DAQmx counter timing gate 1 -> gate 2'),
    argument('gate_terminals', _default('light_gate', 'nidaqmx_terminals'),
             'NI-DAQmx input terminals of gate 1 and gate 2, comma-separated'),
    argument('shaker_channel', _default('shaker_driver', 'nidaqmx_channel'),
             'NI-DAQmx analog output channel of the shaker amplifier'),
    argument('control', 'tv', 'controller mode at start-up', CONTROLS),
    argument('runs_root', 'runs', 'directory the recorder writes the bags under'),
    argument('params_file', default_params_file(), 'ROS 2 parameter file of the rig'),
    argument('autostart', 'true', 'the drivers (managed nodes: sensor_driver, light_gate, shaker_driver) configure and '
             'activate themselves; false: they wait for `ros2 lifecycle set /NODE configure` and `activate`',
             ('true', 'false')),
    argument(*LIVE_ARGUMENT),
]


def nodes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in
             ('laser_ports', 'gate_counter', 'gate_terminals', 'shaker_channel', 'control', 'runs_root', 'params_file')}
    own = rig_settings(value['laser_ports'].split(','), value['gate_counter'], value['gate_terminals'].split(','),
                       value['shaker_channel'], value['runs_root'], flag(context, 'autostart'))
    return required_nodes(RIG, {n.name: [value['params_file'], {'controller.mode': value['control']},
                                         own.get(n.name, {})] for n in RIG}) \
        + live_view(context, [value['params_file']])


def generate_launch_description():
    return description(ARGUMENTS, nodes)
