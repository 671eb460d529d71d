"""Arguments and outputs that several subcommands share."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from movingmass_ros import params
from movingmass_ros.core.design import Design
from movingmass_ros.core.plant import Scenario
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import RigConfig
from movingmass_ros.scenario import load_scenario
from movingmass_ros.truth import truth_config, truth_overlay


def positive(text: str) -> float:
    """argparse type of a value that must be a finite number > 0 (masses, speeds)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'{text} is not > 0')
    return value


def check_figure(path: str | None, option: str) -> None:
    """Before any work: a figure's file name (``option``'s value; None: no figure) must end in a format
    matplotlib writes (.png, .pdf, .svg, ...).

    Raises:
        ConfigError: another extension, or none.
    """
    if path is None:
        return
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    suffix = Path(path).suffix.lower().lstrip('.')
    if suffix not in formats:
        raise ConfigError(f'{option} {path}: unsupported figure format {("." + suffix) if suffix else "(none)"} '
                          f'(expected one of {", ".join("." + f for f in sorted(formats))})')


def add_load_arguments(parser: argparse.ArgumentParser) -> None:
    """--mass, --speed (one load) or --scenario (several)."""
    parser.add_argument('--mass', type=positive, metavar='KG', help='mass of the load, kg (or use --scenario)')
    parser.add_argument('--speed', type=positive, metavar='MPS', help='speed of the load, m/s')
    parser.add_argument('--scenario', metavar='FILE',
                        help='YAML scenario with several loads (format: movingmass_ros/scenario.py)')


def scenario_of(args: argparse.Namespace, cfg: RigConfig) -> Scenario:
    """The scenario of --mass/--speed or --scenario.

    Raises:
        ConfigError: both or neither given, or a bad scenario file.
    """
    if args.scenario:
        if args.mass is not None or args.speed is not None:
            raise ConfigError('give either --scenario or --mass and --speed')
        return load_scenario(args.scenario, cfg)
    if args.mass is None or args.speed is None:
        raise ConfigError('--mass and --speed are required (or --scenario)')
    return Scenario.single(cfg, args.mass, args.speed)


def excitation_scenario(args: argparse.Namespace, cfg: RigConfig) -> Scenario:
    """The scenario of an excitation run: the empty beam for ``controller.excitation_duration_s`` and 0.5 s after
    (a load only when --mass/--speed or --scenario give one)."""
    if args.scenario is None and args.mass is None and args.speed is None:
        return Scenario((), cfg.controller.excitation_duration_s + 0.5)
    return scenario_of(args, cfg)


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """--params FILE and --set NAME=VALUE (repeatable)."""
    parser.add_argument('--params', metavar='FILE', help='ROS 2 parameter file (default: config/rig.yaml)')
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help='override one parameter, e.g. --set controller.r_weight=1e-4 (repeatable)')


def add_joining_arguments(parser: argparse.ArgumentParser, awaited: str) -> None:
    """--clock and --timeout of a command that joins the running graph (``awaited``: what --timeout waits for)."""
    parser.add_argument('--clock', choices=('lockstep', 'realtime'), default='realtime',
                        help='realtime: the system clock (a rig; the default); lockstep: the graph\'s /clock')
    parser.add_argument('--timeout', type=positive, default=30.0, metavar='S',
                        help=f'how long to wait for {awaited} (default 30 s)')


def add_live_argument(parser: argparse.ArgumentParser) -> None:
    """--live [PORT]: the live view beside the simulated graph (movingmass_ros/nodes/live_view.py)."""
    default = params.node_settings('live_view', {})['port']
    parser.add_argument('--live', type=_port, nargs='?', const=default, metavar='PORT',
                        help=f'the live view for Foxglove on ws://127.0.0.1:PORT while it runs (default port '
                             f'{default}; open it with config/movingmass.layout.json)')


