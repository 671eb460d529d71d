"""light_gate: gate pulses -> load passages (speed, predicted entry and exit, t_f, mass).

Backends: ``topic`` (/gate/pulse, from sim_plant) and ``nidaqmx`` (a counter timing gate 1 ->
gate 2). Every accepted or rejected pair is published on /load/passage (transient local, so a
late subscriber still gets it) and rejections are logged with their reason. The mass of the next
load comes from /load/mass (a scale, an identifier, the operator, or the simulation).

Pulses are taken only from the simulated plant (authenticated, ``movingmass_ros.auth``) and in time
order per gate; a resent tick repeats a pulse with its stamp, so a repeat is a pulse already seen with
the same gate, sequence number and stamp (a stray pulse cannot make the real one a "repeat"). A mass
that is not finite and positive is refused. Refusals are counted and logged.
"""

from __future__ import annotations

import math
from typing import Any

from movingmass_interfaces.msg import GatePulse, LoadMass, LoadPassage

from movingmass_ros.core.gates import GateEvent, PassageDetector
from movingmass_ros.core.health import OK, Health
from movingmass_ros.errors import DeviceError
from movingmass_ros.io.daq import NidaqmxGates
from movingmass_ros.nodes.base import ManagedRigNode
from movingmass_ros.nodes.common import (
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    PASSAGE,
    STREAM_QOS,
    now_s,
    run,
    seconds,
    stamp_ns,
    to_time,
)
from movingmass_ros.nodes.intake import Intake
from movingmass_ros.nodes.readiness import InputWatch

_MAX_LEAD_S = 0.1  # a pulse stamped further ahead of the node's clock is refused (lockstep: /clock may lag a tick)
_POLL_S = 0.005  # how often the pending gate-1 pulse is checked for its timeout (and the DAQ polled)


def passage_msg(event: GateEvent, mass_kg: float) -> LoadPassage:
    """The /load/passage message of a gate event (unsigned): stamped with the time it was decided; a passage
    carries its predicted entry and exit and ``mass_kg`` (NaN: unknown), a rejection its reason."""
    msg = LoadPassage()
    msg.header.stamp = to_time(event.decided_s)
    msg.passage_id, msg.valid, msg.reason = event.passage_id, event.valid, event.reason
    if math.isfinite(event.t_first_s):
        msg.gate_first_stamp = to_time(event.t_first_s)
    if math.isfinite(event.t_second_s):
        msg.gate_second_stamp = to_time(event.t_second_s)
    msg.speed = event.speed_m_s
    msg.mass = mass_kg if event.valid else math.nan
    if event.valid:
        msg.entry_stamp = to_time(event.entry_s)
        msg.exit_stamp = to_time(event.entry_s + event.traverse_s)
        msg.traverse_time = event.traverse_s
    else:
        msg.traverse_time = math.nan
    return msg


