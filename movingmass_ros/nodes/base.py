"""The base of every node of the graph: what each one declares before it wires its own topics.

A :class:`RigNode` is named by its class's ``NODE_NAME``, declares the rig's parameters (the validated
:class:`~movingmass_ros.params.RigConfig` as ``cfg``) and its own settings table (``settings``, empty for a
node without one), holds the control path's authenticator (``auth``) and the counter of its failed
callbacks (``failures``), and logs what the core says (:meth:`RigNode.say`, ``core.notes``).
``CONTROL_PATH`` says whether the node runs on the control path (SCHED_FIFO at
``scheduling.fifo_priority``, set once for the process in ``runtime.realtime``).

Every node reports its health on /diagnostics once a second, as diagnostic_updater would: a
``diagnostic_msgs/DiagnosticArray`` with one status named after the node, its ``hardware_id``, level
(OK / WARN / ERROR / STALE), a sentence and key values (:meth:`RigNode.health`, ``core.health``). The timer
runs on the steady clock, so a graph whose simulated time stands still still reports.
"""

from __future__ import annotations

from typing import Any, ClassVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from movingmass_ros import params
from movingmass_ros.core.health import OK, WARN, Health
from movingmass_ros.core.notes import Note
from movingmass_ros.nodes.common import authenticator, declare_rig, declare_settings
from movingmass_ros.nodes.intake import Failures

DIAGNOSTICS = '/diagnostics'
DIAGNOSTICS_PERIOD_S = 1.0     # what diagnostic_updater publishes at (its default period)


class RigNode(Node):
    """A node of the graph with the rig's configuration, its settings, the authenticator and a failure count.

    Raises:
        ConfigError: a parameter is missing, mistyped or out of range, or the key file cannot be read.
    """

    NODE_NAME: ClassVar[str]
    CONTROL_PATH: ClassVar[bool] = False

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NODE_NAME, **kwargs)
        self.cfg = declare_rig(self)
        self.settings: dict[str, Any] = declare_settings(self) if self.NODE_NAME in params.NODE_SPECS else {}
        self.auth = authenticator(self.cfg)
        self.failures = Failures(self)
        self._failed_reported = 0
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self.failures.wrap(self._publish_health),    # a fault: logged
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def say(self, note: Note | None) -> None:
        """Log a note of the core at its level (rclpy's logger takes one level per call site: one each)."""
        if note is None:
            return
        level, text = note
        if level == 'error':
            self.get_logger().error(text)
        elif level == 'warning':
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def health(self) -> Health:
        """The node's state for /diagnostics (a node says more: its level, a sentence, key values)."""
        return Health(OK, 'running')

    def hardware_id(self) -> str:
        """What the node drives or reads (/diagnostics' hardware_id): the node's name for software."""
        return self.get_name()

    def _publish_health(self) -> None:
        """One DiagnosticArray with this node's status, as diagnostic_updater publishes it."""
        health = self.health()
        level, message = health.level, health.message
        failed = self.failures.count - self._failed_reported
        self._failed_reported = self.failures.count
        if failed and level < WARN:
            level, message = WARN, f'{failed} callbacks failed in the last {DIAGNOSTICS_PERIOD_S:g} s'
        values = {**health.values, 'failed callbacks': str(self.failures.count)}
        status = DiagnosticStatus(level=bytes([level]), name=self.get_name(), message=message,
                                  hardware_id=self.hardware_id(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(msg)
