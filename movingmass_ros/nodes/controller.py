"""controller: modal state + announced passages -> shaker command, every tick (paper 5.2-5.3).

Modes none / ti / tv / preview / excite (``controller.mode``, changeable at run time), decided by
``core.control_loop``: ti/tv on the modal states (gain schedule built at start or read from
``schedule_cache``), preview on the samples (plans from a worker process, ``runtime.plan_worker``), excite
from its start. Each passage's mass is identified and published on /load/mass. A repeated tick gets the
same command again; a state older than ``max_state_age_s`` none; no state for ``stale_after_s``: 0 V every
period (preview: held, then ramped down). Only authenticated messages of the right nodes are taken
(``nodes.intake``); a callback that fails commands 0 V for its tick. Diagnostics every
``diagnostics_period_s``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from movingmass_interfaces.msg import (
    BeamDeflection,
    ControllerDiagnostics,
    LoadMass,
    LoadPassage,
    ModalState,
    RecorderStatus,
    SeriesPlan,
    ShakerCommand,
    ShakerStatus,
)
from rclpy.parameter import Parameter
from std_msgs.msg import Header

from movingmass_ros.core.admission import TickSequence, Verdict
from movingmass_ros.core.control import Command
from movingmass_ros.core.control_loop import ControlLoop
from movingmass_ros.core.health import Health
from movingmass_ros.nodes import controller_messages as messages
from movingmass_ros.nodes.base import RigNode
from movingmass_ros.nodes.common import (
    COMMAND,
    DEFLECTION,
    DIAGNOSTICS,
    EVENT_QOS,
    MASS,
    MODAL_STATE,
    PASSAGE,
    PASSAGE_SOURCES,
    RECORDER_STATUS,
    SERIES,
    STATUS,
    STREAM_QOS,
    now_s,
    on_parameter_change,
    run,
    seconds,
)
from movingmass_ros.nodes.estimator import SAMPLE_SOURCES
from movingmass_ros.nodes.intake import Intake, sample_bound
from movingmass_ros.nodes.readiness import InputWatch
from movingmass_ros.nodes.series_plan import SOURCES, plan_of_msg
from movingmass_ros.runtime import schedule_cache
from movingmass_ros.runtime.plan_worker import OnDemandWorker
from movingmass_ros.series import SeriesCursor

_MAX_LEAD_S = 0.1         # a state stamped further ahead of the node clock is refused (/clock may lag a tick)


class ControllerNode(RigNode):
    """The ``controller`` node (the module docstring says what it does)."""

    NODE_NAME = 'controller'
    CONTROL_PATH = True       # SCHED_FIFO at scheduling.fifo_priority (runtime/realtime.py)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg, settings, ctl = self.cfg, self.settings, self.cfg.controller
        schedule, what = schedule_cache.controller_schedule(cfg, settings['schedule_cache'])
        self.get_logger().info(what)
        self.worker = OnDemandWorker(cfg, self.get_parameter('scheduling.fifo_priority').value)
        self.loop = ControlLoop(cfg, schedule, self.worker.get, stale_after_s=settings['stale_after_s'],
                                deadline_s=settings['deadline_s'],
                                lockstep=bool(self.get_parameter('use_sim_time').value),
                                set_mode=self._set_mode, say=self.say, publish_mass=lambda est: self.mass_pub.publish(
                                    self.auth.sign(MASS, messages.mass_msg(est))))
        self.last: ShakerCommand | None = None       # the last command sent (sent again for a repeated tick)
        self.recorder_fault = ''
        self.last_stale_mode = ''                    # of the last stale command (a change is logged)
        self.missed_reported = 0
        self.started_s = now_s(self)
        self.n_sensors = len(cfg.sensors.positions_m)
        self.state_intake = Intake(self, MODAL_STATE, self.auth, ('estimator',), TickSequence(ctl.period_s))
        self.passage_intake = Intake(self, PASSAGE, self.auth, PASSAGE_SOURCES)
        self.sample_intake = Intake(self, DEFLECTION, self.auth, SAMPLE_SOURCES, TickSequence(ctl.period_s),
                                    sample_bound(self.n_sensors))
        self.status_intake = Intake(self, STATUS, self.auth, ('shaker_driver',))
        self.series_intake = Intake(self, SERIES, self.auth, SOURCES)
        self.recorder_intake = Intake(self, RECORDER_STATUS, self.auth, ('recorder',))
        self.pub = self.create_publisher(ShakerCommand, COMMAND, STREAM_QOS)
        self.diag_pub = self.create_publisher(ControllerDiagnostics, DIAGNOSTICS, STREAM_QOS)
        self.mass_pub = self.create_publisher(LoadMass, MASS, EVENT_QOS)
        wrap = self.failures.wrap
        self.inputs = InputWatch(self, {
            MODAL_STATE: self.create_subscription(ModalState, MODAL_STATE, wrap(self.on_state, self.on_state_failed),
                                                  STREAM_QOS),
            PASSAGE: self.create_subscription(LoadPassage, PASSAGE, wrap(self.on_passage), EVENT_QOS),
            DEFLECTION: self.create_subscription(BeamDeflection, DEFLECTION, self.sample_intake.taken(
                BeamDeflection, wrap(self.on_sample, self.on_state_failed)), STREAM_QOS, raw=True)},
            self.auth, {'preview plan worker': lambda: self.worker.ready(self.get_logger().info),
                        'series plan': lambda: not settings['expect_series'] or self.loop.sup.series is not None})
        self.create_subscription(SeriesPlan, SERIES, wrap(self.on_series), EVENT_QOS)
        self.create_subscription(ShakerStatus, STATUS, wrap(self.on_status), STREAM_QOS)
        self.create_subscription(RecorderStatus, RECORDER_STATUS, wrap(self.on_recorder), STREAM_QOS)
        self.create_timer(settings['diagnostics_period_s'], self.publish_diagnostics)
        self.create_timer(ctl.period_s / 3, self.on_watch)    # a stop is seen within a third of a tick
        on_parameter_change(self, lambda name, value: self.say(self.loop.set_parameter(name, value)))

    @property
    def mode(self) -> str:
        """The mode that runs (``controller.mode`` from the tick after it was set)."""
        return self.loop.mode

    def _set_mode(self, mode: str) -> None:
        """Change controller.mode as `ros2 param set` does (the parameter says what runs)."""
        self.set_parameters([Parameter('controller.mode', Parameter.Type.STRING, mode)])

    def close(self) -> None:
        """Stop the plan worker."""
        self.worker.close()

    def on_passage(self, msg: LoadPassage) -> None:
        if not self.passage_intake.authentic(msg):
            return
        if not msg.valid:
            self.get_logger().warning(f'light gates: passage rejected: {msg.reason or "(no reason given)"}; the '
                                      'time base is not used')
            return
        try:
            passage = messages.passage_of_msg(msg, self.settings['default_mass_kg'], self.cfg.beam.length_m)
        except ValueError as err:
            self.passage_intake.refuse(str(err))
            return
        if refused := self.loop.offer(passage, seconds(msg.header.stamp), lambda: messages.gates_problem(
                msg, passage, now_s(self), self.started_s, self.cfg.light_gates)):
            self.passage_intake.refuse(refused)

    def on_series(self, msg: SeriesPlan) -> None:
        """A series plan: no control until its first passage; it starts again at its first step."""
        plan, why = plan_of_msg(msg, self.auth)
        if plan is None:
            self.series_intake.refuse(why)
            return
        self.loop.start_series(SeriesCursor(plan), len(plan.steps), any(s.control == 'preview' for s in plan.steps))

    def on_recorder(self, msg: RecorderStatus) -> None:
        if self.recorder_intake.authentic(msg):
            self.recorder_fault = '' if msg.ok else f'recorder: {msg.error}'

    def _new_tick(self, intake: Intake, msg: BeamDeflection | ModalState, malformed: str,
                  answers: bool) -> tuple[float, float] | None:
        """The stamp and the time now of a state or a sample that begins a new tick (None for any other); a
        repeat of the tick answered last gets its command again if this input ``answers`` in the mode."""
        t, now = seconds(msg.header.stamp), now_s(self)
        if now - t > self.settings['max_state_age_s']:
            return None                            # history from before this node started: too late to answer
        verdict = intake.admit(msg, msg.tick, t, now, _MAX_LEAD_S, malformed)
        if verdict is Verdict.REPEAT and answers and self.last is not None and self.last.tick == msg.tick:
            self.pub.publish(self.last)
        if verdict is not Verdict.NEW:
            return None
        self.loop.begin_tick(msg.tick, t)
        return t, now

    def on_sample(self, msg: BeamDeflection) -> None:
        """Preview mode: a deflection sample -> the command of its tick (the filter runs here). Other
        modes: kept for the mass identifier until the tick's modal state is answered."""
        started = time.perf_counter()
        malformed = messages.sample_malformed(msg, self.n_sensors)
        if (times := self._new_tick(self.sample_intake, msg, malformed, self.mode == 'preview')) is None:
            return
        w, valid = np.asarray(msg.deflection, dtype=float), list(msg.valid)
        if (cmd := self.loop.sample(msg.tick, *times, w, valid)) is not None:
            self.publish(cmd, msg.header, msg.tick, started)
            self.loop.learn(times[0], w, valid, cmd.voltage)

    def on_status(self, msg: ShakerStatus) -> None:
        """The voltage the shaker applied for the last command: the preview filter predicts with it, also when
        the driver did not apply the command (late: the watchdog's voltage), or it would wind the law up."""
        inactive = bool(msg.faults & ShakerStatus.FAULT_INACTIVE)
        if self.status_intake.authentic(msg) and (refused := self.loop.status(msg.tick, msg.voltage, inactive)):
            self.status_intake.refuse(refused)

    def on_state(self, msg: ModalState) -> None:
        if self.mode == 'preview' and not self.loop.leaves_preview(
                msg.tick, seconds(msg.header.stamp), lambda: not self.auth.problem(MODAL_STATE, msg)):
            return                                 # preview runs on the samples (on_sample)
        started = time.perf_counter()
        malformed = messages.state_malformed(msg, self.cfg.controller.n_modes, self.n_sensors)
        if (times := self._new_tick(self.state_intake, msg, malformed, True)) is None or self.mode == 'preview':
            return                                 # (preview from this tick on: its sample is answered)
        cmd = self.loop.state(msg.tick, *times, messages.estimate_of_msg(msg))
        self.publish(cmd, msg.header, msg.tick, started)
        self.loop.pair(msg.tick, voltage=cmd.voltage)

    def on_state_failed(self, reason: str, msg: ModalState) -> None:
        """A tick that could not be computed gets 0 V (in lockstep the plant waits for its answer)."""
        self.publish(self.loop.fail(reason), msg.header, msg.tick)

    def publish(self, cmd: Command, header: Header, tick: int, started: float | None = None) -> None:
        """Send ``cmd`` for ``tick``; ``started``: when its input came (perf_counter, s), for the loop's stats."""
        out = messages.command_msg(cmd, header, tick, self.mode)
        self.pub.publish(self.auth.sign(COMMAND, out))
        self.last = out
        self.loop.sent(tick, cmd, now_s(self))
        if started is not None:
            self.loop.stats.computed(time.perf_counter() - started, cmd.state_ok)

    def on_watch(self) -> None:
        """0 V while no state comes (once the first one came: before it, the shaker is idle anyway); in preview
        the last voltage held, then ramped to 0 V (``PreviewLaw.stale``)."""
        if self.last is None or (cmd := self.loop.stale(now_s(self))) is None:
            return
        first = not self.last.stale
        self.publish(cmd, Header(stamp=self.get_clock().now().to_msg()), self.last.tick)   # the plant does not step
        if first or cmd.mode != self.last_stale_mode:
            self.get_logger().warning(f'{cmd.reason} (last tick {self.last.tick}): commanding {cmd.voltage:.2f} V')
        self.last_stale_mode = cmd.mode

    def health(self) -> Health:
        """The mode, the loop's ticks and deadlines, the plan worker, the recorder's fault."""
        missed, self.missed_reported = self.loop.stats.missed - self.missed_reported, self.loop.stats.missed
        return messages.health(self.mode, self.loop.stats, self.last, self.worker.state(),
                               self.state_intake.refused + self.passage_intake.refused, self.recorder_fault, missed)

    def publish_diagnostics(self) -> None:
        refused = self.state_intake.refused + self.passage_intake.refused
        msg = messages.diagnostics_msg(self.loop.stats, now_s(self), refused, self.recorder_fault, self.failures.count)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros controller``); the exit code."""
    return run(ControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
