"""recorder: every topic of the graph, serialized, into rosbag2 MCAP bags (``io.bag``), off the control path.

Subscriptions take the raw CDR bytes; a writer thread behind a bounded queue (``io.bag.QueuedBagWriter``)
does all file I/O, so a slow, full or unwritable disk costs dropped messages and a report, never a stalled
loop. Every
``flush_period_s`` the chunk is finished and flushed: a SIGKILL loses at most that much (``movingmass
bag recover`` completes such a bag); SIGINT and SIGTERM close the bag cleanly.

``split``: ``session`` writes one bag from start to shutdown; ``passage`` one bag per load passage,
from its first gate pulse (with ``pre_trigger_s`` before it) to its exit plus ``settle_s`` (the bag is
opened when the light gates have measured the speed, which its name carries; what came since the
trigger is held until then), and one per excitation of the empty beam, from the first command of
controller mode excite (with ``pre_trigger_s`` before it) to the first command of another mode (or a
load's first gate pulse). Bags go to ``<root>/<UTC time>_<mass>kg_<speed>mps_<mode>/`` and
``<root>/<UTC time>_excitation/``. Each carries the run's metadata (the full parameter
set, the schedule hash, package version, git revision and scenario) as an MCAP metadata record and
on the latched /run_info, and the recorder's health goes to /recorder/status (which the controller
copies into its diagnostics).
"""

from __future__ import annotations

import math
import shutil
from collections import deque
from pathlib import Path
from typing import Any

import rclpy.logging
import yaml
from movingmass_interfaces.msg import (
    GatePulse,
    LoadPassage,
    RecorderStatus,
    RunInfo,
    SeriesPlan,
    ShakerCommand,
)
from rclpy.clock import Clock, ClockType
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time

from movingmass_ros import params
from movingmass_ros.core.health import ERROR, OK, WARN, Health
from movingmass_ros.io.bag import QueuedBagWriter, header_stamp_ns, header_tick
from movingmass_ros.nodes.base import RigNode
from movingmass_ros.nodes.common import (
    COMMAND,
    EVENT_QOS,
    GATE_PULSE,
    PASSAGE,
    RECORDER_STATUS,
    RUN_INFO,
    SERIES,
    STREAM_QOS,
    run,
)
from movingmass_ros.nodes.readiness import InputWatch
from movingmass_ros.nodes.recording import (
    EXCITE_CODE,
    NEEDED,
    RECORDED,
    STATUS_PERIOD_S,
    TICKED,
    bag_metadata_of,
    bag_topics,
    excitation_name,
    git_revision,
    passage_name,
    run_info,
    session_name,
    unique_dir,
)
from movingmass_ros.nodes.series_plan import plan_of_msg
from movingmass_ros.series import SeriesCursor, bag_metadata
from movingmass_ros.truth import truth_overlay

_LOW_DISK_BYTES = 1_000_000_000   # below 1 GB free a passage series (~20 MB a passage bag) is at risk


