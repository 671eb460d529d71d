"""The package's layers as a contract: cli -> commands -> run -> analysis -> nodes -> the ROS and process
plumbing -> core -> the config types -> file helpers -> errors. A module imports only from layers below its
own (and from its own subpackage); checked on every import statement of the package, a function's own
included. The core's own, stricter contract (no processes, files, YAML) is test/core/test_imports.py."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'movingmass_ros'
RANK = {
    'cli': 9, 'commands': 8, 'run': 7, 'analysis': 6, 'nodes': 5, 'launching': 5,
    # the plumbing: security, DDS, the graph's description, bag and device I/O, processes, inputs' files
    'auth': 4, 'dds': 4, 'graph': 4, 'io': 4, 'runtime': 4, 'series': 4, 'scenario': 4, 'truth': 4,
    'parallel': 4, 'progress': 4,
    'core': 3,
    'params': 2,                    # the config types
    'paths': 1, 'yaml_file': 1,     # where the package's files are, how a YAML input is read
    'errors': 0, '__init__': 0,
}
"""Each top-level module or subpackage of movingmass_ros and its layer (higher imports lower)."""


def _unit(parts: tuple[str, ...]) -> str:
    """The top-level module or subpackage a path inside the package (or a dotted name's parts) belongs to."""
    head = parts[0]
    return head[:-3] if head.endswith('.py') else head


def breaches(unit: str, source: str) -> list[str]:
    """The import statements of ``source`` (a module of ``unit``) that reach a layer not below it."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == 'movingmass_ros':
            names = [f'movingmass_ros.{a.name}' if (PACKAGE / a.name).is_dir() or (PACKAGE / f'{a.name}.py').is_file()
                     else 'movingmass_ros' for a in node.names]     # a module (params) or a name of the package
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        for name in names:
            parts = name.split('.')
            if parts[0] != 'movingmass_ros':
                continue
            target = _unit(tuple(parts[1:])) if len(parts) > 1 else '__init__'
            if target != unit and RANK[target] >= RANK[unit]:
                out.append(f'{node.lineno}: {name} (layer {RANK[target]}, not below {RANK[unit]})')
    return out


def test_every_module_has_a_layer():
    units = {_unit(p.relative_to(PACKAGE).parts) for p in PACKAGE.rglob('*.py')}
    assert units <= set(RANK), sorted(units - set(RANK))


def test_the_layer_check_catches_an_import_upwards():
    assert breaches('nodes', 'from movingmass_ros.run.graph import run_graph\n') == [
        '1: movingmass_ros.run.graph (layer 7, not below 5)']
    assert breaches('core', 'def f():\n    import movingmass_ros.nodes.common\n') == [
        '2: movingmass_ros.nodes.common (layer 5, not below 3)']
    assert breaches('run', 'from movingmass_ros.analysis.replay import load_run\nfrom movingmass_ros.run import x\n') \
        == []
    assert breaches('params', 'from movingmass_ros import core\n') == ['1: movingmass_ros.core (layer 3, not below 2)']


@pytest.mark.parametrize('path', sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob('*.py')))
def test_each_module_imports_only_from_layers_below_its_own(path):
    unit = _unit(Path(path).parts)
    found = breaches(unit, (PACKAGE / path).read_text())
    assert found == [], f'movingmass_ros/{path} ({unit}, layer {RANK[unit]}) imports upwards: {found}'
