"""`movingmass commission`: the rig's first day in one command, at the rig or (--sim) on the simulated rig."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from movingmass_ros.commands import summary
from movingmass_ros.commands.common import (
    add_config_arguments,
    add_truth_arguments,
    load_config,
    positive,
    to_json,
    truth_of,
)
from movingmass_ros.errors import ConfigError

if TYPE_CHECKING:
    from movingmass_ros.run.commission import Commissioning

DEFAULT_MASS_KG, DEFAULT_SPEED_M_S = 0.371, 0.3
DEFAULT_NOISE_M = 1e-6   # m: the ILD1700 resolves about 1 um; noise-free lasers would flatter identification


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register the subcommand and its options."""
    p = sub.add_parser('commission', help=summary('commission'),
                       description='Bring a rig up: excite the empty beam (controller mode excite), identify the beam '
                                   'and the shaker from the bag (movingmass identify), take the sensors at rest and a '
                                   'no-control passage, check the identified model against it (the model guard, '
                                   'controller.preview_model_nrmse). With --sim, on the simulated rig: each step is a '
                                   'run of the real graph in lockstep (25-40 s in all on a 2-core machine), the plant '
                                   'may have a truth apart from the model (--truth, --truth-set), and preview is '
                                   'designed on the identified model and run on a controlled passage. Without --sim, '
                                   'at the rig: the command joins the running graph (rig.launch.py with the '
                                   'recorder split by passage, in this ROS_DOMAIN_ID, with the rig\'s key), sets the '
                                   'controller to excite and back, tells the operator when to roll the ball, and '
                                   'writes DIR/rig_identified.yaml, the graph\'s parameters with the identified '
                                   'overlay, to restart the graph with for preview (the controller designs on its '
                                   'model at start). Writes DIR/report.md and DIR/identified.yaml (a parameter '
                                   'overlay --params loads); with --sim the bags in DIR/bags. Exit 0 when the '
                                   'identified model passed the guard (and, with --sim, preview ran), 1 when the '
                                   'guard refused it.')
    p.add_argument('--sim', action='store_true', help='on the simulated rig (starts the graph itself)')
    p.add_argument('--out', metavar='DIR', required=True, help='directory for the report, the overlay and the bags')
    p.add_argument('--mass', type=positive, default=DEFAULT_MASS_KG, metavar='KG',
                   help=f'the load of the passages (at the rig: the ball the operator rolls), kg (default '
                        f'{DEFAULT_MASS_KG})')
    p.add_argument('--speed', type=positive, metavar='MPS',
                   help=f'--sim: its speed, m/s (default {DEFAULT_SPEED_M_S}; at the rig the gates measure it)')
    p.add_argument('--noise', type=float, metavar='M',
                   help=f'--sim: the simulated lasers\' noise std, m (default {DEFAULT_NOISE_M:g}: '
                        'simulation.sensor_noise_m)')
    p.add_argument('--timeout', type=positive, default=3600.0, metavar='S',
                   help='at the rig: give up after S seconds (default 3600)')
    p.add_argument('--modes', type=int, default=8, metavar='N', help='modes of the identified model (default 8)')
    add_config_arguments(p)
    add_truth_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand on the parsed ``args``; its exit code (bad input raises, naming it)."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if not 1 <= args.modes <= 40:
        raise ConfigError(f'--modes {args.modes}: expected 1..40')
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f'--out {out}: exists and is not a directory')
    if not args.sim:
        sim_only = [name for name, given in (('--speed', args.speed is not None), ('--noise', args.noise is not None),
                                             ('--truth', args.truth is not None), ('--truth-set', bool(args.truth_set)))
                    if given]
        if sim_only:
            raise ConfigError(f'{sim_only[0]}: only with --sim (at the rig the gates measure the speed, and the rig '
                              'is its own truth)')
        return _at_the_rig(args, out)
    noise = DEFAULT_NOISE_M if args.noise is None else args.noise
    if not 0.0 <= noise < 1e-3:
        raise ConfigError(f'--noise {noise:g}: expected 0 <= noise < 1e-3 m')
    return _simulated(args, out, noise)


