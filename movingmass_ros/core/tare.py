"""A tare on demand: the rest position of each sensor from its last readings, taken only on an empty beam.

:class:`RestWindow` keeps each sensor's readings of the last ``tare_s`` (m); their mean is the rest
position a tare subtracts from then on. :func:`occupied` says why the beam is not at rest over that window:
a load announced (from its first gate pulse) or on the beam, until ``settle_s`` after its exit;
:func:`at_rest` asks both, for every source that tares.
:class:`Tare` is a source's tare of readings already in metres (the simulated lasers): the offset it
subtracts, set on demand from its window.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence

import numpy as np

from movingmass_ros.core.arrays import Array, Flags


def occupied(loads: Sequence[tuple[str, float, float]], since_s: float, now_s: float) -> str:
    """Why the beam was not at rest between ``since_s`` and ``now_s`` ('' if it was): the first of ``loads``
    (name, from s, until s) whose time overlaps the window."""
    for name, start, end in loads:
        if start <= now_s and end >= since_s:
            return (f'{name} is announced or on the beam from {start:.2f} s to {end:.2f} s (now {now_s:.2f} s): '
                    'tare the empty beam at rest')
    return ''


class RestWindow:
    """The last readings of each sensor (m), ``samples`` at most, for its rest position.

    Args:
        n_sensors: the sensors.
        samples: readings kept per sensor (``tare_s`` times their rate).
    """

    def __init__(self, n_sensors: int, samples: int) -> None:
        self.samples = samples
        self.recent: list[deque[float]] = [deque(maxlen=samples) for _ in range(n_sensors)]

    def add(self, sensor: int, values: Iterable[float]) -> None:
        """Valid readings of ``sensor`` (m)."""
        self.recent[sensor].extend(values)

    def drop(self, sensor: int) -> None:
        """Forget ``sensor``'s readings: it read nothing valid for a tick (a rest needs an unbroken window)."""
        self.recent[sensor].clear()

    def clear(self) -> None:
        """Forget every reading (the readings' zero moved: a tare)."""
        for d in self.recent:
            d.clear()

    def rest(self) -> tuple[list[float], str]:
        """The mean reading of each sensor (m), and why there is none ('' if every sensor has at least half its
        window of readings)."""
        short = [f'sensor {i}: {len(d)} readings of {self.samples}' for i, d in enumerate(self.recent)
                 if len(d) < self.samples / 2]
        if short:
            return [], 'too few valid readings to tare (' + '; '.join(short) + ')'
        return [sum(d) / len(d) for d in self.recent], ''


def at_rest(window: RestWindow, loads: Sequence[tuple[str, float, float]], window_s: float,
            now_s: float) -> tuple[list[float], str]:
    """The rest of each sensor at ``now_s`` (:meth:`RestWindow.rest`), and why there is none: a load about in
    the last ``window_s`` (:func:`occupied`, said first), or a sensor short of readings."""
    rest, why = window.rest()
    return rest, occupied(loads, now_s - window_s, now_s) or why


class Tare:
    """The offset a source subtracts from its readings (m), set on demand to their rest.

    Args:
        n_sensors: the sensors.
        samples: readings averaged per sensor (``tare_s`` over the period).
        window_s: their time span, s.
        loads: (name, from s, until s) of each load: no tare while one is announced or on the beam.
    """

    def __init__(self, n_sensors: int, samples: int, window_s: float,
                 loads: Sequence[tuple[str, float, float]]) -> None:
        self.offset: Array = np.zeros(n_sensors)
        self.window = RestWindow(n_sensors, samples)
        self.window_s = window_s
        self.loads = list(loads)

    def take(self, w: Array, valid: Flags) -> None:
        """A tick's readings as published (tared), valid per sensor."""
        for i, ok in enumerate(np.asarray(valid, dtype=bool) & np.isfinite(w)):
            if ok:
                self.window.add(i, (float(w[i]),))
            else:
                self.window.drop(i)             # an unbroken window of valid readings, as on the rig

    def request(self, now_s: float) -> tuple[bool, str]:
        """A tare at ``now_s``: whether it was done, and what was subtracted or why not."""
        rest, why = at_rest(self.window, self.loads, self.window_s, now_s)
        if why:
            return False, why
        self.offset = self.offset + np.asarray(rest)
        self.window.clear()
        return True, ('rest ' + ', '.join(f'{r * 1e3:+.4f}' for r in rest) + ' mm subtracted, now '
                      + ', '.join(f'{r * 1e3:+.4f}' for r in self.offset) + ' mm in all')
