"""The README's generated parts match the code."""

import re
from pathlib import Path

from movingmass_ros import params
from movingmass_ros.graph import NODES

README = (Path(__file__).resolve().parents[1] / 'README.md').read_text()


def test_parameter_tables_are_current():
    block = re.search(r'<!-- params:begin -->\n(.*)\n<!-- params:end -->', README, re.S)
    assert block, 'README lost its parameter block'
    assert block.group(1) == params.markdown_tables(), 'README parameters are stale: paste `movingmass params`'


def test_every_node_and_message_is_in_the_tables():
    for node in NODES:
        assert f'| `{node}` |' in README, node
    for msg in (Path(__file__).resolve().parents[1] / 'msg').glob('*.msg'):
        assert f'`{msg.stem}`' in README, msg.stem
