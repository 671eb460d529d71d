"""The shaker output stage: saturation and the command watchdog (fail safe to 0 V).

As in ros2_control's diff_drive_controller, staleness is judged by the time passed in: when no fresh
command has arrived for ``timeout_s``, the output ramps linearly from its last value to 0 V over
``ramp_s`` and stays there until a fresh command comes. Non-finite commands are replaced by 0 V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

OK, RAMPING, TRIPPED = 0, 1, 2

FAULT_STALE, FAULT_SATURATED, FAULT_NONFINITE, FAULT_BACKEND, FAULT_LATE, FAULT_INACTIVE = 1, 2, 4, 8, 16, 32


@dataclass(frozen=True)
class Output:
    """What to apply: voltage (V), watchdog state (OK, RAMPING, TRIPPED), fault bits, command age (s)."""

    voltage: float
    watchdog: int
    faults: int
    command_age_s: float


class ShakerOutput:
    """Args: limit_v (u_0), timeout_s, ramp_s."""

    def __init__(self, limit_v: float, timeout_s: float, ramp_s: float) -> None:
        self.limit = limit_v
        self.timeout = timeout_s
        self.ramp = ramp_s
        self.command_v = 0.0
        self.command_t: float | None = None
        self.voltage = 0.0
        self._ramp_from = 0.0

    def command(self, voltage_v: float, t_s: float, age_s: float = 0.0) -> Output:
        """A command arriving at t_s, ``age_s`` old (from its sample's stamp to t_s; NaN: unknown).

        Younger than the timeout (or of unknown age): saturated (or 0 V if not finite), applied, and
        its age reported as the output's. Older: history (a backlog, or a loop running late), not
        applied: the output stays what `tick` gives, with FAULT_LATE and the refused command's age."""
        if age_s > self.timeout:
            held = self.tick(t_s)
            return Output(held.voltage, held.watchdog, held.faults | FAULT_LATE, age_s)
        faults = 0
        if not math.isfinite(voltage_v):
            voltage_v, faults = 0.0, FAULT_NONFINITE
        elif abs(voltage_v) > self.limit:
            voltage_v, faults = math.copysign(self.limit, voltage_v), FAULT_SATURATED
        self.command_v, self.command_t = voltage_v, t_s
        self.voltage = voltage_v
        return Output(self.voltage, OK, faults, age_s)

    def stop(self) -> Output:
        """0 V now, as if no command had come (the driver is not active): a fresh command starts again."""
        self.command_v, self.command_t, self.voltage, self._ramp_from = 0.0, None, 0.0, 0.0
        return Output(0.0, TRIPPED, FAULT_INACTIVE, math.nan)

    def tick(self, t_s: float) -> Output:
        """The output at t_s without a new command: held while fresh, ramped to 0 V once stale."""
        if self.command_t is None:
            return Output(0.0, TRIPPED, FAULT_STALE, math.inf)
        age = t_s - self.command_t
        if age <= self.timeout:
            self._ramp_from = self.voltage
            return Output(self.voltage, OK, 0, age)
        into = age - self.timeout
        if self.ramp > 0 and into < self.ramp:
            self.voltage = self._ramp_from * (1.0 - into / self.ramp)
            return Output(self.voltage, RAMPING, FAULT_STALE, age)
        self.voltage = 0.0
        return Output(0.0, TRIPPED, FAULT_STALE, age)
