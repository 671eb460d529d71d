"""movingmass_ros: ament_python package (colcon on a rig, pip in the project's venv)."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = 'movingmass_ros'
HERE = Path(__file__).resolve().parent
VERSION = re.search(r'<version>([^<]+)</version>', (HERE / 'package.xml').read_text()).group(1)

# One console script per node (ros2 run movingmass_ros <node>), the container that runs several of
# them in one process, and the `movingmass` CLI.
NODES = ['controller', 'estimator', 'light_gate', 'live_view', 'recorder', 'sensor_driver', 'shaker_driver', 'sim_plant']
CONSOLE_SCRIPTS = ['movingmass = movingmass_ros.cli:main', 'container = movingmass_ros.nodes.container:main'] + [
    f'{node} = movingmass_ros.nodes.{node}:main' for node in NODES]

setup(
    name=PACKAGE,
    version=VERSION,
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml') + glob('config/*.xml') + glob('config/*.json'))),
        (f'share/{PACKAGE}/launch', sorted(glob('launch/*.py'))),
    ],
    # rclpy, the messages, numpy, scipy, yaml, matplotlib and pyserial come from rosdep (package.xml)
    # on a rig and from requirements/*.txt here. These have no rosdep key, so they are declared here.
    install_requires=['setuptools', 'rosbags', 'mcap', 'mcap-ros2-support', 'foxglove-sdk'],
    extras_require={'test': ['pytest', 'pytest-timeout', 'control', 'websockets'],
                    'cluster': ['dask[distributed]']},     # movingmass sweep --scheduler
    zip_safe=True,
    maintainer='movingmass_ros developers',
    maintainer_email='movingmass@example.com',
    description='Active vibration control of a beam under moving masses (ROS 2 Jazzy).',
    license='Apache-2.0',
    entry_points={'console_scripts': CONSOLE_SCRIPTS},
)
