"""The Fast DDS profile (config/fastdds.xml): every process of the package names it, and Fast DDS parses it."""

import os
import subprocess
import sys
from pathlib import Path

from movingmass_ros.dds import PROFILE_VARIABLES, profile_path, use_profile
from movingmass_ros.run.launcher import ros_environment


def test_the_profile_is_named_unless_one_is_set():
    env: dict[str, str] = {}
    use_profile(env)
    assert all(env[name] == profile_path() for name in PROFILE_VARIABLES) and Path(profile_path()).is_file()
    mine = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
    use_profile(mine)
    assert mine == {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_profile.xml'}
    assert ros_environment(7)['FASTRTPS_DEFAULT_PROFILES_FILE'] == os.environ['FASTRTPS_DEFAULT_PROFILES_FILE']


def test_fast_dds_parses_the_profile_without_an_error(ros_env):
    # Fast DDS reports a profile it cannot parse on stderr ("XMLPARSER Error") and goes on with its defaults.
    res = subprocess.run([sys.executable, '-c', 'import rclpy; rclpy.init(); rclpy.create_node("profile_check"); '
                          'rclpy.shutdown()'], env={**ros_env, 'FASTRTPS_DEFAULT_PROFILES_FILE': profile_path()},
                         capture_output=True, text=True, timeout=60, check=True)
    assert 'XMLPARSER' not in res.stdout + res.stderr and 'Error' not in res.stderr, res.stderr
