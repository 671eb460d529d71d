"""The simulated rig: `ros2 launch movingmass_ros sim.launch.py mass:=0.509 speed:=0.55 control:=tv`.

A thin mirror of movingmass_ros.graph.SIM (what `movingmass sim-run` starts without launch), with
sim-run's defaults: lockstep, tv, bags under runs/. The plant starts once every node reports its
inputs matched (/graph/ready) and, unless stay_up:=true, exits when its scenario is done; the launch
then ends by itself (exit 0, bag closed). A node that exits with an error ends the launch (exit 1).
`ros2 launch movingmass_ros sim.launch.py --show-args` describes every argument.
"""

from launch.substitutions import LaunchConfiguration

from movingmass_ros.graph import SIM
from movingmass_ros.launching import (
    CLOCK_CHOICES,
    LIVE_ARGUMENT,
    argument,
    default_params_file,
    description,
    flag,
    live_view,
    positive_or_nan,
    required_nodes,
)
from movingmass_ros.params import CONTROLS

ARGUMENTS = [
    argument('mass', '', 'mass of the load, kg (empty: loads.masses_kg[0] of the parameter file)'),
    argument('speed', '', 'speed of the load, m/s (empty: loads.speeds_m_s[0] of the parameter file)'),
    argument('scenario', '', 'YAML scenario of several loads (movingmass_ros/scenario.py); replaces mass and speed'),
    argument('control', 'tv', 'controller mode at start-up', CONTROLS),
    argument('clock_mode', 'lockstep', 'lockstep: deterministic, /clock from the plant; realtime: wall clock',
             CLOCK_CHOICES),
    argument('runs_root', 'runs', 'directory the recorder writes the run\'s bag under'),
    argument('params_file', default_params_file(), 'ROS 2 parameter file of the rig'),
    argument('truth_file', '', 'YAML of the simulated rig\'s truth apart from the model (beam.*, shaker.*, sensors.*: '
             'movingmass_ros/truth.py); empty: simulation.truth_file of the parameter file'),
    argument('stay_up', 'false', 'true: the graph stays up after the scenario (stop it with Ctrl-C)',
             ('true', 'false')),
    argument('autostart', 'true', 'the managed nodes (sim_plant, light_gate, shaker_driver) configure and activate '
             'themselves; false: they wait for `ros2 lifecycle set /NODE configure` and `activate` (the plant starts '
             'once it and they are active)', ('true', 'false')),
    argument(*LIVE_ARGUMENT),
]


def nodes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in
             ('scenario', 'control', 'clock_mode', 'runs_root', 'params_file', 'truth_file')}
    lockstep = value['clock_mode'] == 'lockstep'
    common = {'controller.mode': value['control'], **({'scheduling.fifo_priority': 0} if lockstep else {}),
              **({'simulation.truth_file': value['truth_file']} if value['truth_file'] else {})}
    own = {
        'sim_plant': {'clock_mode': value['clock_mode'], 'scenario_file': value['scenario'],
                      'mass_kg': positive_or_nan(context, 'mass'), 'speed_m_s': positive_or_nan(context, 'speed'),
                      'wait_for_nodes': ','.join(n.name for n in SIM if n.name != 'sim_plant'),
                      'exit_when_done': not flag(context, 'stay_up'), 'autostart': flag(context, 'autostart')},
        'shaker_driver': {'autostart': flag(context, 'autostart')},
        'light_gate': {'autostart': flag(context, 'autostart')},
        'recorder': {'root': value['runs_root'], 'scenario_file': value['scenario'],
                     'split': 'session'},    # one bag a run, as sim-run (rig.yaml's recorder splits per passage)
    }
    return required_nodes(SIM, {n.name: [value['params_file'], common, {'use_sim_time': lockstep and n.sim_time},
                                         own.get(n.name, {})] for n in SIM}) \
        + live_view(context, [value['params_file']])


def generate_launch_description():
    return description(ARGUMENTS, nodes)
