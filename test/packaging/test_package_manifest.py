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


def test_every_ros_package_the_code_imports_is_an_exec_depend():
    """A rig's rosdep installs what package.xml names: a message package imported but not named fails there
    at the first start (rcl_interfaces and diagnostic_msgs were missing)."""
    import ast

    ros = {'rclpy', 'builtin_interfaces', 'std_msgs', 'rosgraph_msgs', 'rcl_interfaces', 'diagnostic_msgs',
           'std_srvs', 'lifecycle_msgs', 'movingmass_interfaces', 'ament_index_python'}
    imported = set()
    for path in (TOP / 'movingmass_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else [])
            imported |= {n.split('.')[0] for n in names}
    exec_deps = {d.name for d in parse_package(TOP / 'package.xml').exec_depends}
    assert imported & ros <= exec_deps, sorted((imported & ros) - exec_deps)
    assert imported & {'rcl_interfaces', 'diagnostic_msgs'}, 'the check reads no import'
