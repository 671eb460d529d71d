"""`movingmass announce`: a passage announced by hand, as the light gates would announce it, to the running
graph (movingmass_ros/run/rig_announce.py)."""

from __future__ import annotations

import argparse

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import add_config_arguments, add_joining_arguments, load_config, positive, to_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('announce', help=summary('announce'),
                       description='Announce one passage to the running graph exactly as the light gates would: '
                                   'the two pulses a load at --speed gives, the passage authenticated with the '
                                   'rig\'s key (security.key_file) at the time its second pulse would come, with '
                                   '--mass. For a rig whose gates are out: tv and preview need a passage. Refused '
                                   'while another passage is not over; the command stays up until its own is.')
    p.add_argument('--mass', type=positive, required=True, metavar='KG', help='mass of the load, kg')
    p.add_argument('--speed', type=positive, required=True, metavar='MPS',
                   help='speed of the load, m/s (within light_gates.min_speed_m_s-max_speed_m_s)')
    p.add_argument('--entry-in', type=positive, metavar='S',
                   help='the load enters the beam S seconds from now (default: distance_to_beam_m / speed, the '
                        'passage goes out at once)')
    p.add_argument('--entry-at', type=positive, metavar='T',
                   help='the load enters at the graph\'s time T (s; instead of --entry-in)')
    add_joining_arguments(p, 'the controller')
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    from movingmass_ros.run.rig_announce import run_announce

    result = run_announce(load_config(args), args.mass, args.speed, args.entry_in, args.entry_at,
                          sim_time=args.clock == 'lockstep', say=(lambda _t: None) if args.json else print,
                          timeout_s=args.timeout)
    if args.json:
        print(to_json(result))
    return 0
