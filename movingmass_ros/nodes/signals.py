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

SIGUSR1 prints the Python stack of every thread of the process to its standard error (the node's log) and
changes nothing else: for a node that does not stop or does not answer, ``kill -USR1 PID`` shows where it is.
"""

from __future__ import annotations

import faulthandler
import signal
from types import FrameType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STACKS_SIGNAL = signal.SIGUSR1
"""The signal on which a node process prints every thread's stack (faulthandler: safe from any state)."""


def print_stacks_on_signal() -> None:
    """From now on, STACKS_SIGNAL prints every thread's stack to standard error; the process runs on."""
    faulthandler.register(STACKS_SIGNAL, all_threads=True, chain=False)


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
