"""shaker_driver: shaker command -> output voltage, saturated at +-u_0, with a command watchdog.

Every command is answered at once with a /shaker/status; a watchdog at the control period checks the
command's age and, once it is older than ``watchdog_timeout_s``, ramps the output to 0 V over
``ramp_time_s`` and reports it. In real time the watchdog is a thread of its own on the steady clock
(``nodes.watchdog``), so it acts while a callback blocks the executor; in lockstep (``use_sim_time``)
it is a timer on sim time, which stands still while the loop does. A command that is already older than the
watchdog timeout when it arrives (its stamp, the sample it was computed from, against the node clock:
the rig's nodes share one machine's clock, or /clock) is history, e.g. the controller's latched
backlog that a restarted driver receives, or a loop running late: it is not applied, and its status
carries FAULT_LATE_COMMAND with the output left as it was. An unstamped command (stamp 0, e.g. from
``ros2 topic pub``) has no known age: it is applied, and its status reports the age as NaN. Backends:
``sim`` (the published status voltage is what sim_plant integrates) and ``nidaqmx`` (analog output).
A device error drives the output to 0 V and sets FAULT_BACKEND.

Only the controller's commands are applied: a command without the controller's authentication tag
(``movingmass_ros.auth``), one whose tick runs ahead of its stamp or whose stamp is ahead of the
clock (``core.admission``) is refused: not applied, not answered, counted in
ShakerStatus.refused_commands and logged. A late command is answered but its tick is not adopted.
No change of the system clock can hold a voltage (the steady clock); ``use_sim_time`` cannot change
while the node runs.

A managed node (``nodes.base.ManagedRigNode``): ``configure`` opens the output device at 0 V, ``activate``
applies commands, ``deactivate`` writes 0 V at once and keeps the device, ``cleanup`` closes it. While not
active every command is still answered, with 0 V and FAULT_INACTIVE (the controller then commands 0 V and
says why; the lockstep plant keeps stepping); the graph's readiness waits for the driver to be active.
"""

from __future__ import annotations

import contextlib
import math
import threading
from typing import Any

from movingmass_interfaces.msg import ShakerCommand, ShakerStatus
from rclpy.clock import Clock, ClockType

from movingmass_ros.auth import TAG_BYTES
from movingmass_ros.core.admission import TickSequence, Verdict
from movingmass_ros.core.health import ERROR, OK, WARN, Health
from movingmass_ros.core.shaker import FAULT_BACKEND, FAULT_SATURATED, Output, ShakerOutput
from movingmass_ros.errors import DeviceError
from movingmass_ros.io.daq import OUTPUTS
from movingmass_ros.nodes.base import ManagedRigNode
from movingmass_ros.nodes.common import (
    COMMAND,
    STATUS,
    STREAM_QOS,
    now_s,
    run,
    seconds,
)
from movingmass_ros.nodes.intake import Intake, command_bound
from movingmass_ros.nodes.readiness import InputWatch
from movingmass_ros.nodes.watchdog import WatchdogThread

_WATCHDOG = {ShakerStatus.WATCHDOG_OK: 'ok', ShakerStatus.WATCHDOG_RAMPING: 'ramping to 0 V',
             ShakerStatus.WATCHDOG_TRIPPED: 'tripped: 0 V'}
_MAX_LEAD_S = 0.1  # a command stamped further ahead of the node's clock is refused (lockstep: /clock may lag a tick)


