"""Stalls of this machine by its host, seen directly: a probe process per core, pinned to it at
SCHED_FIFO priority :data:`PRIORITY` (above the nodes' control path), sleeps :data:`PERIOD_S` at a time
and notes each wake-up that came :data:`NOTE_S` or more late (the wall-clock time it slept from, and
the lateness, in s).

Why: a virtual machine's host takes a busy machine's cores away for about 100 ms at a time (measured on
this machine: five such stalls in 30 s beside two spinning processes, none in 90 s idle,
where the largest lateness was 2.7 ms). No scheduling inside the machine can keep a deadline through
that, and it adds only about 1 % of steal (/proc/stat) to a run of minutes. Only the host, the kernel
or a higher real-time priority can wake a sleeping FIFO-90 thread that late; the nodes cannot (they run
at the lower ``scheduling.fifo_priority``). Where SCHED_FIFO is not allowed no probe runs: at normal
priority its delays would also be the nodes' own load.

Standard library only: :class:`StallProbe` starts this file as a script, ``python host_stalls.py CPU FILE``.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

from movingmass_ros.runtime.realtime import set_fifo

PRIORITY = 90
PERIOD_S = 0.002
NOTE_S = 0.001
STALL_S = 0.005
"""A wake-up this late is a stall (a third of a tick; idle, the probes wake at most 2.7 ms late)."""
UNAVAILABLE = 'unavailable'


class StallProbe:
    """The probe processes (one per core this process may use) from construction to :meth:`stop`; as a
    context manager, for the ``with`` block. Their notes go to ``directory`` (kept), or to a temporary
    one that :meth:`stop` removes."""

    def __init__(self, directory: Path | None = None) -> None:
        self.own_directory = directory is None
        self.directory = Path(directory or tempfile.mkdtemp(prefix='movingmass-stall-probe-'))
        self.directory.mkdir(parents=True, exist_ok=True)
        self.files = [self.directory / f'cpu{cpu}.txt' for cpu in sorted(os.sched_getaffinity(0))]
        self.procs = [subprocess.Popen([sys.executable, __file__, path.stem[3:], str(path)])
                      for path in self.files]

    def running(self) -> bool:
        """Whether any core's probe is up (it may not have written its file yet)."""
        return any(proc.poll() is None for proc in self.procs)

    def _notes(self) -> list[tuple[float, float]] | None:
        """Every late wake-up noted so far as (wall-clock s it slept from, s late); None if no probe runs
        (no SCHED_FIFO here, or the probes ended)."""
        notes: list[tuple[float, float]] = []
        running = False
        for path, proc in zip(self.files, self.procs, strict=True):
            lines = path.read_text().splitlines() if path.exists() else []
            if UNAVAILABLE in lines or proc.poll() is not None:
                continue
            running = True
            for line in lines:
                parts = line.split()
                if len(parts) == 2:                # else the line the probe is writing now
                    notes.append((float(parts[0]), float(parts[1])))
        return notes if running else None

    def stalls(self, min_s: float = STALL_S) -> list[tuple[float, float]] | None:
        """Every wake-up noted so far ``min_s`` or more late, as (start, end) of the sleep, wall-clock s;
        None if no probe runs."""
        notes = self._notes()
        return None if notes is None else [(at, at + PERIOD_S + late) for at, late in notes if late >= min_s]

    def worst_since(self, since: float) -> float:
        """The latest wake-up (s late) of a sleep that ended at or after ``since`` (wall-clock s); NaN if
        no probe runs."""
        notes = self._notes()
        if notes is None:
            return math.nan
        return max((late for at, late in notes if at + PERIOD_S + late >= since), default=0.0)

    def stop(self) -> None:
        for proc in self.procs:
            proc.terminate()
        for proc in self.procs:
            proc.wait()
        if self.own_directory:
            shutil.rmtree(self.directory, ignore_errors=True)

    def __enter__(self) -> StallProbe:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()


def overlaps(stalls: list[tuple[float, float]], start: float, end: float) -> bool:
    """Whether any stall (start, end) overlaps the interval [start, end] (wall-clock s)."""
    return any(s <= end and start <= e for s, e in stalls)


def probe(cpu: int, out: Path) -> None:
    """Pin to ``cpu``, take SCHED_FIFO (else write UNAVAILABLE and end), then note late wake-ups until the
    process that started this one is gone."""
    parent = os.getppid()
    with out.open('w') as notes:
        try:
            os.sched_setaffinity(0, {cpu})
            set_fifo(PRIORITY)
        except OSError:                            # PermissionError among them
            notes.write(f'{UNAVAILABLE}\n')
            return
        while os.getppid() == parent:
            at, t0 = time.time(), time.monotonic()
            time.sleep(PERIOD_S)
            late = time.monotonic() - t0 - PERIOD_S
            if late >= NOTE_S:
                notes.write(f'{at:.6f} {late:.6f}\n')
                notes.flush()


if __name__ == '__main__':
    probe(int(sys.argv[1]), Path(sys.argv[2]))
