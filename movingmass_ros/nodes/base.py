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

A :class:`ManagedRigNode` is a ROS 2 managed (lifecycle) node, as a hardware driver is: ``configure`` opens
its device, ``activate`` starts its output, ``deactivate`` stops the output and keeps the device,
``cleanup`` closes it, ``shutdown`` from any state ends at rest (``ros2 lifecycle set /NODE TRANSITION``).
With ``autostart`` (the default) it configures and activates itself at start.
"""

from __future__ import annotations

from typing import Any, ClassVar

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node

from movingmass_ros import params
from movingmass_ros.core.health import OK, WARN, Health
from movingmass_ros.core.notes import Note
from movingmass_ros.errors import DeviceError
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


class ManagedRigNode(LifecycleNodeMixin, RigNode):
    """A :class:`RigNode` with the lifecycle's services and transitions; a subclass implements ``open``,
    ``start``, ``stop`` and ``close_device`` (its device) and calls :meth:`autostart` at the end of its constructor."""

    def __init__(self, **kwargs: Any) -> None:
        RigNode.__init__(self, **kwargs)
        LifecycleNodeMixin.__init__(self, enable_communication_interface=True)
        self.active = False
        self.opened = False                  # open() succeeded, close_device() not called since

    def autostart(self) -> None:
        """Configure and activate now if the node's ``autostart`` says so.

        Raises:
            DeviceError: the device cannot be opened (the node refuses to start, as before it was managed;
                without autostart the node stays unconfigured and ``configure`` fails with the reason).
        """
        if not self.settings['autostart']:
            return
        if why := self.open():
            raise DeviceError(why)
        self.opened = True
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise DeviceError('configure failed')
        self.trigger_activate()

    def open(self) -> str:
        """Open and check the device; why it cannot be opened ('' if it is)."""
        return ''

    def start(self) -> None:
        """Start the output (``active`` is already true)."""

    def stop(self) -> None:
        """Stop the output at rest (0 V), keep the device."""

    def close_device(self) -> None:
        """Close the device (at rest)."""

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        if not self.opened and (why := self.open()):
            self.get_logger().error(f'configure: {why}')
            return TransitionCallbackReturn.FAILURE
        self.opened = True
        self.get_logger().info('configured')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self.start()
        self.get_logger().info('active')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.stop()
        self.get_logger().warning('inactive: output stopped')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close_device()
        self.opened = False
        self.get_logger().info('unconfigured: device closed')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.stop()
        self.close_device()
        self.opened = False
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self.stop()
        return TransitionCallbackReturn.SUCCESS