class LightGateNode(ManagedRigNode):
    """The ``light_gate`` node (the module docstring says what it does)."""

    NODE_NAME = 'light_gate'

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg, settings = self.cfg, self.settings
        self.detector = PassageDetector.from_config(cfg)
        self.next_mass = math.nan
        self.seen: set[tuple[int, int, int]] = set()
        self.rejected = 0
        self.last_event = ''
        self.pulse_intake = Intake(self, GATE_PULSE, self.auth, ('sim_plant',))
        self.mass_intake = Intake(self, MASS, self.auth, ('sim_plant', 'controller', 'series'))
        self.pub = self.create_publisher(LoadPassage, PASSAGE, EVENT_QOS)
        inputs = {MASS: self.create_subscription(LoadMass, MASS, self.failures.wrap(self.on_mass), EVENT_QOS)}
        self.device: NidaqmxGates | None = None          # opened by configure (nidaqmx backend)
        if settings['backend'] == 'topic':
            inputs[GATE_PULSE] = self.create_subscription(GatePulse, GATE_PULSE, self.failures.wrap(self.on_pulse),
                                                          STREAM_QOS)
        self.create_timer(_POLL_S, self.on_poll)
        self.inputs = InputWatch(self, inputs, self.auth, {'active (lifecycle)': lambda: self.active})
        g = cfg.light_gates
        self.get_logger().info(f'backend {settings["backend"]}: gates {g.spacing_m:g} m apart, '
                               f'{g.distance_to_beam_m:g} m before the beam, {g.min_speed_m_s:g}-'
                               f'{g.max_speed_m_s:g} m/s')
        self.autostart()

    def open(self) -> str:
        if self.settings['backend'] == 'topic':
            return ''
        try:
            self.device = NidaqmxGates(self.settings['nidaqmx_counter'], tuple(self.settings['nidaqmx_terminals']),
                                       self.detector.timeout_s)
        except DeviceError as err:
            return str(err)
        return ''

    def stop(self) -> None:
        self.detector.pending = None                     # a half-seen pair is forgotten: no stale passage later

    def close_device(self) -> None:
        if self.device is not None:
            self.device.close()
            self.device = None

    def on_mass(self, msg: LoadMass) -> None:
        implausible = '' if math.isfinite(msg.mass) and msg.mass > 0.0 else \
            f'mass {msg.mass!r} kg from {msg.source or "?"}: expected a finite mass > 0'
        if not self.mass_intake.authentic(msg, implausible):    # an unsigned 5 kg would be planned for
            return
        if msg.passage_id == 0:
            self.next_mass = msg.mass

    def on_pulse(self, msg: GatePulse) -> None:
        if not self.active or not self.pulse_intake.authentic(msg):
            return
        t = seconds(msg.header.stamp)
        key = (msg.gate, msg.sequence, stamp_ns(msg.header.stamp))
        if key in self.seen:  # a resent tick repeats its pulses
            return
        if t - now_s(self) > _MAX_LEAD_S:
            self.pulse_intake.refuse(f'gate {msg.gate + 1} pulse stamped {t - now_s(self):.3g} s ahead of the clock')
            return
        if msg.gate in self.detector.last and t < self.detector.last[msg.gate]:
            self.pulse_intake.refuse(f'gate {msg.gate + 1} pulse at {t:.6f} s is older than the last one')
            return
        self.seen.add(key)
        self.publish_event(self.detector.pulse(msg.gate, t))

    def on_poll(self) -> None:
        if not self.active:
            return
        now = now_s(self)
        if self.device is not None:
            try:
                for gate, t in self.device.poll(now):
                    self.publish_event(self.detector.pulse(gate, t))
            except DeviceError as err:
                self.get_logger().error(str(err))
        self.publish_event(self.detector.poll(now))

    def publish_event(self, event: GateEvent | None) -> None:
        if event is None:
            return
        msg = passage_msg(event, self.next_mass)
        if event.valid:
            self.get_logger().info(f'passage {event.passage_id}: {event.speed_m_s:.4f} m/s, enters at '
                                   f'{event.entry_s:.4f} s, t_f {event.traverse_s:.4f} s, mass {msg.mass:g} kg')
            self.next_mass = math.nan
        else:
            self.get_logger().warning(f'rejected: {event.reason}')
        self.pub.publish(self.auth.sign(PASSAGE, msg))
        self.rejected += not event.valid
        self.last_event = (f'passage {event.passage_id} at {event.speed_m_s:.3f} m/s' if event.valid
                           else f'rejected: {event.reason}')

    def health(self) -> Health:
        """The passages announced and rejected, the last one."""
        return Health(OK, self.last_event or 'no passage yet', {
            'backend': self.settings['backend'], 'passages': str(self.detector.passages),
            'rejected': str(self.rejected), 'refused pulses': str(self.pulse_intake.refused)})

    def hardware_id(self) -> str:
        return ('topic /gate/pulse' if self.device is None else
                f'nidaqmx {self.settings["nidaqmx_counter"]} {"/".join(self.settings["nidaqmx_terminals"])}')

    def close(self) -> None:
        self.close_device()


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros light_gate``); the exit code."""
    return run(LightGateNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
