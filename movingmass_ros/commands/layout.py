"""`movingmass layout`: the Foxglove layout of the rig's parameter file (config/movingmass.layout.json is the one
of config/rig.yaml)."""

from __future__ import annotations

import argparse
from pathlib import Path

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import add_config_arguments, load_config
from movingmass_ros.errors import ConfigError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('layout', help=summary('layout'),
                       description='Write the Foxglove layout for the parameter file: deflection at the sensors, '
                                   'the beam\'s shape from the modal state, shaker voltage and control law, passages, '
                                   'every node\'s /diagnostics. In Foxglove: Layouts, "Import from file"; it serves a '
                                   'live run (the live view, live:=true or --live) and a bag alike.')
    p.add_argument('--output', '-o', metavar='FILE', help='write the layout here (default: print it)')
    add_config_arguments(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    from movingmass_ros.analysis.foxglove_layout import layout_json

    text = layout_json(load_config(args))
    if args.output is None:
        print(text, end='')
        return 0
    out = Path(args.output)
    if not out.parent.is_dir():
        raise ConfigError(f'--output {args.output}: no directory {out.parent}')
    out.write_text(text)
    print(f'layout written to {out}')
    return 0
