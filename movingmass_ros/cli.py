"""`movingmass`: the command line of movingmass_ros.

Three layers as in rosbags: this module parses arguments and maps errors to exit codes; the
subcommand modules check their arguments and call the core, io and analysis modules.
Exit codes: 0 success, 2 bad input or a failed run (one line on stderr), 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from movingmass_ros import __version__
from movingmass_ros.commands import (
    bag,
    faults,
    gains,
    params_cmd,
    play,
    replay,
    report,
    sim_run,
    simulate,
    stability,
    table,
)
from movingmass_ros.errors import MovingMassError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='movingmass',
        description='Active vibration control of a beam under moving masses: simulate, synthesise '
                    'gains, run the ROS 2 graph, replay and report on bags.')
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for module in (simulate, table, gains, stability, sim_run, replay, report, play, bag, faults, params_cmd):
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, 'run', None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.run(args))
    except MovingMassError as err:
        print(f'movingmass {args.command}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
