"""`movingmass check-sensors`: each laser's rest position, noise, valid fraction and rate on the running
graph (movingmass_ros/run/check_sensors.py)."""

from __future__ import annotations

import argparse

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import add_config_arguments, add_joining_arguments, load_config, positive, to_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('check-sensors', help=summary('check-sensors'),
                       description='Listen to /beam/deflection of the running graph for --duration seconds and '
                                   'print, per laser, its rest position (the mean of its valid readings), its '
                                   'noise (their standard deviation: on a beam at rest, the lasers\' noise), the '
                                   'fraction of valid readings and the rate. Tare with `ros2 service call '
                                   '/sensor_driver/tare std_srvs/srv/Trigger` (the simulated rig: /sim_plant/tare).')
    p.add_argument('--duration', type=positive, default=2.0, metavar='S', help='how long to listen (default 2 s)')
    add_joining_arguments(p, 'the samples')
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    from movingmass_ros.run.check_sensors import check_sensors

    result = check_sensors(load_config(args), args.duration, sim_time=args.clock == 'lockstep',
                           timeout_s=args.timeout)
    if args.json:
        print(to_json(result))
        return 0
    print(f'{result["samples"]} samples in {result["duration_s"]:g} s ({result["refused"]} not authentic)')
    print('  position   rest [mm]   noise [um]   valid    rate [Hz]')
    for s in result['sensors']:
        print(f'  {s["position_m"]:6.3f} m  {s["rest_m"] * 1e3:+9.4f}   {s["noise_std_m"] * 1e6:9.3f}   '
              f'{s["valid_fraction"]:6.1%}   {s["rate_hz"]:8.1f}')
    return 0
