"""Design studies: many closed-loop passages over a grid of loads, controllers, beliefs, settings and seeds.

A passage is one load (mass, speed) under one controller, with the controller's belief of the load
off by a mass and a speed error (the gates report the believed speed), with one configuration
override of the grid (``--set NAME=V1,V2``: model and plant alike), one truth of the plant apart from
the model (``--truth-set NAME=V1,V2``: the plant alone, ``movingmass_ros.truth``) and one noise seed.
Passages are grouped by (override, truth, load): a group builds its truth plant once (its tick maps
depend on the load, not on the controller), its preview design and one gain schedule per belief, and
runs its no-control passage as the reference the others are measured against (once: at 0 V the sensors' noise
never reaches the beam, so every seed has the same one). A group's preview passages are stepped together
(``core.simulate.simulate_previews``), those that differ only in their seed with one plan. Groups run on ``jobs``
processes.

Every peak is the truth between samples (every integration piece, ``SimResult.w_fine``) while the
load is on the beam; ``peak_beam`` is over the whole beam (61 points). ``stable``: every value is
finite and, over the last ``STABLE_TAIL_S`` of the run (the load gone for ``simulation.t_after_s``),
the deflection at the sensors is below ``STABLE_FRACTION`` of the passage's peak: the vibration dies
out instead of growing.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from movingmass_ros.core.beam import Load
from movingmass_ros.core.plant import Scenario
from movingmass_ros.core.preview import PreviewDesign, PreviewPlan
from movingmass_ros.core.preview_law import PlanRequest
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.simulate import Belief, SimResult, gains_for, simulate, simulate_previews
from movingmass_ros.errors import ConfigError
from movingmass_ros.parallel import cluster_map, parallel_map
from movingmass_ros.params import CONTROLS, RigConfig
from movingmass_ros.runtime.maps_cache import cached_plant
from movingmass_ros.truth import truth_config

STABLE_TAIL_S = 0.1
"""s at the end of the run over which the remaining vibration is judged."""
STABLE_FRACTION = 0.25
"""The remaining vibration must be below this fraction of the passage's peak."""


@dataclass(frozen=True)
class Grid:
    """What a sweep crosses. Errors are fractions (0.2 = the controller believes 20 % more)."""

    masses_kg: tuple[float, ...]
    speeds_m_s: tuple[float, ...]
    controls: tuple[str, ...]
    mass_errors: tuple[float, ...] = (0.0,)
    speed_errors: tuple[float, ...] = (0.0,)
    sets: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    seeds: int = 1
    noise_m: float | None = None
    truths: tuple[tuple[str, tuple[Any, ...]], ...] = ()

    def __post_init__(self) -> None:
        unknown = [c for c in self.controls if c not in CONTROLS]
        if unknown:
            raise ConfigError(f'control {unknown[0]!r}: expected one of {", ".join(CONTROLS)}')
        for name, values in (('mass', self.masses_kg), ('speed', self.speeds_m_s)):
            bad = [v for v in values if not (math.isfinite(v) and v > 0)]
            if not values or bad:
                raise ConfigError(f'--{name} {bad[0] if bad else "(none)"}: expected numbers > 0')
        for name, errors in (('mass', self.mass_errors), ('speed', self.speed_errors)):
            bad = [e for e in errors if not (math.isfinite(e) and e > -1.0)]
            if bad:
                raise ConfigError(f'--belief-{name}-error {bad[0]}: expected a fraction > -1 (0.2 = 20 % high)')
        if self.seeds < 1:
            raise ConfigError(f'--seeds {self.seeds}: expected >= 1')
        if self.noise_m is not None and not (math.isfinite(self.noise_m) and self.noise_m >= 0):
            raise ConfigError(f'--noise {self.noise_m}: expected >= 0 m')

    def overrides(self) -> list[dict[str, Any]]:
        """Every combination of the --set values (one empty dict without --set)."""
        return _combinations(self.sets)

    def truth_overlays(self) -> list[dict[str, Any]]:
        """Every combination of the --truth-set values: the plant's values apart from the model ({} without)."""
        return _combinations(self.truths)


def _combinations(axes: tuple[tuple[str, tuple[Any, ...]], ...]) -> list[dict[str, Any]]:
    names = [name for name, _values in axes]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(v for _n, v in axes))]


