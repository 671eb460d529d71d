"""The rig's first day at the rig: the graph is up (``ros2 launch movingmass_ros rig.launch.py``, the
recorder split by passage, the sensor driver publishing its raw samples); this sets the controller to
excite (as ``ros2 param set /controller controller.mode excite`` would), waits for the excitation to
play out and for its bag, identifies the beam and the shaker from it, tells the operator to roll the
ball with no control, checks the identified model against that passage (the model guard), and writes
the identified overlay and the full parameter file the graph is restarted with for preview.

The controller designs on its model when it starts, so preview on the identified model needs the graph
restarted with that parameter file: the command says so and prints the next commands, rather than
swapping a running controller's model.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
import yaml
from movingmass_interfaces.msg import ShakerCommand
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from movingmass_ros import params
from movingmass_ros.core import identify as idf
from movingmass_ros.core.plant import gate_lead_s
from movingmass_ros.nodes.common import COMMAND, STREAM_QOS
from movingmass_ros.params import RigConfig
from movingmass_ros.run.commission import Commissioning, passage_of, rest_of
from movingmass_ros.run.launcher import RunError
from movingmass_ros.run.rig_client import RigClient, joined, spin_until

CONTROLLER, RECORDER = 'controller', 'recorder'
EXCITE = params.MODES.index('excite')
SETTLE_TICKS = 10
"""Commands of mode excite past the signal's duration before the command sets no control: its last
ramp has reached 0 V and the beam has come to rest for the bag's end."""


class CommissionNode(RigClient):
    """Sets the controller's mode through its parameter service and counts the excitation's commands."""

    def __init__(self, cfg: RigConfig, context: rclpy.Context, sim_time: bool = False) -> None:
        super().__init__('commission', cfg, context, sim_time)
        self.parameter_clients = {name: AsyncParameterClient(self, name) for name in (CONTROLLER, RECORDER)}
        self.excite_commands = 0
        self.create_subscription(ShakerCommand, COMMAND, self.on_command, STREAM_QOS)

    def on_command(self, msg: ShakerCommand) -> None:
        if msg.requested_mode == EXCITE:
            self.excite_commands += 1

    def parameter(self, executor: Any, name: str, deadline: float, node: str = CONTROLLER) -> Any:
        """The running ``node``'s parameter ``name``."""
        future = self.parameter_clients[node].get_parameters([name])
        spin_until(executor, future.done, deadline, f'/{node} to answer get_parameters')
        return parameter_value_to_python(future.result().values[0])

    def set_mode(self, executor: Any, mode: str, deadline: float) -> None:
        """controller.mode := ``mode``, as `ros2 param set` does.

        Raises:
            RunError: the controller refused it (its reason).
        """
        mode_parameter = Parameter('controller.mode', Parameter.Type.STRING, mode)
        future = self.parameter_clients[CONTROLLER].set_parameters([mode_parameter])
        spin_until(executor, future.done, deadline, f'/{CONTROLLER} to answer set_parameters')
        result = future.result().results[0]
        if not result.successful:
            raise RunError(f'/{CONTROLLER} refused controller.mode {mode}: {result.reason}')


def run_rig_commission(cfg: RigConfig, out: Path, mass_kg: float, *, modes: int = 8,
                       say: Callable[[str], None] = print, timeout_s: float = 3600.0,
                       sim_time: bool = False) -> tuple[Commissioning, Path]:
    """Commission the rig whose graph is up (module docstring): the findings and the parameter file
    (the graph's parameters with the identified overlay) under ``out``. ``mass_kg``: the ball the operator
    rolls (the gates measure its speed only).

    Raises:
        RunError: the controller or the recorder is not there, a step timed out, the controller refused.
        BagError: the excitation's bag cannot be identified from (movingmass identify's reasons).
    """
    from movingmass_ros.analysis.identification import bag_spectra, overlay_yaml
    from movingmass_ros.analysis.model_fit import fit
    from movingmass_ros.analysis.replay import load_run

    started = time.monotonic()
    deadline = started + timeout_s
    try:
        with joined(lambda context: CommissionNode(cfg, context, sim_time)) as (node, executor):
            spin_until(executor, lambda: all(c.services_are_ready() for c in node.parameter_clients.values())
                       and node.recorder_seen, min(deadline, time.monotonic() + 30.0),
                       f'/{CONTROLLER}\'s and /{RECORDER}\'s parameter services and the recorder\'s status for '
                       '30 s: is the graph up in this ROS_DOMAIN_ID (and is this the rig\'s key)?')
            split = node.parameter(executor, 'split', deadline, RECORDER)
            if split != 'passage':
                raise RunError(f'/{RECORDER} splits by {split}: commissioning reads the excitation\'s and the '
                               'passage\'s bags, which it writes with split: passage (its section of the parameter '
                               'file)')
            duration = float(node.parameter(executor, 'controller.excitation_duration_s', deadline))
            period = float(node.parameter(executor, 'controller.period_s', deadline))
            node.since()
            say(f'excitation of the empty beam for {duration:g} s: keep the beam empty')
            node.set_mode(executor, 'excite', deadline)
            ticks = round(duration / period) + SETTLE_TICKS
            spin_until(executor, lambda: node.excite_commands >= ticks, deadline, f'{ticks} excitation commands')
            node.set_mode(executor, 'none', deadline)
            excitation = Path(node.bag_closed(executor, deadline))
            say(f'  recorded {excitation}; identification')
            recorded, spectra = bag_spectra(excitation)
            found = idf.identify(recorded, spectra, modes)
            model = recorded.updated(found.parameters)
            out.mkdir(parents=True, exist_ok=True)
            (out / 'identified.yaml').write_text(overlay_yaml(found))
            parameter_file = out / 'rig_identified.yaml'
            parameter_file.write_text(yaml.safe_dump(params.parameter_file(model), sort_keys=False))
            say(f'  static gain {found.static_gain_n_per_v:.4g} N/V, poles '
                + ', '.join(f'{f:.2f} Hz' for f in found.frequencies_hz))
            node.announce(mass_kg, 'commission')
            say(f'roll the {mass_kg:g} kg ball (no control)')
            node.next_accepted(executor, say, deadline)
            passive = load_run(node.bag_closed(executor, deadline))
            say(f'  recorded {passive.path}')
    except KeyboardInterrupt:
        raise RunError('commissioning stopped by the operator (Ctrl-C)') from None
    load = passive.passages[0][1]
    first_pulse = load.entry_s - gate_lead_s(model, load.speed_m_s) - passive.t[0]   # the beam at rest before
    fit_nrmse = float(max(fit(passive, model, 'none').nrmse.values()))
    limit = model.controller.preview_model_nrmse
    done = Commissioning(rest_of(passive, first_pulse), found, {}, fit_nrmse, limit, '')
    done.passages.append(passage_of(passive, 'none'))
    if fit_nrmse > limit:
        done.refused = (f'the identified model fits the no-control passage with NRMSE {fit_nrmse:.3f} '
                        f'(worst sensor), worse than controller.preview_model_nrmse {limit:g}: no preview designed')
    done.wall_s = time.monotonic() - started
    return done, parameter_file
