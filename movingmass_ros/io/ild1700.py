"""Micro-Epsilon optoNCDT ILD1700 laser sensors over RS422: byte stream -> distances -> deflections.

Binary output (ILD1700 manual, "Serial Interface RS422"): each value is two bytes, the high byte
first with bit 7 = 1 and D13..D7 in bits 6..0, then the low byte with bit 7 = 0 and D6..D0. The 14-bit
digital value d gives the distance x [mm] = (d * 1.02 / 16368 - 0.01) * MR with MR the measuring
range in mm; 16370..16383 are error codes (no target, too close, too far, ...). The decoder pairs
bytes by their flag bits, so a lost byte costs one value and the stream resynchronises at once.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

ERROR_CODES = range(16370, 16384)
VALUE_MAX = 16368
RATES_HZ = (2500.0, 1250.0, 625.0, 312.5)


def encode(value: int) -> bytes:
    """The two bytes the sensor sends for a 14-bit value (used by the emulator in the tests)."""
    if not 0 <= value < 2**14:
        raise ValueError(f'value {value}: expected 0..16383')
    return bytes((0x80 | (value >> 7), value & 0x7F))


def distance_m(value: int, range_m: float) -> float:
    """Distance of a digital value (not an error code), m: (d * 1.02 / 16368 - 0.01) * MR."""
    return (value * 1.02 / VALUE_MAX - 0.01) * range_m


class Decoder:
    """Stream decoder: feed it bytes as they arrive, get complete 14-bit values.

    Attributes:
        dropped: bytes discarded while resynchronising (a lost byte shows here).
    """

    def __init__(self) -> None:
        self._high: int | None = None
        self.dropped = 0

    def feed(self, data: bytes) -> list[int]:
        out: list[int] = []
        for byte in data:
            if byte & 0x80:
                if self._high is not None:
                    self.dropped += 1        # a high byte whose low byte never came
                self._high = byte & 0x7F
            elif self._high is None:
                self.dropped += 1            # a low byte without its high byte
            else:
                out.append((self._high << 7) | byte)
                self._high = None
        return out


@dataclass(frozen=True)
class TickReading:
    """One sensor over one control tick: mean deflection (m), validity, samples averaged, why invalid."""

    deflection_m: float
    valid: bool
    samples: int
    reason: str


class TickAverager:
    """Collects one sensor's values between ticks; averages them into a tared deflection per tick.

    Args:
        range_m: measuring range MR, m.
        direction: +1 if a growing distance is an upward deflection, -1 otherwise.
        range_margin_m: |deflection| beyond this is out of range (invalid).
    """

    def __init__(self, range_m: float, direction: float, range_margin_m: float) -> None:
        self.range_m = range_m
        self.direction = direction
        self.margin = range_margin_m
        self._sum = 0.0
        self._n = 0
        self._errors = 0
        self.tare_m: float | None = None

    def add(self, values: Iterable[int]) -> None:
        for v in values:
            if v in ERROR_CODES:
                self._errors += 1
            else:
                self._sum += distance_m(v, self.range_m)
                self._n += 1

    def samples(self, values: Iterable[int]) -> list[float]:
        """Each value as a tared deflection, m (NaN for an error code, and before the tare)."""
        nan = float('nan')
        if self.tare_m is None:
            return [nan for _ in values]
        return [nan if v in ERROR_CODES else self.direction * (distance_m(v, self.range_m) - self.tare_m)
                for v in values]

    def set_tare(self, distances_m: list[float]) -> None:
        """The rest position: the mean distance of the samples taken at start."""
        self.tare_m = sum(distances_m) / len(distances_m)

    def take(self) -> TickReading:
        """The reading of the tick that just ended; starts the next one."""
        n, total, errors = self._n, self._sum, self._errors
        self._sum, self._n, self._errors = 0.0, 0, 0
        nan = float('nan')
        if errors:
            return TickReading(nan, False, n, f'{errors} error code(s)')
        if n == 0:
            return TickReading(nan, False, 0, 'no sample in the tick')
        if self.tare_m is None:
            return TickReading(nan, False, n, 'not tared')
        w = self.direction * (total / n - self.tare_m)
        if abs(w) > self.margin:
            return TickReading(w, False, n, f'deflection {w:.4g} m out of range')
        return TickReading(w, True, n, '')