@dataclass(frozen=True)
class Group:
    """The passages of one (override, truth, load): they share the truth plant and the references."""

    overrides: Mapping[str, Any]
    truth: Mapping[str, Any]
    mass_kg: float
    speed_m_s: float
    controls: tuple[str, ...]
    beliefs: tuple[tuple[float, float], ...]      # (mass error, speed error)
    seeds: tuple[int, ...]
    noise_m: float | None

    def passages(self) -> int:
        controlled = [c for c in self.controls if c != 'none']
        return len(self.seeds) * (1 + len(controlled) * len(self.beliefs))


@dataclass
class SweepResult:
    """One row per passage (``rows``), the grid's totals, and the sensors' positions (keys of the peaks)."""

    rows: list[dict[str, Any]]
    simulated_s: float
    wall_s: float
    positions: tuple[str, ...] = ()
    set_names: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)
    truth_names: tuple[str, ...] = ()       # the --truth-set axes: a column 'truth.NAME' each

    @property
    def rtf(self) -> float:
        """Simulated seconds (summed over passages) per wall second."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


def groups(grid: Grid, base_seed: int) -> list[Group]:
    """The grid's work, a group per (override, truth, mass, speed)."""
    beliefs = tuple(itertools.product(grid.mass_errors, grid.speed_errors))
    seeds = tuple(base_seed + i for i in range(grid.seeds))
    return [Group(o, truth, m, v, grid.controls, beliefs, seeds, grid.noise_m)
            for o in grid.overrides() for truth in grid.truth_overlays() for m in grid.masses_kg
            for v in grid.speeds_m_s]


def _peaks(cfg: RigConfig, result: SimResult) -> tuple[list[float], float, bool]:
    """Peaks per sensor on the beam (truth between samples), over the beam, and the stability verdict."""
    metrics = result.metrics()
    per_sensor = list(metrics['peak_deflection_truth_on_beam'].values())
    tail = np.abs(result.w_fine[result.t_fine >= result.t_fine[-1] - STABLE_TAIL_S])
    finite = bool(np.all(np.isfinite(result.w_fine)) and np.all(np.isfinite(result.u)))
    stable = finite and float(tail.max(initial=0.0)) < STABLE_FRACTION * max(max(per_sensor), 1e-12)
    return per_sensor, float(metrics['peak_deflection_beam']), stable


