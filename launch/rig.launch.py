"""The rig: `ros2 launch movingmass_ros rig.launch.py params_file:=/path/to/rig.yaml`.

A thin mirror of movingmass_ros.graph.RIG: lasers on RS422 (sensor_driver.ports), light gates and
shaker amplifier on NI-DAQmx (light_gate.backend: nidaqmx, shaker_driver.backend: nidaqmx; pip
install nidaqmx and the NI-DAQmx runtime). Every node runs on the system clock.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from movingmass_ros.graph import RIG


def generate_launch_description():
    default_params = str(Path(get_package_share_directory('movingmass_ros')) / 'config' / 'rig.yaml')
    params_file = LaunchConfiguration('params_file')
    hardware = {'light_gate': {'backend': 'nidaqmx'}, 'shaker_driver': {'backend': 'nidaqmx'}}
    nodes = [Node(package='movingmass_ros', executable=node.name, name=node.name, output='screen',
                  parameters=[params_file, hardware.get(node.name, {})]) for node in RIG]
    return LaunchDescription([DeclareLaunchArgument('params_file', default_value=default_params), *nodes])
