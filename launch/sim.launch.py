"""The simulated rig on a machine with ROS 2: `ros2 launch movingmass_ros sim.launch.py`.

A thin mirror of movingmass_ros.graph.SIM (what `movingmass sim-run` starts without launch).
Arguments: params_file (default: the package's config/rig.yaml), clock_mode (lockstep|realtime).
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node

from launch import LaunchDescription
from movingmass_ros.graph import SIM


def generate_launch_description():
    default_params = str(Path(get_package_share_directory('movingmass_ros')) / 'config' / 'rig.yaml')
    params_file = LaunchConfiguration('params_file')
    clock_mode = LaunchConfiguration('clock_mode')
    lockstep = PythonExpression(["'", clock_mode, "' == 'lockstep'"])
    nodes = [
        Node(package='movingmass_ros', executable=node.name, name=node.name, output='screen',
             parameters=[params_file,
                         {'use_sim_time': lockstep} if node.sim_time else {},
                         {'clock_mode': clock_mode} if node.name == 'sim_plant' else {}])
        for node in SIM
    ]
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params),
        DeclareLaunchArgument('clock_mode', default_value='realtime'),
        *nodes,
    ])
