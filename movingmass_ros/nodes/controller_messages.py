"""The controller's messages and the core's values: a command (``core.control.Command``) as a
``ShakerCommand``, the loop's statistics (``core.loop_stats``) as ``ControllerDiagnostics``; a
``LoadPassage`` as a ``core.control.Passage`` with its gates' check, a ``ModalState`` as a
``core.estimator.ModalEstimate``, and why a state or a sample does not fit the controller's model; the
controller's health for /diagnostics."""

from __future__ import annotations

import math

import numpy as np
from movingmass_interfaces.msg import (
    BeamDeflection,
    ControllerDiagnostics,
    LoadMass,
    LoadPassage,
    ModalState,
    ShakerCommand,
)
from std_msgs.msg import Header

from movingmass_ros.core.control import Command, Passage, passage_problem
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.health import ERROR, OK, WARN, Health
from movingmass_ros.core.loop_stats import LoopStats
from movingmass_ros.core.mass_id import MassEstimate
from movingmass_ros.nodes.common import seconds, to_time
from movingmass_ros.params import LightGateParams

MODE_CODES = {'none': ShakerCommand.MODE_NONE, 'ti': ShakerCommand.MODE_TI, 'tv': ShakerCommand.MODE_TV,
              'preview': ShakerCommand.MODE_PREVIEW, 'excite': ShakerCommand.MODE_EXCITE}


def command_msg(cmd: Command, header: Header, tick: int, requested_mode: str) -> ShakerCommand:
    """The command of ``tick``; ``requested_mode``: the operator's (``cmd.mode`` is the law that ran)."""
    out = ShakerCommand()
    out.header = header
    out.tick = tick
    out.voltage, out.voltage_unsaturated = cmd.voltage, cmd.voltage_unsaturated
    out.requested_mode, out.mode = MODE_CODES[requested_mode], MODE_CODES[cmd.mode]
    out.reason = cmd.reason
    out.passage_id = cmd.passage_id
    out.schedule_mass, out.schedule_speed = cmd.schedule_mass_kg, cmd.schedule_speed_m_s
    out.load_position = cmd.load_position_m
    out.gain = cmd.gain.tolist()
    out.stale = cmd.stale
    return out


def diagnostics_msg(stats: LoopStats, now_s: float, refused: int, recorder_fault: str,
                    failed_callbacks: int) -> ControllerDiagnostics:
    """The diagnostics of the window that ends at ``now_s`` (it starts the next window): ``refused`` messages
    so far, the recorder's fault ('' if none) and the callbacks that failed so far, as faults."""
    faults = [recorder_fault] if recorder_fault else []
    if failed_callbacks:
        faults.append(f'{failed_callbacks} callbacks failed (0 V commanded for their ticks)')
    window = stats.take_window(now_s)
    msg = ControllerDiagnostics()
    msg.ticks, msg.missed_deadlines, msg.invalid_state_ticks = stats.ticks, stats.missed, stats.invalid
    msg.window = window.window_s
    msg.period_mean, msg.period_min, msg.period_max, msg.period_std = (
        window.period_mean, window.period_min, window.period_max, window.period_std)
    msg.compute_time_mean, msg.compute_time_p99, msg.compute_time_max = (
        window.compute_mean, window.compute_p99, window.compute_max)
    msg.refused_messages = refused
    msg.faults = list(faults)
    return msg


def passage_of_msg(msg: LoadPassage, default_mass_kg: float, length_m: float) -> Passage:
    """The passage a valid announcement gives (a NaN mass is unknown: ``default_mass_kg``; inf is refused).

    Raises:
        ValueError: the passage's values are impossible (named).
    """
    mass = default_mass_kg if math.isnan(msg.mass) else msg.mass
    return Passage(msg.passage_id, seconds(msg.entry_stamp), msg.speed, mass, length_m)


def gates_problem(msg: LoadPassage, passage: Passage, now_s: float, started_s: float,
                  gates: LightGateParams) -> str:
    """Why the gates' announcement of ``passage`` is not to be believed ('' if it is): ``passage_problem``
    on its stamps."""
    return passage_problem(passage, seconds(msg.gate_first_stamp), seconds(msg.gate_second_stamp),
                           msg.traverse_time, seconds(msg.header.stamp), now_s, started_s, gates)


def estimate_of_msg(msg: ModalState) -> ModalEstimate:
    """The estimator's modal state as the law takes it."""
    return ModalEstimate(np.array(msg.q, dtype=float), np.array(msg.q_dot, dtype=float), msg.valid,
                         tuple(msg.sensor_index), msg.status)


def state_malformed(msg: ModalState, n_modes: int, n_sensors: int) -> str:
    """Why a modal state does not fit a model of ``n_modes`` modes and ``n_sensors`` sensors ('' if it does)."""
    if len(msg.q) != n_modes or len(msg.q_dot) != n_modes:
        return f'{len(msg.q)} q and {len(msg.q_dot)} q_dot values (the model has {n_modes} modes)'
    if any(i >= n_sensors for i in msg.sensor_index):
        return f'sensor index {max(msg.sensor_index)} (there are {n_sensors} sensors)'
    return ''


def sample_malformed(msg: BeamDeflection, n_sensors: int) -> str:
    """Why a deflection sample does not fit ``n_sensors`` sensors ('' if it does)."""
    n = len(msg.deflection)
    return '' if len(msg.valid) == n == n_sensors else (
        f'{n} deflections and {len(msg.valid)} validity flags ({n_sensors} sensors)')


def mass_msg(est: MassEstimate) -> LoadMass:
    """An identified mass as /load/mass carries it, stamped with the tick it was decided at."""
    out = LoadMass(passage_id=est.passage_id, mass=est.mass_kg, source='identified')
    out.header.stamp = to_time(est.t_s)
    return out


def health(mode: str, stats: LoopStats, last: ShakerCommand | None, worker: str, refused: int, recorder_fault: str,
           missed_now: int) -> Health:
    """The controller's health: ERROR while the recorder fails or no state comes (stale commands), WARN for
    deadlines missed since the last report (``missed_now``), with the mode, the loop's counts and the plan
    worker's state (``worker``)."""
    values = {'mode': mode, 'ticks': str(stats.ticks), 'missed deadlines': str(stats.missed),
              'invalid state ticks': str(stats.invalid), 'plan worker': worker, 'refused messages': str(refused)}
    if recorder_fault:
        return Health(ERROR, recorder_fault, values)
    if last is not None and last.stale:
        return Health(ERROR, f'{last.reason}: commanding {last.voltage:.2f} V', values)
    if missed_now:
        return Health(WARN, f'{missed_now} deadlines missed in the last second', values)
    return Health(OK, f'{mode}: ' + ('commanding' if last is not None else 'no state yet'), values)
