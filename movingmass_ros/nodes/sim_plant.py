"""sim_plant: the stand-in for the rig. Truth model, laser readings, light-gate pulses, load masses.

Integrates the truth plant (``simulation.n_modes`` modes) over a scenario of loads with the voltage
the shaker driver applies (/shaker/status, authenticated), each tick's voltage from
``controller.delay_s`` after the tick's sample on (before that the previous one: the command's way
from sample to shaker), and publishes every tick: the sensor deflections with
the simulated sensors' offset, noise and resolution (/beam/deflection), the noise-free ones
(/sim/deflection_true), and the gate pulses and masses due by then (/gate/pulse, /load/mass); once a
tick is integrated, the lasers' samples within it at ``simulation.raw_rate_hz`` (/beam/deflection_raw).

Clock modes (``clock_mode``):

- ``lockstep``: publishes /clock = t_k and the tick's messages, then advances one period only when
  the shaker status of tick k arrives and, for a tick with a gate-2 pulse, the light gate's answer to
  it on /load/passage (a passage or a rejection, decided at the pulse's stamp; when a light gate
  publishes there): a gate node slower than the loop would otherwise announce the load ticks late, and
  the run would depend on the machine's load (seen: a preview passage whose plan came after the entry,
  on a loaded machine). Without an answer it republishes the tick after ``resend_s``
  (wall time; /clock is best effort, the first messages may meet unmatched subscribers), and after
  ``tick_timeout_s`` advances anyway with the last voltage received (or without the gate's answer):
  a missed tick. Deterministic, and as fast as the graph answers.
- ``realtime``: a wall-clock timer at the control period, the last applied voltage held. The beam does
  not wait for a late timer (a busy machine): the ticks that have come due are integrated with the
  held voltage and published at once, in order, so no sample is lost and the stamps stay on the wall
  clock; such ticks are counted and logged as late.

The scenario's ``faults`` (core/faults.py) corrupt or withhold the published deflections and change
the light-gate pulses, as a misbehaving rig would.

It starts once the subscribers in ``expected_subscribers`` are matched (no sleeps), so the first
samples and gate pulses reach them, and, with ``wait_for_start``, once /sim/start arrives.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from movingmass_interfaces.msg import (
    BeamDeflection,
    BeamDeflectionRaw,
    GatePulse,
    LoadMass,
    LoadPassage,
    ShakerStatus,
    SimStart,
)
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.plant import SampledPlant, Scenario, gate_lead_s
from movingmass_ros.core.sensors import SimulatedSensors
from movingmass_ros.errors import ConfigError
from movingmass_ros.nodes.base import RigNode
from movingmass_ros.nodes.common import (
    DEFLECTION,
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    PASSAGE,
    RAW,
    START,
    STATUS,
    STREAM_QOS,
    TRUTH,
    run,
    stamp_ns,
    to_time,
)
from movingmass_ros.nodes.intake import Intake
from movingmass_ros.nodes.readiness import ReadinessBoard
from movingmass_ros.params import RigConfig
from movingmass_ros.scenario import load_scenario
from movingmass_ros.truth import truth_config, truth_overlay

_WATCH_S = 0.01  # wall period of the lockstep watchdog and of the start check
_DELIVER_S = 5.0  # s a finished plant waits for its subscribers to acknowledge the last samples


def _or(value: float, default: float) -> float:
    """``value`` unless it is NaN (a setting left at its default)."""
    return default if math.isnan(value) else value


def raw_sample_times(cfg: RigConfig) -> np.ndarray:
    """The raw samples' times within a tick (s from its start; none when ``simulation.raw_rate_hz`` is 0).

    Raises:
        ConfigError: a rate that does not give a whole number of samples per tick.
    """
    rate, T = cfg.simulation.raw_rate_hz, cfg.controller.period_s
    if rate == 0.0:
        return np.zeros(0)
    n = round(rate * T)
    if n < 1 or abs(n - rate * T) > 1e-6:
        raise ConfigError(f'simulation.raw_rate_hz {rate:g} Hz: {rate * T:g} samples per {T * 1e3:g} ms tick '
                          '(expected a whole number)')
    return np.arange(n) / rate


def scenario_events(cfg: RigConfig, scenario: Scenario) -> list[tuple[float, str, int, float]]:
    """(time, kind, index, value) of the light-gate pulses ('gate', gate 0/1) and the masses ('mass',
    announced at the first pulse) of every load, in time order."""
    g = cfg.light_gates
    events = []
    for i, ld in enumerate(scenario.loads):
        first = ld.entry_s - gate_lead_s(cfg, ld.speed_m_s)
        second = ld.entry_s - g.distance_to_beam_m / ld.speed_m_s
        events += scenario.faults.apply_gates(
            i, [(first, 'mass', 0, ld.mass_kg), (first, 'gate', 0, 0.0), (second, 'gate', 1, 0.0)],
            g.spacing_m, ld.speed_m_s)
    return sorted(events, key=lambda e: (e[0], e[1] != 'mass'))


class SimPlantNode(RigNode):
    """The ``sim_plant`` node (the module docstring says what it does)."""

    NODE_NAME = 'sim_plant'
    CONTROL_PATH = True       # SCHED_FIFO at scheduling.fifo_priority (runtime/realtime.py)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg, settings = self.cfg, self.settings
        if self.get_parameter('use_sim_time').value:
            raise ConfigError('use_sim_time: sim_plant drives the clock and must run on the system clock')
        scenario = (load_scenario(settings['scenario_file'], cfg) if settings['scenario_file'] else
                    Scenario.single(cfg, _or(settings['mass_kg'], cfg.loads.masses_kg[0]),
                                    _or(settings['speed_m_s'], cfg.loads.speeds_m_s[0])))
        started = time.monotonic()
        self.truth = truth_overlay(cfg)          # the rig's truth apart from the model (simulation.truth_file)
        self.plant = SampledPlant(truth_config(cfg, self.truth), scenario)
        self.sensors = SimulatedSensors.from_config(cfg)
        self.raw_times = raw_sample_times(cfg)              # within a tick, s
        self.raw_sensors = SimulatedSensors.from_config(cfg, seed=cfg.simulation.seed + 1)  # own: the ticks' as before
        self.positions = list(cfg.sensors.positions_m)
        self.period = cfg.controller.period_s
        self.events = scenario_events(cfg, scenario)
        self.lockstep = settings['clock_mode'] == 'lockstep'
        self.faults = scenario.faults
        if self.lockstep and self.faults.stops_samples:
            raise ConfigError('scenario faults: a sensor fault "stop" needs clock_mode realtime (in lockstep the '
                              'plant waits for the answer to every sample)')
        self.resend, self.timeout = settings['resend_s'], settings['tick_timeout_s']
        self.expected = self._expected(settings['expected_subscribers'])
        self.start_timeout = settings['start_timeout_s']
        self.start_deadline = time.monotonic() + self.start_timeout

        self.pub_w = self.create_publisher(BeamDeflection, DEFLECTION, STREAM_QOS)
        self.pub_truth = self.create_publisher(BeamDeflection, TRUTH, STREAM_QOS)
        self.pub_gate = self.create_publisher(GatePulse, GATE_PULSE, STREAM_QOS)
        self.pub_mass = self.create_publisher(LoadMass, MASS, EVENT_QOS)
        self.pub_clock = self.create_publisher(Clock, '/clock', 10) if self.lockstep else None
        self.pub_raw = self.create_publisher(BeamDeflectionRaw, RAW, STREAM_QOS) if self.raw_times.size else None
        self.status_intake = Intake(self, STATUS, self.auth, ('shaker_driver',))
        self.status_tick = 0             # the tick of the last status integrated: older ones are refused
        self.status_sub = self.create_subscription(ShakerStatus, STATUS, self.on_status, STREAM_QOS)
        self.passage_intake = Intake(self, PASSAGE, self.auth, ('light_gate',))
        self.passage_sub = (self.create_subscription(LoadPassage, PASSAGE, self.on_passage, EVENT_QOS)
                            if self.lockstep else None)
        self.start_signal = not settings['wait_for_start']
        self.start_intake = Intake(self, START, self.auth, ('sim_run_observer',))
        if settings['wait_for_start']:
            self.create_subscription(SimStart, START, self.on_start, EVENT_QOS)
        self.wait_for_nodes = [name.strip() for name in settings['wait_for_nodes'].split(',') if name.strip()]
        # only the launches wait on it
        self.readiness = ReadinessBoard(self, self.auth) if self.wait_for_nodes else None
        self.exit_when_done = settings['exit_when_done']
        self.finished = False            # done and delivered, with exit_when_done: the process ends (common.run)

        self.k = 0                       # the tick being answered
        self.x: Array = np.zeros(self.plant.model.n_states)
        self.voltage = 0.0               # last applied voltage received
        self.voltage_before = 0.0        # the voltage the last tick integrated (held until t_k + delay)
        self.next_event = 0
        self.sequence = [0, 0]
        self.outbox: list[tuple[object, object]] = []
        self.sent_at = 0.0
        self.answered = False            # lockstep: the shaker status of tick k has come
        self.gate_answers: set[int] = set()   # lockstep: stamps (ns) of the tick's gate-2 pulses not answered yet
        self.last_sent = 0.0
        self.missed = 0                  # lockstep: ticks advanced without a shaker status
        self.late = 0                    # realtime: ticks published a period or more after their time
        self.t0 = 0.0                    # ROS time of t = 0 (0 in lockstep, the start's wall time in real time)
        self.state = 'waiting'
        self.watch = self.create_timer(_WATCH_S, self.on_watch)
        self.get_logger().info(
            f'{settings["clock_mode"]}: {len(scenario.loads)} load(s), {self.plant.n_ticks} ticks of '
            f'{self.period * 1e3:g} ms, truth with {self.plant.model.n} modes'
            + (f', apart from the model in {self.truth}' if self.truth else '')
            + f' (maps in {time.monotonic() - started:.2f} s); waiting for {dict(self.expected)}')

    def _expected(self, pairs: tuple[str, ...]) -> dict[str, int]:
        out = {}
        for pair in pairs:
            topic, _, count = pair.partition('=')
            if not topic.startswith('/') or not count.isdigit():
                raise ConfigError(f'sim_plant.expected_subscribers: {pair!r}: expected /topic=count')
            out[topic] = int(count)
        return out

    # ---- start ----------------------------------------------------------------------------

    def _missing(self) -> list[str]:
        """What the start still waits for: 'topic have/want' of the expected subscribers."""
        pubs = {DEFLECTION: self.pub_w, TRUTH: self.pub_truth, GATE_PULSE: self.pub_gate, MASS: self.pub_mass,
                '/clock': self.pub_clock}
        missing = []
        for topic, count in self.expected.items():
            pub = pubs.get(topic)
            have = pub.get_subscription_count() if pub is not None else self.count_subscribers(topic)
            if have < count:
                missing.append(f'{topic} {have}/{count} subscribers')
        if self.lockstep and self.status_sub.get_publisher_count() < 1:
            missing.append(f'{STATUS} publisher')
        if not self.start_signal:
            missing.append(f'a message on {START}')
        if self.readiness is not None:
            missing += [f'node {name} ready' for name in self.readiness.not_ready(self.wait_for_nodes)]
        return missing

    def on_start(self, msg: SimStart) -> None:
        if self.start_intake.authentic(msg):      # a stray start would run the plant before the graph is ready
            self.start_signal = True

    def on_watch(self) -> None:
        now = time.monotonic()
        if self.state == 'waiting':
            missing = self._missing()
            if not missing:
                self.state = 'running'
                if not self.lockstep:
                    self.t0 = self.get_clock().now().nanoseconds * 1e-9
                    self.watch.cancel()
                    self.create_timer(self.period, self.on_realtime_tick)
                self.publish_tick()
            elif now > self.start_deadline:
                self.get_logger().error(f'not started after {self.start_timeout:g} s: waiting for '
                                        + ', '.join(missing))
                self.start_deadline = now + self.start_timeout
            return
        if self.state != 'running' or not self.lockstep:
            return
        if now - self.sent_at > self.timeout:
            self.missed += 1
            lacking = 'shaker status' if not self.answered else f'light-gate answer to the gate-2 pulse on {PASSAGE}'
            self.get_logger().warning(f'tick {self.k}: no {lacking} in {self.timeout:g} s: missed, holding '
                                      f'{self.voltage:+.3f} V')
            self.advance()
        elif now - self.last_sent > self.resend:
            self.send(self.outbox)

    # ---- ticks ----------------------------------------------------------------------------

    def on_status(self, msg: ShakerStatus) -> None:
        # only the shaker driver's voltage is integrated, and only its latest: a genuine status copied off the
        # topic and sent again later (an older tick) would put an old voltage on the plant
        if not self.status_intake.authentic(msg):
            return
        if msg.tick < self.status_tick:
            self.status_intake.refuse(f'status of tick {msg.tick} after one of tick {self.status_tick}')
            return
        self.status_tick = msg.tick
        self.voltage = msg.voltage
        if self.lockstep and self.state == 'running' and msg.tick == self.k:
            self.answered = True
            self._advance_if_answered()

    def on_passage(self, msg: LoadPassage) -> None:
        """Lockstep: the light gate's answer to a gate pulse (stamped with the pulse's time)."""
        if self.passage_intake.authentic(msg):
            self.gate_answers.discard(stamp_ns(msg.header.stamp))
            self._advance_if_answered()

    def _advance_if_answered(self) -> None:
        if self.state == 'running' and self.answered and not self.gate_answers:
            self.advance()

    def on_realtime_tick(self) -> None:
        """Integrate and publish, in order, every tick that has come due by the wall clock (one, unless
        the timer came late)."""
        if self.state != 'running':
            return
        # The last tick whose time has come (floor: a tick is never published before its stamp; the timer
        # itself may fire a little early, then its one tick goes out).
        due = math.floor((self.get_clock().now().nanoseconds * 1e-9 - self.t0) / self.period)
        behind = due - (self.k + 1)
        if behind > 0:
            self.late += behind
            self.get_logger().warning(f'timer {behind * self.period * 1e3:.0f} ms late: ticks {self.k + 1}-'
                                      f'{self.k + behind} published late ({self.late} so far)',
                                      throttle_duration_sec=1.0)
        for _ in range(max(0, behind) + 1):
            if self.state == 'running':
                self.advance()

    def advance(self) -> None:
        """Integrate tick k with the voltage received (its raw samples out first), then publish tick k + 1 (or
        finish)."""
        if self.pub_raw is not None:
            self.pub_raw.publish(self._raw())
        self.x = self.plant.step(self.k, self.x, self.voltage, self.voltage_before)
        self.voltage_before = self.voltage      # with controller.delay_s the next tick starts on it
        self.k += 1
        if self.k >= self.plant.n_ticks:
            self.state = 'done'
            self.get_logger().info(f'scenario done: {self.plant.n_ticks} ticks, {self.missed} missed, '
                                   f'{self.late} late' + ('; exiting once the samples are delivered'
                                                          if self.exit_when_done else ''))
            if self.exit_when_done:
                self.deliver_deadline = time.monotonic() + _DELIVER_S
                self.create_timer(_WATCH_S, self.finish_when_delivered)
            return
        self.publish_tick()

    def finish_when_delivered(self) -> None:
        """Done: finish once every subscriber has acknowledged every sample (or after _DELIVER_S)."""
        pubs = [self.pub_w, self.pub_truth, self.pub_gate, self.pub_mass]
        if all(pub.wait_for_all_acked(Duration(seconds=0)) for pub in pubs):
            self.finished = True
        elif time.monotonic() > self.deliver_deadline:
            self.get_logger().warning(f'exiting with samples not acknowledged after {_DELIVER_S:g} s')
            self.finished = True

    def publish_tick(self) -> None:
        t = self.plant.t[self.k]
        stamp = to_time(self.t0 + t)
        out: list[tuple[object, object]] = []
        self.gate_answers = set()
        if self.pub_clock is not None:
            out.append((self.pub_clock, Clock(clock=stamp)))
        while self.next_event < len(self.events) and self.events[self.next_event][0] <= t + 1e-12:
            t_event, kind, index, value = self.events[self.next_event]
            self.next_event += 1
            if kind == 'mass':
                msg = LoadMass(passage_id=0, mass=value, source='sim')
                msg.header.stamp = to_time(self.t0 + t_event)
                out.append((self.pub_mass, self.auth.sign(MASS, msg)))
            else:
                self.sequence[index] += 1
                pulse = GatePulse(gate=index, sequence=self.sequence[index])
                pulse.header.stamp = to_time(self.t0 + t_event)
                out.append((self.pub_gate, self.auth.sign(GATE_PULSE, pulse)))
                if index == 1 and self.passage_sub is not None and self.passage_sub.get_publisher_count() > 0:
                    self.gate_answers.add(stamp_ns(pulse.header.stamp))
        w_true = self.plant.C_sensors @ self.x
        out.append((self.pub_truth, self.auth.sign(TRUTH, self._sample(stamp, w_true, [True] * len(self.positions)))))
        w, valid, publish = self.faults.apply_sensors(t, self.sensors.read(w_true))
        if publish:
            out.append((self.pub_w, self.auth.sign(DEFLECTION, self._sample(stamp, w, valid))))
        self.outbox = out
        self.answered = False
        self.sent_at = time.monotonic()
        self.send(out)

    def _sample(self, stamp: object, w: np.ndarray, valid: list[bool]) -> BeamDeflection:
        msg = BeamDeflection()
        msg.header.stamp = stamp
        msg.header.frame_id = 'beam'
        msg.tick = self.k
        msg.sensor_position = self.positions
        msg.deflection = w.tolist()
        msg.valid = valid
        msg.sample_count = [1] * len(self.positions)
        return msg

    def _raw(self) -> BeamDeflectionRaw:
        """The lasers' samples of tick k's interval: the truth at the raw rate with the sensors' noise and the
        scenario's sensor faults (an invalid sample NaN)."""
        t = self.plant.t[self.k] + self.raw_times
        states = self.plant.within_tick(self.k, self.x, self.voltage, self.voltage_before, t)
        w = np.array([self.raw_sensors.read(row) for row in states @ self.plant.C_sensors.T])
        if self.faults.sensors:            # a scenario without sensor faults costs the tick nothing here
            for i, (ti, row) in enumerate(zip(t, w, strict=True)):
                faulted, valid, _published = self.faults.apply_sensors(float(ti), row)
                w[i] = np.where(valid, faulted, np.nan)
        msg = BeamDeflectionRaw(tick=self.k, sample_rate_hz=1.0 / (self.raw_times[1] - self.raw_times[0])
                                if self.raw_times.size > 1 else 1.0 / self.period)
        msg.header.stamp = to_time(self.t0 + t[0])
        msg.header.frame_id = 'beam'
        msg.sensor_position = self.positions
        msg.deflection = w.ravel().tolist()
        return msg

    def send(self, out: list[tuple[Any, Any]]) -> None:
        for pub, msg in out:
            pub.publish(msg)
        self.last_sent = time.monotonic()


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros sim_plant``); the exit code."""
    return run(SimPlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
