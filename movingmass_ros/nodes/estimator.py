"""estimator: beam deflection -> modal state (paper eq. 14), every sample.

Subscribes /beam/deflection, publishes /beam/modal_state with the sample's stamp and tick. A sample
repeated with the same tick (the lockstep plant resends a tick that got no answer) is answered with
the same state again, without stepping the filter twice; a gap in the ticks (samples that never
came) is passed to the core, which bridges or restarts. A sample that is not authenticated, whose
arrays disagree in length, or whose tick runs ahead of its stamp (``core.admission``) is refused:
not used, counted in ModalState.refused_samples, logged. The estimator follows no clock (in lockstep
its states carry the samples' stamps), so stamps are checked against the stream itself.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from movingmass_interfaces.msg import BeamDeflection, ModalState

from movingmass_ros.core.admission import TickSequence, Verdict
from movingmass_ros.core.estimator import ModalEstimate, ModalEstimator
from movingmass_ros.core.health import WARN, Health, RateMeter, stream_level
from movingmass_ros.nodes.base import RigNode
from movingmass_ros.nodes.common import (
    DEFLECTION,
    MODAL_STATE,
    STREAM_QOS,
    run,
    seconds,
)
from movingmass_ros.nodes.intake import Intake, sample_bound
from movingmass_ros.nodes.readiness import InputWatch

SAMPLE_SOURCES = ('sim_plant', 'sensor_driver')


class EstimatorNode(RigNode):
    """The ``estimator`` node (the module docstring says what it does)."""

    NODE_NAME = 'estimator'
    CONTROL_PATH = True       # SCHED_FIFO at scheduling.fifo_priority (runtime/realtime.py)

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        cfg = self.cfg
        self.core = ModalEstimator.from_config(cfg)
        self.positions = np.array(cfg.sensors.positions_m)
        self.period = cfg.controller.period_s
        self.layout = tuple(cfg.sensors.positions_m)
        self.intake = Intake(self, DEFLECTION, self.auth, SAMPLE_SOURCES, TickSequence(cfg.controller.period_s),
                             sample_bound(self.positions.size))
        self.pub = self.create_publisher(ModalState, MODAL_STATE, STREAM_QOS)
        self.sub = self.create_subscription(BeamDeflection, DEFLECTION, self.intake.taken(
            BeamDeflection, self.failures.wrap(self.on_deflection)), STREAM_QOS, raw=True)
        self.inputs = InputWatch(self, {DEFLECTION: self.sub}, self.auth)
        self.last: ModalState | None = None
        self.samples = RateMeter()
        self.sample_s: float | None = None      # steady time of the last new sample
        self.get_logger().info(f'modal estimator for sensors at {list(cfg.sensors.positions_m)} m, '
                               f'cond(Psi) = {self.core.condition_number:.2f}, derivative filter settles in '
                               f'{self.core.settle_ticks} ticks')

    def on_deflection(self, msg: BeamDeflection) -> None:
        n = len(msg.deflection)
        malformed = '' if len(msg.valid) == n == len(msg.sensor_position) == self.positions.size else (
            f'{n} deflections, {len(msg.valid)} validity flags, {len(msg.sensor_position)} positions '
            f'({self.positions.size} sensors configured)')
        previous = self.intake.sequence.tick if self.intake.sequence is not None else None
        verdict = self.intake.admit(msg, msg.tick, seconds(msg.header.stamp), problem=malformed)
        if verdict is Verdict.REPEAT and self.last is not None:
            self.pub.publish(self.last)
        if verdict is not Verdict.NEW:
            return
        self.samples.count += 1
        self.sample_s = time.monotonic()
        if tuple(msg.sensor_position) != self.layout and (   # exact match (the usual case): 1 us, allclose 18
                n != self.positions.size or not np.allclose(msg.sensor_position, self.positions)):
            est = ModalEstimate(np.full(self.core.n, np.nan), np.full(self.core.n, np.nan), False, (),
                                f'sensor layout {list(msg.sensor_position)} m differs from the configured '
                                f'{self.positions.tolist()} m')
        else:
            # a re-based stream (a restarted source) is a gap too long to bridge
            elapsed = msg.tick - previous if previous is not None and msg.tick > previous else (
                1 if previous is None else 10**6)
            est = self.core.step(np.asarray(msg.deflection, dtype=float), list(msg.valid), elapsed)
        self.last = self.to_msg(msg, est)
        self.pub.publish(self.last)

    def health(self) -> Health:
        """The sample stream (ERROR once it stops, STALE once it is gone) and the estimate."""
        now = time.monotonic()
        level, why = stream_level(None if self.sample_s is None else now - self.sample_s, self.period)
        last = self.last
        values = {'samples/s': f'{self.samples.rate(now):.1f}', 'refused samples': str(self.intake.refused),
                  'last tick': str(last.tick) if last else '', 'estimate': ('valid' if last.valid else last.status)
                  if last else ''}
        if not why and last is not None and not last.valid:
            level, why = WARN, f'estimate invalid: {last.status}'
        return Health(level, why or 'estimating', values)

    def to_msg(self, sample: BeamDeflection, est: ModalEstimate) -> ModalState:
        out = ModalState()
        out.header = sample.header
        out.tick = sample.tick
        out.q, out.q_dot = est.q.tolist(), est.qdot.tolist()
        out.valid = est.valid
        out.sensor_index = list(est.sensors)
        out.sensor_position = [float(self.positions[i]) for i in est.sensors]
        out.status = est.status
        out.refused_samples = self.intake.refused
        return self.auth.sign(MODAL_STATE, out)


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros estimator``); the exit code."""
    return run(EstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