def _say(quiet: bool) -> Callable[[str], None]:
    """Progress on stderr (none when ``quiet``)."""
    def step(what: str) -> None:
        if not quiet:
            print(f'commission: {what}', file=sys.stderr, flush=True)
    return step


def _command() -> str:
    return 'movingmass commission ' + ' '.join(sys.argv[2:]) if len(sys.argv) > 2 else 'movingmass commission'


def _simulated(args: argparse.Namespace, out: Path, noise: float) -> int:
    from movingmass_ros.run.commission import commission, markdown

    cfg = load_config(args).updated({'simulation.sensor_noise_m': noise})
    truth = truth_of(args, cfg)
    out.mkdir(parents=True, exist_ok=True)
    speed = DEFAULT_SPEED_M_S if args.speed is None else args.speed
    done = commission(cfg, truth, out, args.mass, speed, modes=args.modes, step=_say(args.json))
    (out / 'report.md').write_text(markdown(done, _command()))
    return _result(args, done, out, {})


def _at_the_rig(args: argparse.Namespace, out: Path) -> int:
    from movingmass_ros.run.commission import markdown
    from movingmass_ros.run.rig_commission import run_rig_commission

    cfg = load_config(args)
    # the operator's prompts are said with --json too (stderr): they tell when to roll the ball
    done, parameter_file = run_rig_commission(cfg, out, args.mass, modes=args.modes, say=_say(False),
                                              timeout_s=args.timeout)
    steps = [] if done.refused else [
        f'ros2 launch movingmass_ros rig.launch.py params_file:={parameter_file.resolve()}',
        f'movingmass series --mass {args.mass:g} --speed {done.passages[0].speed_m_s:.2f} --control none preview '
        f'--params {parameter_file.resolve()}']
    (out / 'report.md').write_text(markdown(done, _command(), steps))
    return _result(args, done, out, {'parameter_file': str(parameter_file), 'next': steps})


def _result(args: argparse.Namespace, done: Commissioning, out: Path, extra: dict[str, Any]) -> int:
    """Print what commissioning found (one JSON object with --json); the exit code."""
    found = done.identified
    result = {
        'identified': {'frequencies_hz': list(found.frequencies_hz), 'damping_ratio': list(found.damping_ratio),
                       'static_gain_n_per_v': found.static_gain_n_per_v, 'pole_rad_s': found.pole_rad_s,
                       'parameters': found.parameters, 'uncertainty': found.uncertainty,
                       'residual': found.residual},
        **({'truth': done.truth} if done.truth else {}), 'rest': done.rest, 'fit_nrmse': done.fit_nrmse,
        'refused': done.refused, 'passages': [p.as_dict() for p in done.passages],
        'relative_percent': done.relative(), 'report': str(out / 'report.md'),
        'overlay': str(out / 'identified.yaml'), **extra, 'wall_s': done.wall_s}
    if args.json:
        print(to_json(result))
        return 1 if done.refused else 0
    truth = f' (truth {done.truth["static_gain_n_per_v"]:.4g})' if done.truth else ''
    print(f'identified: static gain {found.static_gain_n_per_v:.4g} N/V{truth}, poles '
          + ', '.join(f'{f:.2f} Hz' for f in found.frequencies_hz) + f'; model fit NRMSE {done.fit_nrmse:.4f}')
    if done.refused:
        print(f'refused: {done.refused}')
    for key, value in done.relative().items():
        print(f'  preview at {key}{" m" if key != "beam" else ""}: {value:.1f} % of no control')
    for step in extra.get('next', []):
        print(f'next: {step}')
    print(f'report {out / "report.md"}; overlay {out / "identified.yaml"}; {done.wall_s:.0f} s')
    return 1 if done.refused else 0
