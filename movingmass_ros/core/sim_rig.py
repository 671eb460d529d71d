"""What the simulated rig emits besides the beam's deflection at the ticks: the light gates' pulses and the
loads' masses of a scenario (with its gate faults), as the ticks reach them, and the lasers' samples within
a tick."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.faults import Faults
from movingmass_ros.core.plant import SampledPlant, Scenario, gate_lead_s
from movingmass_ros.core.sensors import SimulatedSensors
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import RigConfig


def raw_sample_times(cfg: RigConfig) -> Array:
    """The raw samples' times within a tick (s from its start; none when ``simulation.raw_rate_hz`` is 0).

    Raises:
        ConfigError: a rate that does not give a whole number of samples per tick.
    """
    rate, T = cfg.simulation.raw_rate_hz, cfg.controller.period_s
    if rate == 0.0:
        return np.zeros(0)
    n = round(rate * T)
    if n < 1 or abs(n - rate * T) > 1e-6:
        raise ConfigError(f'simulation.raw_rate_hz {rate:g} Hz: {rate * T:g} samples per {T * 1e3:g} ms tick '
                          '(expected a whole number)')
    return np.arange(n) / rate


def scenario_events(cfg: RigConfig, scenario: Scenario) -> list[tuple[float, str, int, float]]:
    """(time, kind, index, value) of the light-gate pulses ('gate', gate 0/1) and the masses ('mass',
    announced at the first pulse) of every load, in time order."""
    g = cfg.light_gates
    events = []
    for i, ld in enumerate(scenario.loads):
        first = ld.entry_s - gate_lead_s(cfg, ld.speed_m_s)
        second = ld.entry_s - g.distance_to_beam_m / ld.speed_m_s
        events += scenario.faults.apply_gates(
            i, [(first, 'mass', 0, ld.mass_kg), (first, 'gate', 0, 0.0), (second, 'gate', 1, 0.0)],
            g.spacing_m, ld.speed_m_s)
    return sorted(events, key=lambda e: (e[0], e[1] != 'mass'))


def subscriber_counts(pairs: tuple[str, ...]) -> dict[str, int]:
    """The subscribers a plant waits for before it starts (``sim_plant.expected_subscribers``: '/topic=count').

    Raises:
        ConfigError: an entry that is not '/topic=count' (named).
    """
    out = {}
    for pair in pairs:
        topic, _, count = pair.partition('=')
        if not topic.startswith('/') or not count.isdigit():
            raise ConfigError(f'sim_plant.expected_subscribers: {pair!r}: expected /topic=count')
        out[topic] = int(count)
    return out


@dataclass(frozen=True)
class RigEvent:
    """A gate pulse (``kind`` 'gate': ``gate`` 0 or 1, its ``sequence`` number from 1) or a load's mass
    announced (``kind`` 'mass', ``mass_kg``) at ``t_s``."""

    t_s: float
    kind: str
    gate: int = 0
    sequence: int = 0
    mass_kg: float = float('nan')


class RigEvents:
    """A scenario's gate pulses and masses (``scenario_events``), taken in time order as the ticks reach them."""

    def __init__(self, cfg: RigConfig, scenario: Scenario) -> None:
        self.events = scenario_events(cfg, scenario)
        self.next = 0
        self.sequence = [0, 0]

    def due(self, t_s: float) -> list[RigEvent]:
        """The events at or before t_s not taken yet."""
        out = []
        while self.next < len(self.events) and self.events[self.next][0] <= t_s + 1e-12:
            t_event, kind, index, value = self.events[self.next]
            self.next += 1
            if kind == 'mass':
                out.append(RigEvent(t_event, 'mass', mass_kg=value))
            else:
                self.sequence[index] += 1
                out.append(RigEvent(t_event, 'gate', gate=index, sequence=self.sequence[index]))
        return out


def load_windows(cfg: RigConfig, scenario: Scenario) -> list[tuple[str, float, float]]:
    """(name, from, until) of each load: from its first gate pulse to ``controller.preview_settle_s`` after its
    exit (scenario time, s): while it is announced or on the beam."""
    settle, length = cfg.controller.preview_settle_s, cfg.beam.length_m
    return [(f'load {i + 1} ({ld.mass_kg:g} kg)', ld.entry_s - gate_lead_s(cfg, ld.speed_m_s),
             ld.exit_s(length) + settle) for i, ld in enumerate(scenario.loads)]


def raw_deflection(plant: SampledPlant, k: int, x: Array, u: float, u_before: float, times_s: Array,
                   sensors: SimulatedSensors, faults: Faults) -> Array:
    """The lasers' samples (samples x sensors, m) at ``times_s`` within tick k, from state ``x`` with the
    voltages of the tick: the truth with the sensors' noise and the scenario's sensor faults (invalid: NaN)."""
    states = plant.within_tick(k, x, u, u_before, times_s)
    w = np.array([sensors.read(row) for row in states @ plant.C_sensors.T])
    if faults.sensors:            # a scenario without sensor faults costs the tick nothing here
        for i, (ti, row) in enumerate(zip(times_s, w, strict=True)):
            faulted, valid, _published = faults.apply_sensors(float(ti), row)
            w[i] = np.where(valid, faulted, np.nan)
    return w
