"""The ROS package metadata is valid and matches what setup.py installs."""

from importlib.metadata import distribution
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

TOP = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize('path', ['package.xml', 'movingmass_interfaces/package.xml'])
def test_manifest_parses_and_validates(path):
    pkg = parse_package(TOP / path)  # raises InvalidPackage on a malformed manifest
    pkg.validate()
    assert pkg.package_format == 3


def test_ros_package_is_ament_python_with_its_dependencies():
    pkg = parse_package(TOP / 'package.xml')
    assert pkg.name == 'movingmass_ros'
    assert pkg.get_build_type() == 'ament_python'
    exec_deps = {d.name for d in pkg.exec_depends}
    assert {'rclpy', 'movingmass_interfaces', 'std_msgs', 'builtin_interfaces', 'rosgraph_msgs'} <= exec_deps


def test_interface_package_is_ament_cmake_member_of_rosidl_group():
    pkg = parse_package(TOP / 'movingmass_interfaces/package.xml')
    assert pkg.get_build_type() == 'ament_cmake'
    assert 'rosidl_interface_packages' in {g.name for g in pkg.member_of_groups}


def test_versions_agree():
    ros = parse_package(TOP / 'package.xml').version
    assert distribution('movingmass_ros').version == ros


def test_ament_marker_and_colcon_script_dir():
    assert (TOP / 'resource' / 'movingmass_ros').is_file()
    cfg = (TOP / 'setup.cfg').read_text()
    assert 'script_dir=$base/lib/movingmass_ros' in cfg
    assert 'install_scripts=$base/lib/movingmass_ros' in cfg


def test_every_console_script_resolves():
    scripts = [ep for ep in distribution('movingmass_ros').entry_points if ep.group == 'console_scripts']
    assert scripts, 'setup.py declares no console scripts'
    for ep in scripts:
        assert callable(ep.load()), ep


def test_every_message_definition_imports_as_python_message():
    import movingmass_interfaces.msg as mmsg

    for msg_file in sorted((TOP / 'msg').glob('*.msg')):
        cls = getattr(mmsg, msg_file.stem)
        assert cls.get_fields_and_field_types(), msg_file
