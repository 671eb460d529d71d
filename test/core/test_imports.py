"""The numerics import no ROS: core/ needs numpy, scipy and the standard library's pure parts, and of the
package its config types (params) and errors. Checked on the source (every import statement of core/, a
function's own included) and on a fresh interpreter that imports every core module."""

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parents[2] / 'movingmass_ros' / 'core'
FORBIDDEN = ('rclpy', 'matplotlib', 'multiprocessing', 'subprocess', 'concurrent', 'threading', 'socket', 'yaml',
             'movingmass_interfaces', 'mcap', 'rosbags', 'os', 'shutil', 'tempfile', 'ctypes', 'signal')
"""Modules core may not import: ROS, plotting, processes and threads, files and the OS, YAML, the bags."""
PACKAGE_ALLOWED = ('movingmass_ros.core', 'movingmass_ros.params', 'movingmass_ros.errors')


def contract_breaches(source: str) -> list[str]:
    """The import statements of ``source`` (a core module) that break the contract, as 'line: module'."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            top = name.split('.')[0]
            inside = name == 'movingmass_ros' or name.startswith('movingmass_ros.')
            if top in FORBIDDEN or (inside and not name.startswith(PACKAGE_ALLOWED)):
                out.append(f'{node.lineno}: {name}')
    return out


def test_the_contract_check_catches_a_forbidden_import():
    assert contract_breaches('import numpy as np\nimport rclpy\n') == ['2: rclpy']
    assert contract_breaches('def f():\n    import yaml\n    from movingmass_ros.io import bag\n') == [
        '2: yaml', '3: movingmass_ros.io']
    assert contract_breaches('from movingmass_ros.params import RigConfig\nfrom movingmass_ros.core import beam\n') \
        == []


@pytest.mark.parametrize('module', sorted(p.name for p in CORE.glob('*.py')))
def test_core_modules_keep_the_import_contract(module):
    breaches = contract_breaches((CORE / module).read_text())
    assert breaches == [], f'core/{module} imports what core may not: {breaches}'


def test_importing_every_core_module_loads_no_ros_no_plotting_no_yaml_and_no_other_layer():
    modules = ', '.join(f'movingmass_ros.core.{p.stem}' for p in sorted(CORE.glob('*.py')) if p.stem != '__init__')
    code = (f'import sys, {modules}; import json; '
            'print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "matplotlib", "yaml", "movingmass_interfaces", "mcap", "rosbags") or '
            '(m.startswith("movingmass_ros.") and not m.startswith(("movingmass_ros.core", "movingmass_ros.params", '
            '"movingmass_ros.errors"))))))')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True)
    assert json.loads(res.stdout.strip().splitlines()[-1]) == []


def test_core_imports_without_rclpy():
    code = ('import sys, movingmass_ros.core.simulate, movingmass_ros.core.stability, movingmass_ros.params; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "matplotlib", "movingmass_interfaces")]; '
            'print(bad); sys.exit(1 if bad else 0)')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr


def _imported(code: str, prefixes: tuple[str, ...]) -> list[str]:
    probe = (f'{code}; import json, sys; '
             f'print(json.dumps(sorted({{m for m in sys.modules if m.startswith({prefixes!r})}})))')
    res = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


HEAVY = ('scipy.signal', 'scipy.stats', 'scipy.interpolate', 'matplotlib', 'mcap', 'rosbags')


def test_nodes_import_no_plotting_no_bag_code_no_scipy_signal():
    """A restarted node must be back within a passage: scipy.signal alone cost 2-3 s of start-up."""
    for node in ('controller', 'estimator', 'shaker_driver', 'light_gate', 'sim_plant'):
        assert _imported(f'import movingmass_ros.nodes.{node}', HEAVY) == [], node


def test_the_simulate_command_imports_only_what_it_uses():
    code = ('import movingmass_ros.cli as c; '
            "c.build_parser(['simulate', '--mass', '0.5']).parse_args(['simulate', '--mass', '0.5'])")
    assert _imported(code, (*HEAVY, 'rclpy', 'movingmass_interfaces')) == []


def test_the_command_overview_imports_no_subcommand():
    """`movingmass --help` lists the subcommands from their summaries: importing them all took 3 s."""
    code = 'import movingmass_ros.cli as c; c.build_parser([]).format_help()'
    assert _imported(code, ('movingmass_ros.commands.', 'numpy', 'scipy', *HEAVY, 'rclpy')) == []


def test_each_subcommand_has_its_summary_as_help():
    import argparse

    from movingmass_ros.cli import build_parser
    from movingmass_ros.commands import COMMANDS, summary

    for name in COMMANDS:
        sub = next(a for a in build_parser([name])._actions if isinstance(a, argparse._SubParsersAction))
        assert [c.help for c in sub._choices_actions] == [summary(name)], name
