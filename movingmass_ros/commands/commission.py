"""`movingmass commission --sim`: the rig's first day on the simulated rig, in one command."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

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

DEFAULT_MASS_KG, DEFAULT_SPEED_M_S = 0.371, 0.3
DEFAULT_NOISE_M = 1e-6   # m: the ILD1700 resolves about 1 um; noise-free lasers would flatter identification


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('commission', help=summary('commission'),
                       description='Bring the simulated rig up as a lab brings up its rig: excite the empty beam '
                                   '(controller mode excite), identify the beam and the shaker from the bag '
                                   '(movingmass identify), take the sensors at rest and a no-control passage, check '
                                   'the identified model against it (the model guard, controller.preview_model_nrmse), '
                                   'design preview on the identified model and run a controlled passage. Each step is '
                                   'a run of the real graph in lockstep (35-50 s in all on a 2-core machine); the '
                                   'plant may have a truth apart from the model (--truth, --truth-set). Writes '
                                   'DIR/report.md, '
                                   'DIR/identified.yaml (a parameter overlay --params loads) and the bags in DIR/bags. '
                                   'Exit 0 when preview was designed and run, 1 when the model guard refused it.')
    p.add_argument('--sim', action='store_true', required=True,
                   help='on the simulated rig (required: commissioning a real rig is not implemented yet)')
    p.add_argument('--out', metavar='DIR', required=True, help='directory for the report, the overlay and the bags')
    p.add_argument('--mass', type=positive, default=DEFAULT_MASS_KG, metavar='KG',
                   help=f'the load of both passages, kg (default {DEFAULT_MASS_KG})')
    p.add_argument('--speed', type=positive, default=DEFAULT_SPEED_M_S, metavar='MPS',
                   help=f'its speed, m/s (default {DEFAULT_SPEED_M_S})')
    p.add_argument('--noise', type=float, default=DEFAULT_NOISE_M, metavar='M',
                   help=f'the simulated lasers\' noise std, m (default {DEFAULT_NOISE_M:g}: simulation.sensor_noise_m)')
    p.add_argument('--modes', type=int, default=8, metavar='N', help='modes of the identified model (default 8)')
    add_config_arguments(p)
    add_truth_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from movingmass_ros.run.commission import commission, markdown

    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if not 1 <= args.modes <= 40:
        raise ConfigError(f'--modes {args.modes}: expected 1..40')
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f'--out {out}: exists and is not a directory')
    if not 0.0 <= args.noise < 1e-3:
        raise ConfigError(f'--noise {args.noise:g}: expected 0 <= noise < 1e-3 m')
    cfg = load_config(args).updated({'simulation.sensor_noise_m': args.noise})
    truth = truth_of(args, cfg)
    out.mkdir(parents=True, exist_ok=True)

    def step(what: str) -> None:
        if not args.json:
            print(f'commission: {what} ...', file=sys.stderr, flush=True)

    done = commission(cfg, truth, out, args.mass, args.speed, modes=args.modes, step=step)
    command = 'movingmass commission ' + ' '.join(sys.argv[2:]) if len(sys.argv) > 2 else 'movingmass commission'
    (out / 'report.md').write_text(markdown(done, command))
    found = done.identified
    result = {
        'identified': {'frequencies_hz': list(found.frequencies_hz), 'damping_ratio': list(found.damping_ratio),
                       'static_gain_n_per_v': found.static_gain_n_per_v, 'pole_rad_s': found.pole_rad_s,
                       'parameters': found.parameters, 'uncertainty': found.uncertainty,
                       'residual': found.residual},
        'truth': done.truth, 'rest': done.rest, 'fit_nrmse': done.fit_nrmse, 'refused': done.refused,
        'passages': [p.as_dict() for p in done.passages], 'relative_percent': done.relative(),
        'report': str(out / 'report.md'), 'overlay': str(out / 'identified.yaml'), 'wall_s': done.wall_s}
    if args.json:
        print(to_json(result))
    else:
        print(f'identified: static gain {found.static_gain_n_per_v:.4g} N/V (truth '
              f'{done.truth["static_gain_n_per_v"]:.4g}), poles ' + ', '.join(
                  f'{f:.2f} Hz' for f in found.frequencies_hz) + f'; model fit NRMSE {done.fit_nrmse:.4f}')
        if done.refused:
            print(f'refused: {done.refused}')
        for key, value in done.relative().items():
            print(f'  preview at {key}{" m" if key != "beam" else ""}: {value:.1f} % of no control')
        print(f'report {out / "report.md"}; overlay {out / "identified.yaml"}; {done.wall_s:.0f} s')
    return 1 if done.refused else 0
