"""The numerics import no ROS: core/ needs numpy and scipy only."""

import json
import subprocess
import sys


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