def run_group(cfg: RigConfig, group: Group, maps_cache: str = '',
              design: PreviewDesign | None = None) -> tuple[list[dict[str, Any]], float]:
    """The rows of a group's passages, and the time simulated for them (s: the reference once); the truth maps
    from ``maps_cache`` (a directory, ``runtime.maps_cache``) when given; ``design``: the preview design of the
    group's configuration when it is made already (:func:`sweep` makes one per override, before it forks)."""
    cfg = cfg.updated(dict(group.overrides)) if group.overrides else cfg
    scenario = Scenario.single(cfg, group.mass_kg, group.speed_m_s)
    truth = truth_config(cfg, group.truth)          # the rig; the controller designs on cfg
    plant = cached_plant(truth, scenario, maps_cache)
    preview = (design if design is not None else PreviewDesign(cfg)) if 'preview' in group.controls else None
    schedules: dict[tuple[float, float], GainSchedule] = {}

    def schedule(belief: Belief) -> GainSchedule:
        key = (belief.mass_factor, belief.speed_factor)
        if key not in schedules:
            schedules[key] = gains_for(cfg, [Load(group.mass_kg * key[0], group.speed_m_s * key[1])], 'exact')
        return schedules[key]

    plans: dict[PlanRequest, PreviewPlan] = {}      # a belief's plan is the same for every seed
    done: dict[tuple[str, int, tuple[float, float]], SimResult] = {}
    if preview is not None:                          # every preview passage of the group stepped together
        keys = [('preview', seed, errors) for seed in group.seeds for errors in group.beliefs]
        done.update(zip(keys, simulate_previews(cfg, scenario, [(_belief(errors), seed) for _c, seed, errors in keys],
                                                plant=plant, preview=preview, noise_m=group.noise_m, plans=plans),
                        strict=True))
    uncontrolled: SimResult | None = None            # at 0 V the noise never reaches the beam: one for every seed
    rows, simulated = [], 0.0
    for seed in group.seeds:
        runs = [('none', (0.0, 0.0))] + [(c, b) for c in group.controls if c != 'none' for b in group.beliefs]
        reference: tuple[list[float], float] | None = None
        for control, (mass_error, speed_error) in runs:
            belief = _belief((mass_error, speed_error))
            key = (control, seed, (mass_error, speed_error))
            if control == 'none' and uncontrolled is not None:
                result = uncontrolled
            else:
                result = done[key] if key in done else simulate(
                    cfg, scenario, control, plant=plant, noise_m=group.noise_m, seed=seed,
                    schedule=schedule(belief) if control in ('ti', 'tv') else None, belief=belief)
                simulated += result.t.size * cfg.controller.period_s
                uncontrolled = result if control == 'none' else uncontrolled
            per_sensor, beam, stable = _peaks(cfg, result)
            reference = reference or (per_sensor, beam)
            if control == 'none' and 'none' not in group.controls:
                continue                                           # the reference only
            metrics = result.metrics()
            rows.append({
                'mass_kg': group.mass_kg, 'speed_m_s': group.speed_m_s, 'control': control,
                'belief_mass_error': mass_error, 'belief_speed_error': speed_error, **group.overrides,
                **{f'truth.{name}': value for name, value in group.truth.items()},
                'seed': seed, 'noise_m': cfg.simulation.sensor_noise_m if group.noise_m is None else group.noise_m,
                'peak_m': per_sensor, 'peak_beam_m': beam,
                'peak_pct': [100.0 * p / r if r > 0 else math.nan for p, r in zip(per_sensor, reference[0],
                                                                                  strict=True)],
                'peak_beam_pct': 100.0 * beam / reference[1] if reference[1] > 0 else math.nan,
                'peak_voltage_v': metrics['peak_voltage'], 'control_energy_v2s': metrics['control_energy'],
                'saturation_time_s': metrics['saturation_time'], 'stable': stable,
            })
    return rows, simulated


def _belief(errors: tuple[float, float]) -> Belief:
    """The belief of a (mass error, speed error) of the grid."""
    return Belief(1.0 + errors[0], 1.0 + errors[1])


def _run_one(args: tuple[RigConfig, Group, str, PreviewDesign | None]) -> tuple[list[dict[str, Any]], float]:
    return run_group(*args)


def sweep(cfg: RigConfig, grid: Grid, jobs: int = 1,
          progress: Callable[[int, int, str], None] | None = None, scheduler: str | None = None,
          maps_cache: str = '') -> SweepResult:
    """Run every passage of the grid on ``jobs`` processes (1: here), or with ``scheduler`` on the workers of
    that Dask cluster (a task per group: one load's passages, its seeds, controllers and beliefs); the truth
    maps from the directory ``maps_cache`` when given (computed and stored there the first time)."""
    for overrides in grid.overrides():        # every combination must validate before the first passage
        for truth in grid.truth_overlays():
            truth_config(cfg.updated(overrides), truth)
    work = groups(grid, cfg.simulation.seed)
    total = sum(g.passages() for g in work)
    start = time.monotonic()
    rows: list[dict[str, Any]] = []
    simulated = 0.0
    done = 0
    designs = [(o, PreviewDesign(cfg.updated(o) if o else cfg)) for o in grid.overrides()] \
        if 'preview' in grid.controls else []          # made once here: the groups of an override share it
    tasks = [(cfg, g, maps_cache, next((d for o, d in designs if o == g.overrides), None)) for g in work]
    results = cluster_map(_run_one, tasks, scheduler) if scheduler else parallel_map(_run_one, tasks, jobs)
    for group, (group_rows, group_s) in zip(work, results, strict=True):
        rows += group_rows
        simulated += group_s
        done += group.passages()
        if progress is not None:
            progress(done, total, f'passages ({group.mass_kg:g} kg, {group.speed_m_s:g} m/s)')
    positions = tuple(f'{x:g}' for x in cfg.sensors.positions_m)
    return SweepResult(rows, simulated, time.monotonic() - start, positions, tuple(n for n, _v in grid.sets),
                       {'passages': total, 'jobs': jobs, 'scheduler': scheduler or ''},
                       tuple(n for n, _v in grid.truths))
