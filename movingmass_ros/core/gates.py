"""Light gates -> load passages (paper 5.3: "two induction sensors before the mass enters").

Two gates in front of the beam, ``spacing_m`` apart, the second ``distance_to_beam_m`` before x = 0.
A load interrupts gate 1 then gate 2; the speed is spacing / (t2 - t1), the entry time
t2 + distance / v, the passage time t_f = L / v. Implausible events are rejected with a reason
and never start a time base: a pulse of gate 2 without gate 1, gate 1 twice (the second gate was
missed), a second trigger of a gate within the dead time (a bounce), a pair whose speed is outside
[min_speed, max_speed], or a gate 1 pulse that no gate 2 pulse follows in time (a lost pulse).
"""

from __future__ import annotations

from dataclasses import dataclass

from movingmass_ros.params import RigConfig

FIRST, SECOND = 0, 1


@dataclass(frozen=True)
class GateEvent:
    """The outcome of a pulse: an accepted passage or a rejection.

    Attributes:
        valid: accepted.
        reason: why rejected (empty when valid).
        passage_id: running number of accepted passages (0 for a rejection).
        t_first_s, t_second_s: pulse times (NaN when missing).
        speed_m_s, entry_s, traverse_s: the prediction (NaN for a rejection).
        decided_s: time the decision was taken.
    """

    valid: bool
    reason: str
    passage_id: int
    t_first_s: float
    t_second_s: float
    speed_m_s: float
    entry_s: float
    traverse_s: float
    decided_s: float


class PassageDetector:
    """State machine of the two gates. Feed it pulses in time order and poll it for timeouts.

    Args:
        spacing_m, distance_to_beam_m, min_speed_m_s, max_speed_m_s, dead_time_s: the gates.
        length_m: beam length L, for t_f.
    """

    def __init__(self, spacing_m: float, distance_to_beam_m: float, min_speed_m_s: float, max_speed_m_s: float,
                 dead_time_s: float, length_m: float) -> None:
        self.spacing = spacing_m
        self.distance = distance_to_beam_m
        self.v_min, self.v_max = min_speed_m_s, max_speed_m_s
        self.dead_time = dead_time_s
        self.length = length_m
        self.pending: float | None = None     # time of a gate-1 pulse waiting for its gate-2 pulse
        self.last = {FIRST: float('-inf'), SECOND: float('-inf')}
        self.passages = 0

    @classmethod
    def from_config(cls, cfg: RigConfig) -> PassageDetector:
        g = cfg.light_gates
        return cls(g.spacing_m, g.distance_to_beam_m, g.min_speed_m_s, g.max_speed_m_s, g.dead_time_s,
                   cfg.beam.length_m)

    @property
    def timeout_s(self) -> float:
        """Longest plausible time between the two pulses: spacing / min_speed."""
        return self.spacing / self.v_min

    def _reject(self, reason: str, now: float, t1: float = float('nan'), t2: float = float('nan')) -> GateEvent:
        assert reason, 'a rejection says why'
        nan = float('nan')
        return GateEvent(False, reason, 0, t1, t2, nan, nan, nan, now)

    def pulse(self, gate: int, t_s: float) -> GateEvent | None:
        """A pulse of gate FIRST or SECOND at t_s: a passage, a rejection, or None (waiting for gate 2)."""
        if gate not in (FIRST, SECOND):
            return self._reject(f'unknown gate {gate}', t_s)
        bounce = t_s - self.last[gate] < self.dead_time
        self.last[gate] = t_s
        if bounce:
            return self._reject(f'gate {gate + 1} triggered again within the dead time {self.dead_time:g} s', t_s)
        if gate == FIRST:
            if self.pending is not None:
                missed = self.pending
                self.pending = t_s
                return self._reject('gate 1 twice without gate 2 (gate 2 pulse missing)', t_s, t1=missed)
            self.pending = t_s
            return None
        if self.pending is None:
            return self._reject('gate 2 without gate 1 (gate 1 pulse missing or gates reversed)', t_s, t2=t_s)
        t1, self.pending = self.pending, None
        dt = t_s - t1
        speed = self.spacing / dt if dt > 0 else float('inf')
        if not self.v_min <= speed <= self.v_max:
            return self._reject(f'speed {speed:.3g} m/s outside {self.v_min:g}-{self.v_max:g} m/s', t_s, t1, t_s)
        self.passages += 1
        entry = t_s + self.distance / speed
        return GateEvent(True, '', self.passages, t1, t_s, speed, entry, self.length / speed, t_s)

    def poll(self, now_s: float) -> GateEvent | None:
        """A rejection when a gate-1 pulse has waited longer than :attr:`timeout_s` for gate 2."""
        if self.pending is not None and now_s - self.pending > self.timeout_s:
            t1, self.pending = self.pending, None
            return self._reject(f'no gate 2 pulse within {self.timeout_s:.3g} s of gate 1', now_s, t1=t1)
        return None