class RecorderNode(RigNode):
    """The ``recorder`` node (the module docstring says what it does)."""

    NODE_NAME = 'recorder'

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.root = Path(self.settings['root'])
        self.mode = self.cfg.controller.mode        # passage split: the controller's, from its commands
        self.scenario_yaml = Path(self.settings['scenario_file']).read_text() if self.settings['scenario_file'] else ''
        truth = truth_overlay(self.cfg)         # a simulated rig's truth apart from the model (simulation.truth_file)
        self.truth_yaml = yaml.safe_dump(truth, sort_keys=True) if truth else ''
        self.revision = git_revision()
        self.writer = QueuedBagWriter(bag_topics(), self.settings['queue_limit'], self.settings['flush_period_s'])
        self.writer.start()
        self._dropped_reported = 0
        self.pre: deque[tuple[str, bytes, int]] = deque()
        self.last_tick: dict[str, int] = {}
        self.bag_dir: Path | None = None
        self.trigger_ns: int | None = None        # passage split: first gate pulse of the load to come
        self.passage_end_ns: int | None = None
        self.exciting = False                     # passage split: the open bag is an excitation's
        self.pre_trigger_ns = round(self.settings['pre_trigger_s'] * 1e9)
        self.settle_ns = round(self.settings['settle_s'] * 1e9)
        subs = {topic: self.create_subscription(cls, topic, self._recorder_for(topic), qos, raw=True)
                for topic, (cls, _msgtype, qos) in RECORDED.items()}
        self.series: SeriesCursor | None = None     # a series plan: each accepted passage's bag carries its step
        self.inputs = InputWatch(self, {t: subs[t] for t in NEEDED}, self.auth, {
            'series plan': lambda: not self.settings['expect_series'] or self.series is not None})
        self.status_pub = self.create_publisher(RecorderStatus, RECORDER_STATUS, STREAM_QOS)
        self.info_pub = self.create_publisher(RunInfo, RUN_INFO, EVENT_QOS)
        # On the steady clock: in lockstep /clock starts only after the recorder reported its bag open.
        self.create_timer(STATUS_PERIOD_S, self.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.settings['split'] == 'session':
            self.open_bag(session_name(self.scenario_yaml, self.mode))
        self.get_logger().info(f'recording {len(RECORDED)} topics, split by {self.settings["split"]}, '
                               f'into {self.root}/')

    # ---- bags ---------------------------------------------------------------------------------

    def open_bag(self, name: str, series: dict[str, str] | None = None, mode: str | None = None) -> None:
        """Open the next bag; ``series``: the metadata of the series step it records (its parameters then
        carry the step's controller mode, which the controller runs for the passage); ``mode``: the
        controller mode its parameters carry otherwise (default: the configured one)."""
        self.bag_dir = unique_dir(self.root, name)
        mode = series['series_control'] if series else (mode or self.mode)
        cfg = self.cfg.updated({'controller.mode': mode}) if mode != self.cfg.controller.mode else self.cfg
        info = run_info(self.bag_dir.name, cfg, self.revision, self.scenario_yaml)
        info.header.stamp = self.get_clock().now().to_msg()
        self.writer.put(('open', self.bag_dir, bag_metadata_of(info, self.truth_yaml, series)))
        for item in self.pre:
            self.writer.put(('write', *item))
        self.pre.clear()
        self.info_pub.publish(info)
        self.writer.put(('write', RUN_INFO, serialize_message(info), self.get_clock().now().nanoseconds))
        self.get_logger().info(f'bag {self.bag_dir}')

    # ---- recording ----------------------------------------------------------------------------

    def _recorder_for(self, topic: str):
        def record(data: bytes) -> None:
            log_ns = self.get_clock().now().nanoseconds
            if topic in TICKED:
                tick = header_tick(data)
                if tick is not None:
                    self.last_tick[topic] = max(tick, self.last_tick.get(topic, -1))
            if topic == SERIES:
                self._series_plan(data)
            if self.settings['split'] == 'passage':
                self._passage_events(topic, data, log_ns)
            if self.bag_dir is not None:
                self.writer.put(('write', topic, data, log_ns))
                return
            self.pre.append((topic, data, log_ns))
            keep_from = (self.trigger_ns if self.trigger_ns is not None else log_ns) - self.pre_trigger_ns
            while self.pre and self.pre[0][2] < keep_from:
                self.pre.popleft()
        return record

    def _passage_events(self, topic: str, data: bytes, log_ns: int) -> None:
        """Passage split: a first gate pulse triggers (ending the bag of a load still being recorded), the
        passage it leads to opens the bag (its name needs the mass and measured speed), exit + settle ends it:
        judged on a tick's sample stamp for the ticked topics, so a tick's sample, state, command and status
        stay in one bag (by receive time the next tick's /clock can come before this tick's command)."""
        stamp = header_stamp_ns(data) if topic in TICKED else None
        self._end_passage_if_over(stamp if stamp else log_ns)
        if topic == GATE_PULSE:
            if deserialize_message(data, GatePulse).gate == GatePulse.GATE_FIRST:
                if self.bag_dir is not None:
                    self.close_passage()          # the next load reached the gates first
                if self.trigger_ns is None:
                    self.trigger_ns = log_ns
        elif topic == COMMAND:
            code = deserialize_message(data, ShakerCommand).requested_mode
            self.mode = params.MODE_OF_CODE.get(code, self.mode)   # as set at run time (`ros2 param set`)
            self._excitation_events(code == EXCITE_CODE)
        elif topic == PASSAGE and self.bag_dir is None:
            passage = deserialize_message(data, LoadPassage)
            end = passage.exit_stamp if passage.valid else passage.header.stamp
            self.passage_end_ns = Time.from_msg(end).nanoseconds + self.settle_ns
            taken = self.series.take(passage.passage_id) if self.series is not None and passage.valid else None
            series = bag_metadata(self.series.plan, taken[0]) if self.series is not None and taken else None
            self.open_bag(passage_name(passage.mass, passage.speed if passage.valid else math.nan,
                                       taken[1].control if taken else self.mode), series)

    def _excitation_events(self, excite: bool) -> None:
        """Passage split: a command of mode excite on an empty, untriggered recorder opens an excitation's bag,
        a command of another mode closes it."""
        if excite and self.bag_dir is None and self.trigger_ns is None:
            self.open_bag(excitation_name(), mode='excite')
            self.exciting = True
        elif not excite and self.exciting:
            self.close_passage()

    def _series_plan(self, data: bytes) -> None:
        """A series plan: the bags of its passages carry their steps (from its first step on)."""
        plan, why = plan_of_msg(deserialize_message(data, SeriesPlan), self.auth)
        if plan is None:
            self.get_logger().warning(f'{SERIES}: plan refused: {why}')
            return
        if self.series is None or self.series.plan != plan:
            self.series = SeriesCursor(plan)
            if self.settings['split'] != 'passage':
                self.get_logger().warning(f'series {plan.series_id}: split is session, so its passages share one bag')

    def _end_passage_if_over(self, now_ns: int) -> None:
        if self.bag_dir is not None and self.passage_end_ns is not None and now_ns > self.passage_end_ns:
            self.close_passage()

    def on_timer(self) -> None:
        if self.settings['split'] == 'passage':
            self._end_passage_if_over(self.get_clock().now().nanoseconds)
        self.publish_status()

    def close_passage(self) -> None:
        """End the passage's bag; the status says so at once (`movingmass series` at the rig waits for it)."""
        self.writer.put(('close',))
        self.bag_dir, self.passage_end_ns, self.trigger_ns, self.exciting = None, None, None, False
        self.publish_status()

    def publish_status(self) -> None:
        w = self.writer
        msg = RecorderStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.bag_path = str(self.bag_dir) if self.bag_dir is not None else ''
        msg.closed_bag_path = str(w.closed_paths[-1]) if w.closed_paths else ''
        msg.messages_written, msg.bytes_written = w.written
        msg.messages_dropped = w.dropped
        msg.ok = not w.failed
        msg.error = w.error
        msg.last_tick = min((self.last_tick.get(t, -1) for t in TICKED), default=-1)
        if w.failed:
            self.get_logger().error(f'recording failed: {w.error} ({w.dropped} messages dropped)',
                                    throttle_duration_sec=5.0)
        self.status_pub.publish(self.auth.sign(RECORDER_STATUS, msg))
        if self.bag_dir is not None:
            self.writer.put(('write', RECORDER_STATUS, serialize_message(msg), self.get_clock().now().nanoseconds))

    def health(self) -> Health:
        """The bag being written, what was written and dropped, the free disk under the root."""
        w = self.writer
        messages, size = w.written
        try:
            free = shutil.disk_usage(self.root if self.root.exists() else self.root.parent).free
        except OSError:
            free = -1
        values = {'bag': str(self.bag_dir or ''), 'split': self.settings['split'], 'messages written': str(messages),
                  'bytes written': str(size), 'messages dropped': str(w.dropped),
                  'free disk [bytes]': str(free)}
        dropped, self._dropped_reported = w.dropped - self._dropped_reported, w.dropped
        if w.failed:
            return Health(ERROR, f'recording failed: {w.error}', values)
        if dropped:
            return Health(WARN, f'{dropped} messages dropped in the last second (the disk is behind)', values)
        if 0 <= free < _LOW_DISK_BYTES:
            return Health(WARN, f'{free / 1e9:.2f} GB free under {self.root}', values)
        return Health(OK, f'recording into {self.bag_dir}' if self.bag_dir else 'waiting for a passage', values)

    def close(self) -> None:
        """Close the bag cleanly (SIGINT, SIGTERM): drain the queue, write summary and metadata.yaml."""
        if self.settings['split'] == 'passage' and self.bag_dir is None and self.trigger_ns is not None:
            self.open_bag(passage_name(math.nan, math.nan, self.mode))   # triggered, never decided: keep what came
        self.writer.stop(timeout_s=30.0)
        log = rclpy.logging.get_logger(self.NODE_NAME)  # the node's logger publishes to rosout, gone by now
        for path in self.writer.closed_paths:
            log.info(f'bag closed: {path}')
        if self.writer.failed:
            log.error(f'recording failed: {self.writer.error} ({self.writer.dropped} messages dropped)')


def main(args: list[str] | None = None) -> int:
    """The console script (``ros2 run movingmass_ros recorder``); the exit code."""
    return run(RecorderNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