class ShakerDriverNode(ManagedRigNode):
    """The ``shaker_driver`` node (the module docstring says what it does)."""

    NODE_NAME = 'shaker_driver'
    CONTROL_PATH = True       # SCHED_FIFO at scheduling.fifo_priority (runtime/realtime.py)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg, settings = self.cfg, self.settings
        limit = cfg.shaker.voltage_limit_v
        self.output = ShakerOutput(limit, settings['watchdog_timeout_s'], settings['ramp_time_s'])
        self.device: Any = None                     # opened by configure
        self.backend = settings['backend']
        self.ignored = 0                 # commands not applied: older than the watchdog timeout on arrival
        self.last_status: ShakerStatus | None = None
        self.saturated = 0               # statuses with the command clipped to the limit
        self.n_states = 2 * cfg.controller.n_modes + 1    # the gain's length: [q, q_dot, z]
        self.intake = Intake(self, COMMAND, self.auth, ('controller',), TickSequence(cfg.controller.period_s),
                             command_bound(cfg.controller.n_modes))
        self.lock = threading.Lock()     # the output, the device and the status: the executor's and the watchdog's
        # The watchdog's clock: sim time in lockstep (the plant pauses with the loop), else the steady clock.
        sim_time = self.get_parameter('use_sim_time').value
        self.watch_clock = self.get_clock() if sim_time else Clock(clock_type=ClockType.STEADY_TIME)
        self.pub = self.create_publisher(ShakerStatus, STATUS, STREAM_QOS)
        self.inputs = InputWatch(self, {COMMAND: self.create_subscription(ShakerCommand, COMMAND, self.intake.taken(
            ShakerCommand, self.failures.wrap(self.on_command, self.on_command_failed)), STREAM_QOS, raw=True)},
            self.auth, {'active (lifecycle)': lambda: self.active})
        self.watchdog: WatchdogThread | None = None
        if sim_time:
            self.create_timer(cfg.controller.period_s, self.on_timer, clock=self.watch_clock)
        else:
            self.watchdog = WatchdogThread(cfg.controller.period_s, self.failures.wrap(self.on_timer),
                                           f'{self.NODE_NAME}_watchdog')
            self.watchdog.start()
        self.get_logger().info(f'backend {self.backend}, limit +-{limit:g} V, watchdog '
                               f'{settings["watchdog_timeout_s"]:g} s')
        self.autostart()

    def open(self) -> str:
        try:
            with self.lock:
                self.device = OUTPUTS[self.backend](self.cfg.shaker.voltage_limit_v, self.settings['nidaqmx_channel'])
                self.device.write(0.0)
        except DeviceError as err:
            self.device = None
            return str(err)
        return ''

    def stop(self) -> None:
        with self.lock:
            self.apply(self.output.stop(), None, self.tick)

    def close_device(self) -> None:
        with self.lock:
            if self.device is not None:
                with contextlib.suppress(DeviceError):
                    self.device.write(0.0)
                self.device.close()
                self.device = None

    def _watch_s(self) -> float:
        return self.watch_clock.now().nanoseconds * 1e-9

    @property
    def tick(self) -> int:
        """The last command tick applied (0 before the first)."""
        sequence = self.intake.sequence
        return (sequence.tick or 0) if sequence is not None else 0

    def on_command(self, msg: ShakerCommand) -> None:
        with self.lock:
            self._command(msg)

    def _command(self, msg: ShakerCommand) -> None:
        now = now_s(self)
        stamped = msg.header.stamp.sec != 0 or msg.header.stamp.nanosec != 0
        age = now - seconds(msg.header.stamp) if stamped else math.nan
        if not self.intake.authentic(msg, self._malformed(msg)) or msg.tick < self.tick:
            return
        if age > self.output.timeout:      # history or a late loop: answered, not applied, its tick not adopted
            out = self.output.command(msg.voltage, self._watch_s(), age)
            self.ignored += 1
            self.get_logger().warning(f'command of tick {msg.tick} is {age:.3f} s old (watchdog '
                                      f'{self.output.timeout:g} s): not applied ({self.ignored} so far)',
                                      throttle_duration_sec=1.0)
            self.apply(out, msg, msg.tick)
            return
        # An unstamped command (ros2 topic pub) has no tick to check, and a stale one (the controller's 0 V
        # while no state comes) repeats the last state's tick with the time it was sent: both are applied
        # without their tick being adopted (a stale one after a late command would else pair an old tick
        # with a new stamp and make every real command look ahead of its stamp).
        if stamped and not msg.stale and self.intake.admit(msg, msg.tick, seconds(msg.header.stamp), now,
                                                           _MAX_LEAD_S) in (Verdict.OLD, Verdict.REFUSED):
            return
        if not self.active:                # answered (the loop and the lockstep plant go on), not applied
            self.apply(self.output.stop(), msg, msg.tick)
            return
        self.apply(self.output.command(msg.voltage, self._watch_s(), age), msg, msg.tick)

    def _malformed(self, msg: ShakerCommand) -> str:
        """Why a command cannot be the controller's ('' if it can): more gain values than the model has states,
        or a tag longer than a tag; judged before the tag is computed over it."""
        if len(msg.gain) > self.n_states or len(msg.auth) > TAG_BYTES:
            return (f'{len(msg.gain)} gain values and {len(msg.auth)} tag bytes (at most {self.n_states} and '
                    f'{TAG_BYTES})')
        return ''

    def on_command_failed(self, _reason: str, _msg: ShakerCommand) -> None:
        """A command that could not be handled: the output goes to 0 V at once (not after the watchdog)."""
        with self.lock:
            self.output.command(0.0, self._watch_s(), math.nan)
            self.apply(self.output.tick(self._watch_s()), None, self.tick)

    def on_timer(self) -> None:
        if not self.active:
            return                         # at 0 V since it stopped; commands are answered as they come
        with self.lock:
            out = self.output.tick(self._watch_s())
            if out.watchdog != 0:
                self.apply(out, None, self.tick)

    def apply(self, out: Output, cmd: ShakerCommand | None, tick: int) -> None:
        faults = out.faults
        voltage = out.voltage
        try:
            if self.device is not None:
                self.device.write(voltage)
        except DeviceError as err:
            self.get_logger().error(f'{err}: output forced to 0 V')
            voltage, faults = 0.0, faults | FAULT_BACKEND
            self.output.voltage = 0.0
        msg = ShakerStatus()
        if cmd is not None:
            msg.header = cmd.header
        else:
            msg.header.stamp = self.get_clock().now().to_msg()
        msg.tick = tick
        msg.voltage = voltage
        msg.commanded_voltage = self.output.command_v
        msg.command_age = out.command_age_s
        msg.watchdog = out.watchdog
        msg.faults = faults
        msg.backend = self.backend
        msg.refused_commands = self.intake.refused
        self.pub.publish(self.auth.sign(STATUS, msg))
        self.last_status = msg
        self.saturated += bool(faults & FAULT_SATURATED)

    def health(self) -> Health:
        """The output: its voltage, the watchdog, saturation, commands refused or not applied."""
        with self.lock:
            last = self.last_status
        values = {'backend': self.backend, 'voltage [V]': f'{last.voltage:+.3f}' if last else '0.000',
                  'watchdog': _WATCHDOG[last.watchdog] if last else 'no command yet',
                  'saturated statuses': str(self.saturated), 'late commands not applied': str(self.ignored),
                  'refused commands': str(self.intake.refused)}
        if last is not None and last.faults & FAULT_BACKEND:
            return Health(ERROR, 'the output device failed: 0 V', values)
        if not self.active:
            return Health(WARN, 'not active (lifecycle): 0 V, commands answered and not applied', values)
        if last is not None and last.watchdog != ShakerStatus.WATCHDOG_OK:
            return Health(WARN, f'no fresh command: {values["watchdog"]}', values)
        return Health(OK, 'commands applied' if last else 'idle at 0 V: no command yet', values)

    def hardware_id(self) -> str:
        return self.backend if self.backend == 'sim' else f'nidaqmx {self.settings["nidaqmx_channel"]}'

    def close(self) -> None:
        self._stop_watchdog()
        self.close_device()

    def destroy_node(self) -> None:
        self._stop_watchdog()
        super().destroy_node()

    def _stop_watchdog(self) -> None:
        if self.watchdog is not None:
            self.watchdog.stop()


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros shaker_driver``); the exit code."""
    return run(ShakerDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
