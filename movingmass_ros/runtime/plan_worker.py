"""Preview plans designed in a worker process, so the design does not hold up a control loop.

A plan takes 7-42 ms of CPU (docs/results/preview.md); designed in the controller's callback it blocked
the ticks 35-114 ms in real time on this 2-core machine and the commands of those ticks went late
(docs/results/preview_realtime.md). :class:`WorkerPlanner` hands each request to one worker process
(started with ``spawn``: the caller has middleware threads, which ``fork`` would copy in an unknown
state). A plan is due at the tick after the gates' announcement, 15 ms later, so the worker runs on
SCHED_FIFO one priority below the control path when that has one (it preempts the rest of the
machine, never the loop; a plan is a 7-42 ms burst per load), else on the normal scheduler. It designs
one plan at start, so the first load does not pay for cold code and memory (measured: a cold worker
took a plan to the load's entry, 6 ticks). It ignores SIGINT and SIGTERM: its parent stops it
(:meth:`WorkerPlanner.close`). A parent that is killed cannot: the kernel then kills the worker
(PR_SET_PDEATHSIG; its request pipe does not close, the worker holds both ends).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from movingmass_ros.core.beam import Load
from movingmass_ros.core.preview import PreviewDesign, PreviewPlan
from movingmass_ros.core.preview_law import PlanRequest
from movingmass_ros.params import RigConfig
from movingmass_ros.runtime.prctl import die_with
from movingmass_ros.runtime.realtime import set_fifo, set_normal

_design: PreviewDesign | None = None    # the worker's design (its empty-beam law solved once)
_scheduling = ''                        # how the worker is scheduled, in words


def _schedule(priority: int) -> str:
    """SCHED_FIFO at ``priority`` if > 0 and allowed, else the normal scheduler; what was done, in words."""
    if not hasattr(os, 'sched_setscheduler'):
        return 'the normal scheduler'
    if priority > 0:
        try:
            set_fifo(priority)
            return f'SCHED_FIFO priority {priority}'
        except PermissionError:
            pass
    set_normal()
    return 'the normal scheduler'


def _die_with(parent: int) -> None:
    """Have the kernel kill this process when its parent dies; if it already has, exit."""
    if not die_with(parent, signal.SIGKILL):
        os._exit(0)


def _start(cfg: RigConfig, priority: int, parent: int) -> None:
    """Worker initialiser: its parent's death is its own, its scheduling, no stop signals, the design of
    ``cfg``, one plan designed."""
    global _design, _scheduling
    _die_with(parent)
    _scheduling = _schedule(priority)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _design = PreviewDesign(cfg)
    ctl, gates = cfg.controller, cfg.light_gates
    _design.plan([Load(1.0, gates.max_speed_m_s, 2 * ctl.period_s)], 0.0)    # warm: every code path once


def _plan(request: PlanRequest) -> PreviewPlan:
    if _design is None:
        raise RuntimeError('plan worker: not initialised (its initializer designs the empty-beam law)')
    return _design.plan(request.loads, request.t0_s)


def _ready() -> str:
    return _scheduling


class WorkerPlanner:
    """A :class:`core.preview_law.Planner` that designs in one worker process.

    Args:
        cfg: the configuration the plans are designed for (the controller's).
        priority: the worker's SCHED_FIFO priority (0: the normal scheduler).
    """

    def __init__(self, cfg: RigConfig, priority: int = 0) -> None:
        self.cfg = cfg
        self.priority = priority
        self.jobs: list[tuple[PlanRequest, Future[PreviewPlan]]] = []
        self.pool = self._pool()
        self.warm = self.pool.submit(_ready)    # starts the worker now, before the caller's first load

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context('spawn'),
                                   initializer=_start, initargs=(self.cfg, self.priority, os.getpid()))

    def submit(self, request: PlanRequest) -> None:
        """Queue the design of ``request`` (a dead worker is replaced first)."""
        try:
            future = self.pool.submit(_plan, request)
        except (BrokenProcessPool, RuntimeError):
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = self._pool()
            future = self.pool.submit(_plan, request)
        self.jobs.append((request, future))

    def collect(self, wait_for: PlanRequest | None = None) -> list[tuple[PlanRequest, PreviewPlan | None, str]]:
        """The designs finished since the last call (``wait_for``: block until its design is finished)."""
        for request, future in self.jobs:
            if request == wait_for:
                future.exception()              # waits; the error, if any, is reported below
        done = [(r, f) for r, f in self.jobs if f.done()]
        self.jobs = [(r, f) for r, f in self.jobs if not f.done()]
        out: list[tuple[PlanRequest, PreviewPlan | None, str]] = []
        for request, future in done:
            error = future.exception()
            out.append((request, None, f'{type(error).__name__}: {error}') if error is not None
                       else (request, future.result(), ''))
        return out

    def ready(self) -> bool:
        """Whether the worker has started and built its design."""
        return self.warm.done() and self.warm.exception() is None

    def scheduling(self) -> str:
        """How the worker is scheduled, in words (waits for it to start)."""
        return self.warm.result()

    def close(self) -> None:
        """Stop the worker (designs not finished are dropped)."""
        self.pool.shutdown(wait=True, cancel_futures=True)


class OnDemandWorker:
    """The plan worker of one controller, started the first time it is needed (it takes a second or two:
    before the preview passages), at a SCHED_FIFO priority one below the loop's ``fifo_priority`` (0: none).

    Args:
        cfg: the controller's configuration.
        fifo_priority: the control path's SCHED_FIFO priority (``scheduling.fifo_priority``).
    """

    def __init__(self, cfg: RigConfig, fifo_priority: int) -> None:
        self.cfg = cfg
        self.priority = fifo_priority - 1 if fifo_priority > 1 else 0
        self.worker: WorkerPlanner | None = None
        self.reported = False

    def get(self, start: bool) -> WorkerPlanner | None:
        """The worker, started now if ``start`` (None while it has not been)."""
        if start and self.worker is None:
            self.worker = WorkerPlanner(self.cfg, self.priority)
        return self.worker

    def ready(self, report: Callable[[str], None]) -> bool:
        """Whether preview plans can be designed (no worker started: yes, inline); the first time the worker
        is ready, ``report`` gets the sentence that says so and how it is scheduled."""
        if self.worker is None:
            return True
        if not self.worker.ready():
            return False
        if not self.reported:
            self.reported = True
            report(f'preview plan worker started ({self.worker.scheduling()})')
        return True

    def state(self) -> str:
        """The worker's state in a word or two: not started, starting, ready."""
        if self.worker is None:
            return 'not started'
        return 'ready' if self.worker.ready() else 'starting'

    def close(self) -> None:
        """Stop the worker if it runs."""
        if self.worker is not None:
            self.worker.close()
