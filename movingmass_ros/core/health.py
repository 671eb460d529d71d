"""A node's health as ROS 2 diagnostics carry it (diagnostic_msgs/DiagnosticStatus), without ROS.

A :class:`Health` is a level (``OK``, ``WARN``, ``ERROR``, ``STALE``, the levels of DiagnosticStatus), a
sentence and key values; every node of the graph reports one a second on /diagnostics (what
diagnostic_updater would publish). :func:`stream_level` judges an input stream by the age of its last
message, :class:`RateMeter` measures a stream's rate between two reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field

OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = ('OK', 'WARN', 'ERROR', 'STALE')

STREAM_ERROR_TICKS = 7     # no sample for this many control periods (~0.1 s): the loop runs without it
STREAM_STALE_S = 2.0       # no sample for this long: the stream is gone, what the node reports of it is old


@dataclass(frozen=True)
class Health:
    """A node's state in one report: its level, a sentence, key values (text, units in the key)."""

    level: int
    message: str
    values: dict[str, str] = field(default_factory=dict)


def stream_level(age_s: float | None, period_s: float) -> tuple[int, str]:
    """The level of an input stream whose last message is ``age_s`` old (None: none came yet), and why:
    OK while it comes every period or so, ERROR after ``STREAM_ERROR_TICKS`` periods without one, STALE
    after ``STREAM_STALE_S`` (and before the first)."""
    if age_s is None:
        return STALE, 'no sample yet'
    if age_s >= STREAM_STALE_S:
        return STALE, f'no sample for {age_s:.1f} s'
    if age_s >= STREAM_ERROR_TICKS * period_s:
        return ERROR, f'no sample for {age_s * 1e3:.0f} ms'
    return OK, ''


class RateMeter:
    """Events between two reports: ``count`` them as they come; :meth:`rate` per second since the last call."""

    def __init__(self) -> None:
        self.count = 0
        self._last_count = 0
        self._last_s: float | None = None

    def rate(self, now_s: float) -> float:
        """Events per second since the previous call (NaN at the first)."""
        last, self._last_s = self._last_s, now_s
        n, self._last_count = self.count - self._last_count, self.count
        return float('nan') if last is None or now_s <= last else n / (now_s - last)