def live_settings(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The live view's node settings of --live (empty without it)."""
    return {'live_view': {'port': args.live}} if args.live is not None else {}


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a port number') from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f'{value} is not a port (0..65535; 0: a free one)')
    return value


def add_truth_arguments(parser: argparse.ArgumentParser) -> None:
    """--truth FILE and --truth-set NAME=VALUE (repeatable): the simulated rig's truth apart from the model."""
    parser.add_argument('--truth', metavar='FILE',
                        help='YAML of beam.*, shaker.*, sensors.* values the simulated plant uses instead of the '
                             'model\'s (movingmass_ros/truth.py; default: simulation.truth_file); the controller '
                             'designs on the model')
    parser.add_argument('--truth-set', metavar='NAME=VALUE', action='append', default=[],
                        help='one value of the truth, e.g. --truth-set shaker.force_constant=13.8 (repeatable)')


def truth_of(args: argparse.Namespace, cfg: RigConfig) -> dict[str, Any]:
    """The truth overlay of --truth/--truth-set (over ``simulation.truth_file``), checked against the parameter
    table before any work.

    Raises:
        ConfigError: a bad file, name or value.
    """
    overlay = truth_overlay(cfg, args.truth, args.truth_set)
    truth_config(cfg, overlay)
    return overlay


def add_controller_arguments(parser: argparse.ArgumentParser) -> None:
    """--states and --design, overriding controller.states and controller.design."""
    parser.add_argument('--states', metavar='LIST',
                        help='fed-back states, comma separated (q1,q2,q1dot) or "all" (default: controller.states)')
    parser.add_argument('--design', choices=('continuous', 'discrete'),
                        help='gain design for the sampled loop (default: controller.design)')


def add_gain_mass_argument(parser: argparse.ArgumentParser) -> None:
    """--gain-mass, overriding controller.gain_mass_kg."""
    parser.add_argument('--gain-mass', type=positive, metavar='KG',
                        help='time-varying law: the gain designed for this mass for every load, instead of the one '
                             'of its own mass (paper Figs 14-15; controller.gain_mass_kg)')


def load_config(args: argparse.Namespace) -> RigConfig:
    """The configuration from --params, --set, --states, --design and --gain-mass.

    Raises:
        ConfigError: a bad file or value.
    """
    overrides: dict[str, Any] = dict(params.parse_override(text) for text in args.set)
    if getattr(args, 'states', None):
        overrides['controller.states'] = [s.strip() for s in args.states.split(',') if s.strip()]
    if getattr(args, 'design', None):
        overrides['controller.design'] = args.design
    if getattr(args, 'gain_mass', None):
        overrides['controller.gain_mass_kg'] = args.gain_mass
    return params.load(args.params, overrides)


def effective_params(cfg: RigConfig) -> dict[str, Any]:
    """The model values a run used, under the names of the paper (SI units)."""
    d = Design(cfg)
    w = d.weights()
    sh = cfg.shaker
    return {
        'L': cfg.beam.length_m, 'rhoA': cfg.beam.mass_per_length_kg_m, 'EI': cfg.beam.flexural_rigidity_n_m2,
        'zeta': cfg.beam.damping_ratio, 'n_modes': cfg.controller.n_modes, 'n_modes_truth': cfg.simulation.n_modes,
        'x_sensors': list(cfg.sensors.positions_m), 'x_a': sh.position_m,
        'k_a': sh.stiffness_n_m if sh.powered else sh.passive_stiffness_n_m, 'c_a': sh.damping_n_s_m,
        'alpha': sh.pole_rad_s, 'beta': sh.input_gain, 'gamma': sh.force_constant,
        'Q': w.Q.tolist(), 'R': w.R, 'F': w.F.tolist(), 'dt': cfg.controller.period_s,
        'u_max': sh.voltage_limit_v, 't_after': cfg.simulation.t_after_s,
    }


def controller_info(cfg: RigConfig, gains: str | None = None) -> dict[str, Any]:
    """What the controller was: design, fed-back states, and the source of the time-varying gains."""
    mask = Design(cfg).mask
    names = params.state_names(cfg.controller.n_modes)
    fed_back = [name for name, used in zip(names, mask, strict=True) if used]
    info: dict[str, Any] = {'design': cfg.controller.design, 'states': fed_back}
    if gains is not None:
        info['gains'] = gains
    return info


def _plain(value: Any) -> Any:
    """numpy values to Python ones, NaN and inf to None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(obj: Any) -> str:
    """JSON with numpy values converted and NaN written as null."""
    return json.dumps(_plain(obj), indent=2, allow_nan=False)
