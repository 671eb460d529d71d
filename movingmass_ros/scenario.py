"""Load scenarios: which masses cross the beam, how fast, and when.

A scenario file is YAML::

    loads:                       # one entry per ball, any order
      - {mass_kg: 0.509, speed_m_s: 0.3, entry_s: 0.6}   # entry_s: time it reaches x = 0 (its light-gate
      - {mass_kg: 0.261, speed_m_s: 0.55, entry_s: 1.6}  #   pulses come before: entry_s >= (spacing + distance)/v)
    t_after_s: 1.0               # optional: simulated time after the last exit (default simulation.t_after_s)
                                 #   (loads: [] with t_after_s: the empty beam that long, e.g. an excitation)
    faults:                      # optional: what the simulated rig does wrong (core/faults.py)
      sensors:                   #   kind: nan, inf, error, out_of_range, stop; sensors: indices (default all)
        - {kind: nan, start_s: 1.2, duration_s: 0.15, sensors: [1]}   # duration_s: .inf for ever
      gates:                     #   kind: drop_first, drop_second, reverse, double, speed (with factor)
        - {kind: speed, load: 0, factor: 3.0}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from movingmass_ros.core.beam import Load
from movingmass_ros.core.faults import GATE_KINDS, SENSOR_KINDS, Faults, GateFault, SensorFault
from movingmass_ros.core.plant import Scenario, gate_lead_s
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import RigConfig
from movingmass_ros.yaml_file import read_yaml

_FIELDS = ('mass_kg', 'speed_m_s', 'entry_s')


def _number(where: str, value: Any, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f'{where} = {value!r}: expected a finite number')
    if positive and value <= 0:
        raise ConfigError(f'{where} = {value!r}: expected > 0')
    if not positive and value < 0:
        raise ConfigError(f'{where} = {value!r}: expected >= 0')
    return float(value)


def scenario_from_dict(doc: Mapping[str, Any], cfg: RigConfig, source: str = 'scenario') -> Scenario:
    """A validated scenario from its YAML form.

    Raises:
        ConfigError: a missing or bad field (the message names the load and the field).
    """
    if not isinstance(doc, Mapping) or not isinstance(doc.get('loads'), list):
        raise ConfigError(f'{source}: expected a mapping with a list "loads"')
    if not doc['loads'] and not (isinstance(doc.get('t_after_s'), (int, float)) and doc['t_after_s'] > 0):
        raise ConfigError(f'{source}: no loads and no t_after_s > 0: an empty scenario (the empty beam needs its '
                          'duration as t_after_s)')
    unknown = sorted(set(doc) - {'loads', 't_after_s', 'faults'})
    if unknown:
        raise ConfigError(f'{source}: unknown key {unknown[0]!r}')
    loads = []
    for i, entry in enumerate(doc['loads']):
        if not isinstance(entry, Mapping):
            raise ConfigError(f'{source}: loads[{i}] is not a mapping')
        extra = sorted(set(entry) - set(_FIELDS))
        if extra:
            raise ConfigError(f'{source}: loads[{i}].{extra[0]}: unknown field (expected {", ".join(_FIELDS)})')
        for key in _FIELDS:
            if key not in entry:
                raise ConfigError(f'{source}: loads[{i}].{key}: missing')
        loads.append(Load(_number(f'{source}: loads[{i}].mass_kg', entry['mass_kg'], True),
                          _number(f'{source}: loads[{i}].speed_m_s', entry['speed_m_s'], True),
                          _number(f'{source}: loads[{i}].entry_s', entry['entry_s'], False)))
    for i, ld in enumerate(loads):
        first_pulse = ld.entry_s - gate_lead_s(cfg, ld.speed_m_s)
        if first_pulse < 0.0:
            raise ConfigError(f'{source}: loads[{i}].entry_s = {ld.entry_s:g}: its first light-gate pulse would come '
                              f'at {first_pulse:.3g} s, before the start; expected entry_s >= '
                              f'{gate_lead_s(cfg, ld.speed_m_s):.3g} s')
    after = _number(f'{source}: t_after_s', doc['t_after_s'], False) if 't_after_s' in doc else cfg.simulation.t_after_s
    last_exit = max((ld.exit_s(cfg.beam.length_m) for ld in loads), default=0.0)
    faults = _faults(doc.get('faults', {}), len(loads), len(cfg.sensors.positions_m), source)
    return Scenario(tuple(sorted(loads, key=lambda ld: ld.entry_s)), last_exit + after, faults)


def _entries(doc: Any, key: str, source: str) -> list[Mapping[str, Any]]:
    entries = doc.get(key, [])
    if not isinstance(entries, list) or not all(isinstance(e, Mapping) for e in entries):
        raise ConfigError(f'{source}: faults.{key}: expected a list of mappings')
    return entries


def _kind(where: str, entry: Mapping[str, Any], kinds: tuple[str, ...]) -> str:
    if entry.get('kind') not in kinds:
        raise ConfigError(f'{where}.kind = {entry.get("kind")!r}: expected one of {", ".join(kinds)}')
    return entry['kind']


def _faults(doc: Any, n_loads: int, n_sensors: int, source: str) -> Faults:
    if not isinstance(doc, Mapping) or set(doc) - {'sensors', 'gates'}:
        raise ConfigError(f'{source}: faults: expected a mapping with "sensors" and/or "gates"')
    sensors = []
    for i, e in enumerate(_entries(doc, 'sensors', source)):
        where = f'{source}: faults.sensors[{i}]'
        kind = _kind(where, e, SENSOR_KINDS)
        duration = e.get('duration_s')
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration > 0:
            raise ConfigError(f'{where}.duration_s = {duration!r}: expected > 0 (.inf: for ever)')
        idx = e.get('sensors', [])
        if not isinstance(idx, list) or any(not isinstance(j, int) or not 0 <= j < n_sensors for j in idx):
            raise ConfigError(f'{where}.sensors = {idx!r}: expected indices 0..{n_sensors - 1}')
        sensors.append(SensorFault(kind, _number(f'{where}.start_s', e.get('start_s'), False), float(duration),
                                   tuple(idx)))
    gates = []
    for i, e in enumerate(_entries(doc, 'gates', source)):
        where = f'{source}: faults.gates[{i}]'
        kind = _kind(where, e, GATE_KINDS)
        load = e.get('load')
        if not isinstance(load, int) or not 0 <= load < n_loads:
            raise ConfigError(f'{where}.load = {load!r}: expected a load index 0..{n_loads - 1}')
        gates.append(GateFault(kind, load, _number(f'{where}.factor', e.get('factor', 1.0), True)))
    return Faults(tuple(sensors), tuple(gates))


def load_scenario(path: Path | str, cfg: RigConfig) -> Scenario:
    """Read a scenario file.

    Raises:
        ConfigError: unreadable, not YAML, or invalid.
    """
    doc = read_yaml(path, 'scenario')
    return scenario_from_dict(doc, cfg, str(path))


def scenario_to_dict(scenario: Scenario, cfg: RigConfig) -> dict[str, Any]:
    """The YAML form of a scenario (inverse of :func:`scenario_from_dict`)."""
    last_exit = max((ld.exit_s(cfg.beam.length_m) for ld in scenario.loads), default=0.0)
    out: dict[str, Any] = {
        'loads': [{'mass_kg': ld.mass_kg, 'speed_m_s': ld.speed_m_s, 'entry_s': ld.entry_s} for ld in scenario.loads],
        't_after_s': max(0.0, scenario.duration_s - last_exit)}
    f = scenario.faults
    if f.sensors or f.gates:
        out['faults'] = {
            'sensors': [{'kind': s.kind, 'start_s': s.start_s, 'duration_s': s.duration_s, 'sensors': list(s.sensors)}
                        for s in f.sensors],
            'gates': [{'kind': g.kind, 'load': g.load, 'factor': g.factor} for g in f.gates]}
    return out
