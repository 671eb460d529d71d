"""Identification on simulated rigs whose truth is drawn at random apart from the model: the table of truth,
identified and error, and preview designed on the identified model run on that truth (docs/results/identify.md).
`python bench/identify.py --out docs/results/identify.md` (about 3 s a truth).

Each truth draws EI x0.9-1.1, zeta x0.5-2, the shaker's force constant x0.4-3, its pole alpha x0.7-1.3 and
k_a x0.8-1.2 from config/rig.yaml's values (seeded); the excitation is the configured one (a 40 s multisine
at 1 V), the lasers sampled at 1 kHz with 1 um noise; identification starts from config/rig.yaml. Preview
is then designed on config/rig.yaml with the identified overlay and simulated on the truth (1 um noise) for
three loads, 0.261 kg at 0.6 m/s, 0.371 kg at 0.3 m/s and 0.509 kg at 0.3 m/s.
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
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import LIMITED
from movingmass_ros.core.simulate import simulate
from movingmass_ros.truth import truth_config

SPREAD = {'beam.flexural_rigidity_n_m2': (0.9, 1.1), 'beam.damping_ratio': (0.5, 2.0),
          'shaker.force_constant': (0.4, 3.0), 'shaker.pole_rad_s': (0.7, 1.3), 'shaker.stiffness_n_m': (0.8, 1.2)}
TARGETS = 'first frequency 0.5 %, second and third 2 %, first zeta 20 %, static gain 5 %, alpha within 3 sigma'
LOADS = ((0.261, 0.6), (0.371, 0.3), (0.509, 0.3))
DESIGN_TARGETS = ('0.25 m <= 10 %, every sensor <= 25 %, the beam <= 35 % of no control, |u| <= 3.2 V; a load '
                  'the identified shaker is too weak for (its plan kept inside the limit): <= 100 %')


def designed(cfg: params.RigConfig, truth: params.RigConfig, found: idf.Identified, seed: int) -> dict[str, object]:
    """Preview designed on the identified model, run on the truth: the worst of LOADS in % of no control."""
    model = cfg.updated(found.parameters)
    design = PreviewDesign(model)
    worst = {'0.25': 0.0, 'sensor': 0.0, 'beam': 0.0, 'u': 0.0}
    met, weak = True, []
    for mass, speed in LOADS:
        scenario = Scenario.single(model, mass, speed)
        ctl = simulate(model, scenario, 'preview', preview=design, truth=truth, noise_m=1e-6, seed=seed)
        none = simulate(model, scenario, 'none', truth=truth, noise_m=1e-6, seed=seed).metrics()
        m = ctl.metrics()
        rel = {x: 100 * v / none['peak_deflection_truth'][x] for x, v in m['peak_deflection_truth'].items()}
        beam = 100 * m['peak_deflection_beam'] / none['peak_deflection_beam']
        limited = any(r.startswith(LIMITED) for r in ctl.reasons)
        if limited:
            weak.append(f'{mass:g} kg')
        ok = max(max(rel.values()), beam) <= 100 if limited else (
            rel['0.25'] <= 10 and max(rel.values()) <= 25 and beam <= 35 and m['peak_voltage'] <= 3.2)
        met = met and ok
        worst = {'0.25': max(worst['0.25'], rel['0.25']), 'sensor': max(worst['sensor'], max(rel.values())),
                 'beam': max(worst['beam'], beam), 'u': max(worst['u'], m['peak_voltage'])}
    return {'design': worst, 'weak': weak, 'design_met': met}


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
    return {**designed(cfg, truth, found, seed), 'seed': seed,
            'f_true': f_true, 'f': found.frequencies_hz, 'err_f': err_f, 'z_true': z_true[0],
            'err_z': err_z, 'gain_true': gain, 'gain': found.static_gain_n_per_v, 'err_g': err_g,
            'alpha_true': sh.pole_rad_s, 'alpha': found.parameters['shaker.pole_rad_s'],
            'alpha_sigma': found.uncertainty['shaker.pole_rad_s'], 'z_alpha': z_alpha, 'residual': found.residual,
            'u_max': u_max, 'wall': wall, 'met': met}


def markdown(rows: list[dict[str, object]], command: str) -> str:
    met = sum(bool(r['met']) for r in rows)
    design_met = sum(bool(r['design_met']) for r in rows)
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
    lines += ['', '## Preview designed on the identified model, on the truth', '',
              f'**{design_met} of {len(rows)} truths meet every target** ({DESIGN_TARGETS}). The worst of the three '
              'loads, in % of no control:', '',
              '| seed | gamma beta / alpha truth (N/V) | 0.25 m | worst sensor | beam | max \\|u\\| (V) '
              '| too weak for |',
              '|---:|---:|---:|---:|---:|---:|---|']
    for r in rows:
        d = r['design']
        lines.append(f"| {r['seed']} | {r['gain_true']:.3f} | {d['0.25']:.1f} | {d['sensor']:.1f} | {d['beam']:.1f} | "
                     f"{d['u']:.2f} | {', '.join(r['weak']) or '-'} |")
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
        print(f'truth {seed}: identification {"met" if rows[-1]["met"] else "NOT met"}, design on it '
              f'{"met" if rows[-1]["design_met"] else "NOT met"}', file=sys.stderr, flush=True)
    text = markdown(rows, 'python bench/identify.py' + (f' --out {args.out}' if args.out else ''))
    if args.out:
        args.out.write_text(text)
    else:
        print(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
