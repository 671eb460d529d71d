"""The gain schedule's cache file: a configuration's schedule (``core.schedule.GainSchedule``) stored as
.npz under a directory, keyed by the configuration's schedule digest, so controllers after the first skip
its design (about 2 s)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from movingmass_ros.core.schedule import GainSchedule, Progress
from movingmass_ros.params import RigConfig
from movingmass_ros.runtime.file_cache import cached as cached_file


def save(schedule: GainSchedule, path: Path) -> None:
    """Write ``schedule`` to an .npz file."""
    np.savez(path, masses=schedule.masses, speeds=schedule.speeds, tau=schedule.tau, gains=schedule.gains,
             ti_gain=schedule.ti_gain, design=schedule.design, digest=schedule.digest)


def load(path: Path) -> GainSchedule:
    """Read a schedule written by :func:`save`."""
    with np.load(path) as z:
        return GainSchedule(z['masses'], z['speeds'], z['tau'], z['gains'], z['ti_gain'], str(z['design']),
                            str(z['digest']))


def cached(cfg: RigConfig, cache_dir: Path, progress: Progress | None = None) -> GainSchedule:
    """The schedule of this configuration from ``cache_dir`` (keyed by the config hash), computed and
    stored there when missing or unreadable.

    Raises:
        ConfigError: the cache cannot be written.
    """
    digest = cfg.schedule_digest()

    def read(path: Path) -> GainSchedule | None:
        schedule = load(path)
        return schedule if schedule.digest == digest else None

    return cached_file(Path(cache_dir) / f'schedule-{digest}.npz', read,
                       lambda: GainSchedule.build(cfg, progress=progress), save, 'gain schedule cache')


def controller_schedule(cfg: RigConfig, cache_dir: str) -> tuple[GainSchedule, str]:
    """A controller's schedule: from ``cache_dir`` (:func:`cached`) or, with '' , built; and a sentence that
    says what it is and how long it took.

    Raises:
        ConfigError: the cache cannot be written.
    """
    started = time.monotonic()
    schedule = cached(cfg, Path(cache_dir)) if cache_dir else GainSchedule.build(cfg)
    ctl = cfg.controller
    return schedule, (f'{ctl.design} design, states {",".join(ctl.states)}; gain schedule {len(schedule.masses)} '
                      f'masses x {len(schedule.speeds)} speeds ({time.monotonic() - started:.2f} s), mode {ctl.mode}')
