"""The base of every node of the graph: what each one declares before it wires its own topics.

A :class:`RigNode` is named by its class's ``NODE_NAME``, declares the rig's parameters (the validated
:class:`~movingmass_ros.params.RigConfig` as ``cfg``) and its own settings table (``settings``, empty for a
node without one), holds the control path's authenticator (``auth``) and the counter of its failed
callbacks (``failures``), and logs what the core says (:meth:`RigNode.say`, ``core.notes``).
``CONTROL_PATH`` says whether the node runs on the control path (SCHED_FIFO at
``scheduling.fifo_priority``, set once for the process in ``runtime.realtime``).
"""

from __future__ import annotations

from typing import Any, ClassVar

from rclpy.node import Node

from movingmass_ros import params
from movingmass_ros.core.notes import Note
from movingmass_ros.nodes.common import authenticator, declare_rig, declare_settings
from movingmass_ros.nodes.intake import Failures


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
