"""A periodic check on a thread of its own, timed by the steady clock.

A node's timers run in its executor, so a callback that blocks the executor (a device write that
hangs, a message that takes long to take off the wire) also stops them. A watchdog must not stop with
what it watches: this thread calls its check every period whatever the executor is doing. The thread
shares the interpreter (a callback that holds the GIL in C still delays it) and runs under the
process's scheduling (``runtime.realtime.use_fifo`` includes it).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable


class WatchdogThread:
    """Calls ``check()`` every ``period_s`` (s) from :meth:`start` until :meth:`stop`.

    The checks keep to the period's grid: one that overruns skips the periods it missed (they are not
    made up). ``check`` must not raise (wrap it, e.g. in ``nodes.intake.Failures.wrap``): an exception
    ends the thread.
    """

    def __init__(self, period_s: float, check: Callable[[], None], name: str) -> None:
        if not period_s > 0:
            raise ValueError(f'watchdog period {period_s!r} s: must be > 0')
        self.period = period_s
        self._check = check
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 1.0) -> None:
        """End the thread (after its current check) and wait up to ``timeout_s`` for it."""
        self._stopping.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _loop(self) -> None:
        due = time.monotonic() + self.period
        while not self._stopping.wait(max(0.0, due - time.monotonic())):
            self._check()
            due = next_due(due, time.monotonic(), self.period)


def next_due(due_s: float, now_s: float, period_s: float) -> float:
    """The first point of the grid ``due_s + k period_s`` (k >= 1) after ``now_s``, s."""
    if due_s + period_s > now_s:
        return due_s + period_s
    return due_s + ((now_s - due_s) // period_s + 1) * period_s
