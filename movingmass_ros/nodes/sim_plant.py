"""sim_plant: the stand-in for the rig. Truth model, laser readings, light-gate pulses, load masses.

Integrates the truth plant (``simulation.n_modes`` modes) over a scenario of loads with the voltage
the shaker driver applies (/shaker/status, authenticated), each tick's voltage from
``controller.delay_s`` after the tick's sample on (before that the previous one: the command's way
from sample to shaker), and publishes every tick: the sensor deflections with
the simulated sensors' offset, noise and resolution (/beam/deflection), the noise-free ones
(/sim/deflection_true), and the gate pulses and masses due by then (/gate/pulse, /load/mass); once a
tick is integrated, the lasers' samples within it at ``simulation.raw_rate_hz`` (/beam/deflection_raw).

Clock modes (``clock_mode``, paced by ``core.pacing``): ``lockstep`` publishes /clock = t_k and the
tick's messages, then advances once the shaker status of tick k and, for a tick with a gate-2 pulse, the
light gate's answer to it have come (a slow gate node would otherwise announce the load late, and the run
would depend on the machine's load); it resends a tick without its answers after ``resend_s`` and
advances it anyway after ``tick_timeout_s`` (a missed tick). Deterministic, as fast as the graph answers.
``realtime``: a wall-clock timer at the control period, the last applied voltage held; ticks a late timer
skipped are integrated and published at once, in order, and counted late.

The scenario's ``faults`` (core/faults.py) corrupt or withhold the published deflections and change
the light-gate pulses, as a misbehaving rig would.

It starts once the subscribers in ``expected_subscribers`` are matched (no sleeps), so the first
samples and gate pulses reach them, and, with ``wait_for_start``, once /sim/start arrives.

A managed node, as the rig's drivers are (``nodes.base.ManagedRigNode``): it starts only once active;
``deactivate`` stops its output (no sample, gate pulse, mass or /clock goes out; in real time the simulated
rig goes on moving, as a rig whose lasers are switched off; in lockstep its clock holds), ``activate`` resumes
it (lockstep: the tick held is sent again).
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
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.health import OK, WARN, Health
from movingmass_ros.core.pacing import Pace, Phase
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.sensors import SimulatedSensors
from movingmass_ros.core.sim_rig import RigEvents, load_windows, raw_deflection, raw_sample_times, subscriber_counts
from movingmass_ros.core.tare import Tare
from movingmass_ros.errors import ConfigError
from movingmass_ros.nodes.base import ManagedRigNode
from movingmass_ros.nodes.common import (
    DEFLECTION,
    EVENT_QOS,
    GATE_PULSE,
    MASS,
    PASSAGE,
    PASSAGE_SOURCES,
    RAW,
    START,
    STATUS,
    STREAM_QOS,
    TRUTH,
    now_s,
    run,
    stamp_ns,
    to_time,
)
from movingmass_ros.nodes.intake import Intake
from movingmass_ros.nodes.plant_messages import raw_msg, sample_msg
from movingmass_ros.nodes.readiness import ReadinessBoard
from movingmass_ros.runtime.maps_cache import cached_plant
from movingmass_ros.scenario import load_scenario
from movingmass_ros.truth import truth_config, truth_overlay

_WATCH_S = 0.01  # wall period of the lockstep watchdog and of the start check
_DELIVER_S = 5.0  # s a finished plant waits for its subscribers to acknowledge the last samples


def _or(value: float, default: float) -> float:
    """``value`` unless it is NaN (a setting left at its default)."""
    return default if math.isnan(value) else value


class SimPlantNode(ManagedRigNode):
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
        self.plant = cached_plant(truth_config(cfg, self.truth), scenario, settings['maps_cache'])
        self.sensors = SimulatedSensors.from_config(cfg)
        self.raw_times = raw_sample_times(cfg)              # within a tick, s
        self.raw_sensors = SimulatedSensors.from_config(cfg, seed=cfg.simulation.seed + 1)  # own: the ticks' as before
        self.positions = list(cfg.sensors.positions_m)
        self.period = cfg.controller.period_s
        self.events = RigEvents(cfg, scenario)
        self.tare = Tare(len(self.positions), max(1, round(settings['tare_s'] / self.period)), settings['tare_s'],
                         load_windows(cfg, scenario))     # the lasers' zero, moved by ~/tare
        self.lockstep = settings['clock_mode'] == 'lockstep'
        self.faults = scenario.faults
        if self.lockstep and self.faults.stops_samples:
            raise ConfigError('scenario faults: a sensor fault "stop" needs clock_mode realtime (in lockstep the '
                              'plant waits for the answer to every sample)')
        self.pace = Pace(self.lockstep, self.period, settings['resend_s'], settings['tick_timeout_s'])
        self.expected = subscriber_counts(settings['expected_subscribers'])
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
        self.passage_intake = Intake(self, PASSAGE, self.auth, PASSAGE_SOURCES)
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
        self.outbox: list[tuple[object, object]] = []
        self._slipped = 0                # missed and late ticks reported so far
        self.t0 = 0.0                    # ROS time of t = 0 (0 in lockstep, the start's wall time in real time)
        self.watch = self.create_timer(_WATCH_S, self.on_watch)
        self.create_service(Trigger, '~/tare', self.on_tare)
        self.get_logger().info(
            f'{settings["clock_mode"]}: {len(scenario.loads)} load(s), {self.plant.n_ticks} ticks of '
            f'{self.period * 1e3:g} ms, truth with {self.plant.model.n} modes'
            + (f', apart from the model in {self.truth}' if self.truth else '')
            + f' (maps in {time.monotonic() - started:.2f} s); waiting for {dict(self.expected)}')
        self.autostart()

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
        if not self.active:
            missing.append('its own activation (lifecycle)')
        return missing

    def on_start(self, msg: SimStart) -> None:
        if self.start_intake.authentic(msg):      # a stray start would run the plant before the graph is ready
            self.start_signal = True

    def on_watch(self) -> None:
        now = time.monotonic()
        if self.pace.phase is Phase.WAITING:
            missing = self._missing()
            if not missing:
                self.pace.phase = Phase.RUNNING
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
        if not self.active:          # lockstep: the clock holds while the output is stopped
            return
        what = self.pace.watch(now)
        if what == 'missed':
            self.get_logger().warning(f'tick {self.k}: no {self.pace.lacking()} in {self.pace.timeout:g} s: '
                                      f'missed, holding {self.voltage:+.3f} V')
            self.advance()
        elif what == 'resend':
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
        if self.pace.status(msg.tick, self.k):
            self.advance()

    def on_passage(self, msg: LoadPassage) -> None:
        """Lockstep: the light gate's answer to a gate pulse (stamped with the pulse's time)."""
        if self.passage_intake.authentic(msg) and self.pace.gate_answer(stamp_ns(msg.header.stamp)):
            self.advance()

    def on_realtime_tick(self) -> None:
        """Integrate and publish, in order, every tick that has come due by the wall clock (one, unless
        the timer came late)."""
        if self.pace.phase is not Phase.RUNNING:
            return
        ticks, late = self.pace.due(now_s(self) - self.t0, self.k)
        if late:
            self.get_logger().warning(f'timer {late * self.period * 1e3:.0f} ms late: ticks {self.k + 1}-'
                                      f'{self.k + late} published late ({self.pace.late} so far)',
                                      throttle_duration_sec=1.0)
        for _ in range(ticks):
            if self.pace.phase is Phase.RUNNING:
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
            self.pace.phase = Phase.DONE
            self.get_logger().info(f'scenario done: {self.plant.n_ticks} ticks, {self.pace.missed} missed, '
                                   f'{self.pace.late} late' + ('; exiting once the samples are delivered'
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
        answers: set[int] = set()
        if self.pub_clock is not None:
            out.append((self.pub_clock, Clock(clock=stamp)))
        for event in self.events.due(t):
            header = Header(stamp=to_time(self.t0 + event.t_s))
            if event.kind == 'mass':
                out.append((self.pub_mass, self.auth.sign(MASS, LoadMass(header=header, mass=event.mass_kg,
                                                                         source='sim'))))
                continue
            pulse = GatePulse(header=header, gate=event.gate, sequence=event.sequence)
            out.append((self.pub_gate, self.auth.sign(GATE_PULSE, pulse)))
            if event.gate == 1 and self.passage_sub is not None and self.passage_sub.get_publisher_count() > 0:
                answers.add(stamp_ns(header.stamp))
        w_true = self.plant.C_sensors @ self.x
        truth = sample_msg(stamp, self.k, self.positions, w_true, [True] * len(self.positions))
        out.append((self.pub_truth, self.auth.sign(TRUTH, truth)))
        w, valid, publish = self.faults.apply_sensors(t, self.sensors.read(w_true) - self.tare.offset)
        self.tare.take(w, np.asarray(valid) & publish)
        if publish:
            out.append((self.pub_w, self.auth.sign(DEFLECTION, sample_msg(stamp, self.k, self.positions, w, valid))))
        self.outbox = out
        self.pace.published(time.monotonic(), answers)
        self.send(out)

    def _raw(self) -> BeamDeflectionRaw:
        """The lasers' samples of tick k's interval: the truth at the raw rate with the sensors' noise and the
        scenario's sensor faults (an invalid sample NaN)."""
        t = self.plant.t[self.k] + self.raw_times
        w = raw_deflection(self.plant, self.k, self.x, self.voltage, self.voltage_before, t, self.raw_sensors,
                           self.faults) - self.tare.offset
        rate = 1.0 / (self.raw_times[1] - self.raw_times[0]) if self.raw_times.size > 1 else 1.0 / self.period
        return raw_msg(to_time(self.t0 + t[0]), self.k, self.positions, w, rate)

    def on_tare(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """~/tare: the simulated lasers' mean reading of the last tare_s becomes their zero, as the rig's
        sensor driver does; refused while a load is announced or on the beam."""
        response.success, response.message = self.tare.request(float(self.plant.t[min(self.k, self.plant.n_ticks - 1)]))
        self.say(('info' if response.success else 'warning', f'tare: {response.message}'))
        return response

    def health(self) -> Health:
        """The scenario's progress: its phase, the tick, missed (lockstep) and late (real time) ticks."""
        values = {'clock mode': self.settings['clock_mode'], 'phase': self.pace.phase.value, 'tick': str(self.k),
                  'ticks': str(self.plant.n_ticks), 'missed ticks': str(self.pace.missed),
                  'late ticks': str(self.pace.late)}
        slipped = self.pace.missed + self.pace.late - self._slipped
        self._slipped += slipped
        if slipped:
            return Health(WARN, f'{slipped} ticks missed or late in the last second', values)
        return Health(OK, f'{self.pace.phase.value} at tick {self.k} of {self.plant.n_ticks}', values)

    def hardware_id(self) -> str:
        return 'simulated rig'

    def send(self, out: list[tuple[Any, Any]]) -> None:
        """Publish a tick's messages (nothing while not active: the output is stopped)."""
        if not self.active:
            return
        for pub, msg in out:
            pub.publish(msg)
        self.pace.resent(time.monotonic())

    def start(self) -> None:
        """Activated: in lockstep the tick held while inactive goes out again (its answers are still due)."""
        if self.lockstep and self.pace.phase is Phase.RUNNING:
            self.send(self.outbox)


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros sim_plant``); the exit code."""
    return run(SimPlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
