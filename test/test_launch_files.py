"""Launch files cannot run here (launch is not on PyPI): they compile and mirror movingmass_ros.graph."""

import ast
from pathlib import Path

import pytest

LAUNCH = Path(__file__).resolve().parents[1] / 'launch'


@pytest.mark.parametrize(('name', 'graph'), [('sim.launch.py', 'SIM'), ('rig.launch.py', 'RIG')])
def test_launch_file_compiles_and_uses_the_graph_description(name, graph):
    tree = ast.parse((LAUNCH / name).read_text())
    imports = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) for a in n.names}
    assert ('movingmass_ros.graph', graph) in imports
    assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description' for n in ast.walk(tree))
