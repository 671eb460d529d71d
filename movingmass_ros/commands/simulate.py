"""`movingmass simulate`: one closed-loop run of the offline simulator."""

from __future__ import annotations

import argparse

from movingmass_ros.commands.common import (
    add_config_arguments,
    add_controller_arguments,
    add_load_arguments,
    controller_info,
    effective_params,
    load_config,
    scenario_of,
    to_json,
)
from movingmass_ros.core.simulate import CONTROLS, gains_for, simulate
from movingmass_ros.errors import ConfigError
from movingmass_ros.scenario import scenario_to_dict


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('simulate', help='simulate one passage (or a scenario) closed loop, offline',
                       description='Simulate the truth plant with the estimator and a controller, tick by tick at '
                                   'the control period, as the ROS nodes run. Prints peak deflections per sensor, '
                                   'peak voltage and control energy.')
    add_load_arguments(p)
    p.add_argument('--control', choices=CONTROLS, default='tv', help='controller (default: tv)')
    p.add_argument('--gains', choices=('exact', 'schedule'), default='exact',
                   help='time-varying gains designed for each load (exact, default) or the configured schedule '
                        'interpolated in mass and time-stretched to the speed (schedule, as the controller node)')
    add_controller_arguments(p)
    p.add_argument('--noise', type=float, metavar='M', help='sensor noise std, m (default: simulation.sensor_noise_m)')
    p.add_argument('--seed', type=int, help='noise seed (default: simulation.seed)')
    add_config_arguments(p)
    p.add_argument('--json', action='store_true', help='print one JSON object instead of the summary')
    p.add_argument('--plot', metavar='FILE.png', help='also plot deflection and voltage over time')
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args)
    scenario = scenario_of(args, cfg)
    if args.noise is not None and not args.noise >= 0:
        raise ConfigError(f'--noise {args.noise}: expected >= 0')
    schedule = gains_for(cfg, scenario.loads, args.gains)
    result = simulate(cfg, scenario, args.control, schedule=schedule, noise_m=args.noise, seed=args.seed)
    metrics = result.metrics()
    t_f = [cfg.beam.length_m / ld.speed_m_s for ld in scenario.loads]
    out = {'t_f': t_f[0] if len(t_f) == 1 else t_f, **metrics, 'control': args.control, 'fallbacks': result.reasons,
           'scenario': scenario_to_dict(scenario, cfg), 'params': effective_params(cfg),
           'controller': controller_info(cfg, args.gains)}
    if args.plot:
        from movingmass_ros.analysis.plots import plot_simulation

        plot_simulation(result, args.plot)
    if args.json:
        print(to_json(out))
        return 0
    period_ms = cfg.controller.period_s * 1e3
    print(f'{args.control}: {len(scenario.loads)} load(s), {metrics["ticks"]} ticks of {period_ms:g} ms')
    for key, label in (('peak_deflection', 'peak |w| (sampled)'),
                       ('peak_deflection_truth', 'peak |w| (between samples)')):
        print(f'  {label:28s} ' + '  '.join(f'{x} m: {v * 1e3:.4f} mm' for x, v in metrics[key].items()))
    print(f'  peak voltage {metrics["peak_voltage"]:.3f} V, control energy {metrics["control_energy"]:.4g} V^2 s, '
          f'saturated {metrics["saturation_time"]:.3f} s')
    return 0
