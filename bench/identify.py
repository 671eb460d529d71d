"""Identification on simulated rigs whose truth is drawn at random apart from the model: the table of truth,
identified and error (docs/identify.md). `python bench/identify.py --out docs/identify.md` (about 20 s a truth).

Each truth draws EI x0.9-1.1, zeta x0.5-2, the shaker's force constant x0.4-3, its pole alpha x0.7-1.3 and
k_a x0.8-1.2 from config/rig.yaml's values (seeded); the excitation is the configured one (a 40 s multisine
at 1 V), the lasers sampled at 1 kHz with 1 um noise; identification starts from config/rig.yaml.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from movingmass_ros import params
from movingmass_ros.analysis.identification import simulated_spectra
from movingmass_ros.core import identify as idf
from movingmass_ros.truth import truth_config

SPREAD = {'beam.flexural_rigidity_n_m2': (0.9, 1.1), 'beam.damping_ratio': (0.5, 2.0),
          'shaker.force_constant': (0.4, 3.0), 'shaker.pole_rad_s': (0.7, 1.3), 'shaker.stiffness_n_m': (0.8, 1.2)}
TARGETS = 'first frequency 0.5 %, second and third 2 %, first zeta 20 %, static gain 5 %, alpha within 3 sigma'


def one(cfg: params.RigConfig, seed: int) -> dict[str, object]:
    rng = np.random.default_rng(seed)
    flat = cfg.flat()
    truth = truth_config(cfg, {name: float(rng.uniform(*SPREAD[name]) * flat[name]) for name in SPREAD})
    started = time.perf_counter()
    data, u_max = simulated_spectra(cfg, truth, 1e-6, seed)
    found = idf.identify(cfg, data)
    wall = time.perf_counter() - started
    f_true, z_true = idf.poles(truth, 8)
    sh = truth.shaker
    gain = sh.force_constant * sh.input_gain / sh.pole_rad_s
    err_f = 100 * (np.array(found.frequencies_hz) / f_true - 1)
    err_z = 100 * (found.damping_ratio[0] / z_true[0] - 1)
    err_g = 100 * (found.static_gain_n_per_v / gain - 1)
    z_alpha = (found.parameters['shaker.pole_rad_s'] - sh.pole_rad_s) / found.uncertainty['shaker.pole_rad_s']
    met = abs(err_f[0]) <= 0.5 and max(abs(err_f[1:])) <= 2 and abs(err_z) <= 20 and abs(err_g) <= 5 and \
        abs(z_alpha) <= 3
    return {'seed': seed, 'f_true': f_true, 'f': found.frequencies_hz, 'err_f': err_f, 'z_true': z_true[0],
            'err_z': err_z, 'gain_true': gain, 'gain': found.static_gain_n_per_v, 'err_g': err_g,
            'alpha_true': sh.pole_rad_s, 'alpha': found.parameters['shaker.pole_rad_s'],
            'alpha_sigma': found.uncertainty['shaker.pole_rad_s'], 'z_alpha': z_alpha, 'residual': found.residual,
            'u_max': u_max, 'wall': wall, 'met': met}


def markdown(rows: list[dict[str, object]], command: str) -> str:
    met = sum(bool(r['met']) for r in rows)
    lines = ['# Identification of the empty beam and the shaker', '',
             f'Produced by `{command}` on {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}. '
             + (__doc__ or '').split('\n\n')[1].replace('\n', ' '), '',
             f'**{met} of {len(rows)} truths meet every target** ({TARGETS}).', '',
             '| seed | f1, f2, f3 truth (Hz) | error (%) | zeta1 truth | error (%) | gamma beta / alpha truth (N/V) '
             '| error (%) | alpha truth / identified +- sigma (rad/s) | residual | max \\|u\\| (V) | s |',
             '|---:|---|---|---:|---:|---:|---:|---|---:|---:|---:|']
    for r in rows:
        lines.append(f"| {r['seed']} | {', '.join(f'{f:.2f}' for f in r['f_true'])} | "
                     f"{', '.join(f'{e:+.3f}' for e in r['err_f'])} | {r['z_true']:.4f} | {r['err_z']:+.2f} | "
                     f"{r['gain_true']:.3f} | {r['err_g']:+.3f} | {r['alpha_true']:.0f} / {r['alpha']:.0f} +- "
                     f"{r['alpha_sigma']:.0f} ({r['z_alpha']:+.1f} sigma) | {r['residual']:.4f} | {r['u_max']:.2f} | "
                     f"{r['wall']:.0f} |")
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or '').split('\n\n')[0])
    parser.add_argument('--truths', type=int, default=8, help='how many random truths (default 8)')
    parser.add_argument('--out', type=Path, help='write the Markdown table here (default: print it)')
    args = parser.parse_args(argv)
    cfg = params.load()
    rows = []
    for seed in range(1, args.truths + 1):
        rows.append(one(cfg, seed))
        print(f'truth {seed}: {"met" if rows[-1]["met"] else "NOT met"}', file=sys.stderr, flush=True)
    text = markdown(rows, 'python bench/identify.py' + (f' --out {args.out}' if args.out else ''))
    if args.out:
        args.out.write_text(text)
    else:
        print(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
