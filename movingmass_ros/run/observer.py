"""The run's observer: a node in the sim-run process that keeps what the graph exchanged and computes
the run's metrics from those messages (not from the simulator's internals)."""

from __future__ import annotations

import time
from collections import defaultdict
from typing import Any

import numpy as np
from movingmass_interfaces.msg import (
    BeamDeflection,
    ControllerDiagnostics,
    LoadPassage,
    RecorderStatus,
    ShakerCommand,
    ShakerStatus,
    SimStart,
)
from rclpy.context import Context
from rclpy.node import Node

from movingmass_ros.auth import Authenticator
from movingmass_ros.core.plant import Scenario
from movingmass_ros.nodes.common import (
    COMMAND,
    DEFLECTION,
    DIAGNOSTICS,
    EVENT_QOS,
    PASSAGE,
    RECORDER_STATUS,
    START,
    STATUS,
    STREAM_QOS,
    TRUTH,
    seconds,
)
from movingmass_ros.nodes.intake import bounded, command_bound, sample_bound
from movingmass_ros.nodes.readiness import ReadinessBoard
from movingmass_ros.params import MODE_OF_CODE, RigConfig


class Observer(Node):
    """Subscribes the graph's periodic topics and passages; indexes them by tick.

    Without ``streams`` (a recorded run whose bags are its result) it does not take the samples and the
    commands: each would be one more reader of a message on the loop's path and one more callback a
    tick (a lockstep series ran 15 % faster without them). It then follows the run on the shaker's
    answers and the plant's noise-free samples, and its metrics are the tick counts.
    """

    def __init__(self, context: Context, cfg: RigConfig, auth: Authenticator | None = None,
                 streams: bool = True) -> None:
        super().__init__('sim_run_observer', context=context)
        self.auth = auth if auth is not None else Authenticator(None)   # the run's key (a hook that injects signs)
        self.deflection: dict[int, BeamDeflection] = {}
        self.command: dict[int, ShakerCommand] = {}
        self.applied: dict[int, float] = {}
        self.answered: set[int] = set()     # ticks whose command the shaker driver answered (applied or not)
        self.late_commands = 0              # of those, refused as older than the watchdog timeout
        self.passages: list[LoadPassage] = []
        self.diagnostics: list[ControllerDiagnostics] = []
        self.arrivals: dict[str, list[float]] = defaultdict(list)
        self.stamps: dict[str, list[float]] = defaultdict(list)
        self.streams = streams
        self.subs = [
            self.create_subscription(ShakerStatus, STATUS, self.on_status, STREAM_QOS),
            self.create_subscription(ControllerDiagnostics, DIAGNOSTICS, self.diagnostics.append, STREAM_QOS),
        ]
        # the streams raw, an oversized message dropped unread (as the nodes do): an injected fault must cost
        # the run's observer no more than the graph
        samples = sample_bound(len(cfg.sensors.positions_m))
        if streams:
            self.subs += [self.create_subscription(BeamDeflection, DEFLECTION, bounded(
                              BeamDeflection, samples, self.on_deflection), STREAM_QOS, raw=True),
                          self.create_subscription(ShakerCommand, COMMAND, bounded(
                              ShakerCommand, command_bound(cfg.controller.n_modes), self.on_command), STREAM_QOS,
                              raw=True)]
        self.create_subscription(LoadPassage, PASSAGE, self.on_passage, EVENT_QOS)
        self.plant_tick = -1                # the plant's last tick (its noise-free samples always come)
        self.plant_tick_at = 0.0
        self.create_subscription(BeamDeflection, TRUTH, bounded(BeamDeflection, samples, self.on_truth), STREAM_QOS,
                                 raw=True)
        self.recorder: RecorderStatus | None = None
        self.create_subscription(RecorderStatus, RECORDER_STATUS, self.on_recorder, STREAM_QOS)
        self.readiness = ReadinessBoard(self, self.auth)
        self.start_pub = self.create_publisher(SimStart, START, EVENT_QOS)

    def matched(self) -> bool:
        """Every stream the observer needs has its publisher matched."""
        return all(sub.get_publisher_count() >= 1 for sub in self.subs)

    def not_ready(self, names: list[str]) -> list[str]:
        """Of these nodes, those that have not reported every input matched ('node (waiting for ...)')."""
        return self.readiness.not_ready(names)

    def start(self) -> None:
        """Release the plant (latched, so the plant gets it whenever it matches)."""
        msg = SimStart()
        msg.header.stamp = self.get_clock().now().to_msg()
        self.start_pub.publish(self.auth.sign(START, msg))

    def on_recorder(self, msg: RecorderStatus) -> None:
        if not self.auth.problem(RECORDER_STATUS, msg):    # a forged status must not report a bag or an error
            self.recorder = msg

    def on_passage(self, msg: LoadPassage) -> None:
        if not self.auth.problem(PASSAGE, msg):
            self.passages.append(msg)

    def recording(self, bag_open: bool = True) -> bool:
        """The recorder reports (and has opened its bag, with ``bag_open``)."""
        return self.recorder is not None and (bool(self.recorder.bag_path) or not bag_open)

    def recorded_up_to(self, tick: int) -> bool:
        """The recorder has written every per-tick stream up to ``tick`` (or failed: nothing to wait for)."""
        return self.recorder is not None and (self.recorder.last_tick >= tick or not self.recorder.ok)

    def _arrived(self, topic: str, stamp: object) -> None:
        self.arrivals[topic].append(time.monotonic())
        self.stamps[topic].append(seconds(stamp))

    def on_deflection(self, msg: BeamDeflection) -> None:
        if self.auth.problem(DEFLECTION, msg):     # not the plant's (an injected fault): not the run's
            return
        if msg.tick not in self.deflection:
            self._arrived(DEFLECTION, msg.header.stamp)
        self.deflection[msg.tick] = msg

    def on_command(self, msg: ShakerCommand) -> None:
        if self.auth.problem(COMMAND, msg):        # not the controller's
            return
        if msg.tick not in self.command:   # the tick's answer (a repeat, or 0 V for want of a state, keeps it)
            self._arrived(COMMAND, msg.header.stamp)
            self.command[msg.tick] = msg

    def on_status(self, msg: ShakerStatus) -> None:
        if self.auth.problem(STATUS, msg):         # not the shaker driver's
            return
        if msg.tick not in self.answered:
            self.answered.add(msg.tick)
            self._arrived(STATUS, msg.header.stamp)
            self.late_commands += bool(msg.faults & ShakerStatus.FAULT_LATE_COMMAND)
        if msg.tick not in self.applied and msg.watchdog == ShakerStatus.WATCHDOG_OK:
            self.applied[msg.tick] = msg.voltage  # the answer to the tick's command: what the plant integrates

    def on_truth(self, msg: BeamDeflection) -> None:
        if self.auth.problem(TRUTH, msg):          # not the plant's: a forged tick must not end the run
            return
        if msg.tick > self.plant_tick:
            self.plant_tick, self.plant_tick_at = msg.tick, time.monotonic()

    def finished(self, n_ticks: int, linger_s: float = 1.0) -> bool:
        """The last tick was answered, or the plant has sent it ``linger_s`` ago (the answer is not
        coming: the sensors stopped, or a node was killed)."""
        if n_ticks - 1 in self.applied and (n_ticks - 1 in self.command or not self.streams):
            return True
        return self.plant_tick >= n_ticks - 1 and time.monotonic() - self.plant_tick_at > linger_s

    def _counts(self, n_ticks: int, commanded: int) -> dict[str, Any]:
        return {'missed_ticks': n_ticks - commanded, 'late_commands': self.late_commands,
                'faults': sorted({f for d in self.diagnostics for f in d.faults}),
                'missed_deadlines': max((d.missed_deadlines for d in self.diagnostics), default=0),
                'invalid_state_ticks': max((d.invalid_state_ticks for d in self.diagnostics), default=0)}

    def metrics(self, cfg: RigConfig, scenario: Scenario, n_ticks: int) -> dict[str, Any]:
        """The keys of `movingmass simulate`'s metrics, from the exchanged messages (without ``streams``:
        the tick counts only, a tick counted when the shaker driver answered it)."""
        if not self.streams:
            return {'ticks': len(self.answered), **self._counts(n_ticks, len(self.answered))}
        ticks = sorted(self.deflection)
        w = np.array([self.deflection[k].deflection for k in ticks], dtype=float)
        t = np.array([seconds(self.deflection[k].header.stamp) for k in ticks])
        t0 = t[0] - ticks[0] * cfg.controller.period_s if ticks else 0.0
        on = np.zeros(len(ticks), dtype=bool)
        for ld in scenario.loads:
            on |= (t - t0 >= ld.entry_s) & (t - t0 <= ld.exit_s(cfg.beam.length_m))
        pos = [f'{x:g}' for x in cfg.sensors.positions_m]
        u = np.array([self.applied.get(k, 0.0) for k in ticks])
        u_raw = np.array([self.command[k].voltage_unsaturated for k in ticks if k in self.command])
        T = cfg.controller.period_s
        peak = np.nanmax(np.abs(w), axis=0) if w.size else np.zeros(len(pos))
        peak_on = np.nanmax(np.abs(w[on]), axis=0) if on.any() else np.zeros(len(pos))
        return {
            'peak_deflection': dict(zip(pos, peak.tolist(), strict=True)),
            'peak_deflection_on_beam': dict(zip(pos, peak_on.tolist(), strict=True)),
            'peak_voltage': float(np.max(np.abs(u))) if u.size else 0.0,
            'control_energy': float(np.sum(u**2) * T),
            'saturation_time': float(np.sum(np.abs(u_raw) > cfg.shaker.voltage_limit_v) * T),
            'ticks': len(ticks),
            **self._counts(n_ticks, len(self.command)),
        }

    def trace(self) -> dict[str, list[Any]]:
        """Per tick: stamp (s), deflections (m), applied voltage (V), law, load position (m), the mass whose
        gain the time-varying law applied (kg), gain row."""
        ticks = sorted(set(self.deflection) & set(self.command))
        return {'tick': ticks, 't': [seconds(self.deflection[k].header.stamp) for k in ticks],
                'w': [list(self.deflection[k].deflection) for k in ticks],
                'u': [self.applied.get(k, 0.0) for k in ticks],
                'mode': [MODE_OF_CODE[self.command[k].mode] for k in ticks],
                'load_position': [self.command[k].load_position for k in ticks],
                'schedule_mass': [self.command[k].schedule_mass for k in ticks],
                'gain': [list(self.command[k].gain) for k in ticks]}

    def wall_s(self) -> float:
        """Wall time from the first sample (without ``streams``: answer) to the last answer the observer saw."""
        first = self.arrivals[DEFLECTION if self.streams else STATUS][:1]
        last = self.arrivals[STATUS][-1:]
        return last[0] - first[0] if first and last else 0.0

    def rates(self) -> dict[str, dict[str, float]]:
        """Mean period of each periodic topic, s: on the stamps, and on the arrivals (wall clock) as
        the slope of a straight-line fit, which a late first sample (history delivered in a burst
        after a slow match) does not bias."""
        out = {}
        for topic, arrivals in self.arrivals.items():
            stamps = self.stamps[topic]
            if len(arrivals) > 2:
                index = np.arange(len(arrivals))
                out[topic] = {'count': len(arrivals),
                              'mean_period_wall_s': float(np.polyfit(index, arrivals, 1)[0]),
                              'mean_period_stamp_s': float(np.polyfit(index, stamps, 1)[0])}
        return out
