"""Real-time scheduling of a control-path process (``scheduling.fifo_priority``).

A tick has 15 ms; the shaker driver refuses commands older than its 50 ms watchdog. On a machine that
does other work too (an operator's `ros2 param set`, a compiler, a browser) the normal scheduler
shares the cores out fairly, and a burst of such work delayed a whole second of commands. SCHED_FIFO,
as ros2_control's controller manager uses for its loop, lets the control path run whenever it has
work; it blocks in the executor the rest of the time, and the kernel's real-time throttling
(sched_rt_runtime_us, 95 % by default) keeps a runaway process from taking a core for good.
"""

from __future__ import annotations

import gc
import os
from pathlib import Path


def set_fifo(priority: int, tid: int = 0) -> None:
    """Put thread ``tid`` (0: the calling one) on SCHED_FIFO at ``priority``.

    Raises:
        PermissionError: the process may not (no CAP_SYS_NICE, rtprio limit below ``priority``).
    """
    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))


def set_normal() -> None:
    """Put the calling thread on the normal scheduler (from an inherited policy: always allowed)."""
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def use_fifo(priority: int) -> str:
    """Put every thread of this process (the middleware's too; threads started later inherit it) on
    SCHED_FIFO at ``priority``; what was done, in words.

    Raises:
        PermissionError: the process may not (no CAP_SYS_NICE, rtprio limit below ``priority``).
    """
    tasks = Path('/proc/self/task')
    threads = [int(tid.name) for tid in tasks.iterdir()] if tasks.is_dir() else [0]
    for tid in threads:
        set_fifo(priority, tid)
    return f'SCHED_FIFO priority {priority} ({len(threads)} threads)'


def freeze_heap() -> None:
    """Leave every object made so far (the modules, the gain schedule, the nodes) out of all later
    garbage collections. A full collection of them took 17-143 ms in a node process here (tracked with
    ``gc.callbacks`` in a real-time series), longer than a tick and up to three times the
    shaker's watchdog; the collections after this one look only at what the loop made since."""
    gc.collect()
    gc.freeze()
