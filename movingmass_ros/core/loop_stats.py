"""Timing of the control loop: tick periods, compute time, missed deadlines, over windows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WindowStats:
    """Statistics of one window (s); NaN where the window had too few ticks."""

    window_s: float
    period_mean: float
    period_min: float
    period_max: float
    period_std: float
    compute_mean: float
    compute_p99: float
    compute_max: float


class LoopStats:
    """Counts ticks, missed deadlines and invalid-state ticks since start; periods and compute times per window.

    A missed deadline is a tick that never came (a gap in the tick numbers) or a state that arrived
    more than ``deadline_s`` after its sample time.
    """

    def __init__(self, deadline_s: float) -> None:
        self.deadline = deadline_s
        self.ticks = 0
        self.missed = 0
        self.invalid = 0
        self._last_tick: int | None = None
        self._last_arrival: float | None = None
        self._periods: list[float] = []
        self._compute: list[float] = []
        self._window_start: float | None = None

    def arrival(self, tick: int, arrival_s: float, stamp_s: float) -> None:
        """A state of ``tick`` arrived at ``arrival_s`` (node clock); its sample time is ``stamp_s``."""
        if self._last_tick is not None and tick > self._last_tick + 1:
            self.missed += tick - self._last_tick - 1
        if arrival_s - stamp_s > self.deadline:
            self.missed += 1
        if self._last_arrival is not None:
            self._periods.append(arrival_s - self._last_arrival)
        if self._window_start is None:
            self._window_start = arrival_s
        self._last_tick, self._last_arrival = tick, arrival_s
        self.ticks += 1

    def computed(self, seconds: float, state_valid: bool) -> None:
        """The tick took ``seconds`` from state arrival to command publish."""
        self._compute.append(seconds)
        if not state_valid:
            self.invalid += 1

    def stale(self) -> None:
        """A period passed without a state: 0 V was commanded (counts as an invalid-state tick)."""
        self.invalid += 1

    def take_window(self, now_s: float) -> WindowStats:
        """Statistics since the last call; starts a new window."""
        start = self._window_start if self._window_start is not None else now_s
        p, c = np.array(self._periods), np.array(self._compute)
        nan = float('nan')
        out = WindowStats(
            window_s=now_s - start,
            period_mean=float(p.mean()) if p.size else nan, period_min=float(p.min()) if p.size else nan,
            period_max=float(p.max()) if p.size else nan, period_std=float(p.std()) if p.size > 1 else nan,
            compute_mean=float(c.mean()) if c.size else nan,
            compute_p99=float(np.percentile(c, 99)) if c.size else nan, compute_max=float(c.max()) if c.size else nan)
        self._periods, self._compute, self._window_start = [], [], now_s
        return out
