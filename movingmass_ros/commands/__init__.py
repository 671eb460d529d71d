"""Subcommands of the `movingmass` CLI: each module has ``add_parser(subparsers)`` and ``run(args)``.

``COMMANDS``: subcommand -> (its module here, its one-line summary). The summaries are here, not in the
modules, so that `movingmass --help` lists the subcommands without importing them (numpy, scipy,
matplotlib, rclpy and the bag code: 3 s); a module is imported only when its subcommand runs.
"""

from __future__ import annotations

COMMANDS: dict[str, tuple[str, str]] = {
    'simulate': ('simulate', 'simulate one passage (or a scenario) closed loop, offline'),
    'table': ('table', "recompute the paper's Tables 1-2 (relative peak deflection)"),
    'gains': ('gains', 'time-varying LQR gains k(t) of a passage (paper Fig. 8)'),
    'stability': ('stability', 'closed-loop poles along a passage, and where the loop goes unstable'),
    'sim-run': ('sim_run', 'run the simulated rig as a ROS 2 graph (sim_plant and the nodes)'),
    'replay': ('replay', 're-run estimator and controller on a bag and compare with what was recorded; '
                         '--simulate: the model against the measurement'),
    'report': ('report', 'a Markdown + PNG report over bags (deflection, voltage, gains, poles, table)'),
    'play': ('play', 'publish a bag back onto its topics (with /clock), like ros2 bag play'),
    'bag': ('bag', 'inspect a bag, or recover one whose recorder was killed'),
    'faults': ('faults', 'inject every fault into the real graph and measure what the loop did'),
    'params': ('params_cmd', 'list every parameter (Markdown), or check a parameter file'),
    'sweep': ('sweep', 'many offline passages over a grid: loads, controllers, beliefs, settings, seeds'),
    'export': ('export', 'recorded runs as CSV tables or MATLAB files'),
    'series': ('series', 'a series of passages in one graph: masses x speeds x controllers x repeats'),
    'identify': ('identify', 'identify the empty beam and the shaker from an excitation bag (sim-run --control '
                             'excite): poles, static gain, a parameter overlay'),
    'announce': ('announce', 'announce a passage to the running graph as the light gates would (a rig without '
                             'its gates)'),
    'check-sensors': ('check_sensors', "each laser's rest position, noise, valid fraction and rate on the running "
                                       'graph'),
    'layout': ('layout', 'the Foxglove layout of the rig (deflection, beam shape, voltage, law, passages, '
                         'diagnostics) for the live view and for bags'),
    'commission': ('commission', "the rig's first day: excite, identify, check the model against a passage, "
                                 'design preview on it (--sim: on the simulated rig, with a controlled passage)'),
}


def summary(name: str) -> str:
    """The one-line summary of subcommand ``name`` (its help in `movingmass --help`)."""
    return COMMANDS[name][1]


def markdown_table() -> str:
    """The subcommands and their summaries as a Markdown table (README's, kept current by a test)."""
    rows = [f'| `movingmass {name}` | {text} |' for name, (_module, text) in COMMANDS.items()]
    return '\n'.join(['| command | what it does |', '|---|---|', *rows]) + '\n'
