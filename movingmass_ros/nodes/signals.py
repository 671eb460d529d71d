"""Stopping a node process on SIGINT and SIGTERM, however many arrive.

rclpy's own handlers shut the context down from the signal and then raise KeyboardInterrupt wherever
Python is: inside a callback that the EventsExecutor runs from C++ that is an uncaught
``pybind11::error_already_set`` and abort(), and the handler it leaves behind makes a second SIGINT
(Ctrl-C twice, or ``ros2 launch`` forwarding one to the process group) kill the process outright,
the shaker driver without writing 0 V. So a node process installs these instead: a signal only asks
to stop; the spin loop sees the request between executor turns (at most 0.1 s later), the nodes
close (0 V, the bag) while the context is still up, and only then is it shut down.

From the start of that stop on, the signals are ignored: Python resets every handler it installed to
the default at interpreter exit, so a SIGINT during the teardown of the middleware (a launch that
signals its nodes once more, an operator's third Ctrl-C) would otherwise kill the process (exit -2).
"""

from __future__ import annotations

import signal
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """Set by the first SIGINT/SIGTERM; later ones change nothing."""

    def __init__(self) -> None:
        self.signal: int | None = None

    @property
    def requested(self) -> bool:
        return self.signal is not None

    def install(self) -> StopRequest:
        """Become the handler of SIGINT and SIGTERM (call from the main thread)."""
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._handle)
        return self

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        if self.signal is None:
            self.signal = signum

    def ignore_from_now(self) -> None:
        """Ignore SIGINT and SIGTERM for the rest of the process (its stop is under way)."""
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
