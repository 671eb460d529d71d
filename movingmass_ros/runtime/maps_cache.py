"""The truth maps' cache: a scenario's sampled maps (``core.ltv.SampledMaps``: the exponentials of every loaded
tick, the costliest fixed work of a passage) stored as .npz under a directory, keyed by
``SampledPlant.maps_digest`` (the truth model, the ticks, the loads), so a study that changes the controller,
the beliefs or the noise computes them once (`movingmass sweep --maps-cache DIR`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from movingmass_ros.core.ltv import SampledMaps
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.params import RigConfig
from movingmass_ros.runtime.file_cache import cached

_FIELDS = tuple(f.name for f in dataclasses.fields(SampledMaps))


def save(maps: SampledMaps, path: Path) -> None:
    """Write ``maps`` to an .npz file."""
    np.savez(path, **{name: getattr(maps, name) for name in _FIELDS})


def load(path: Path) -> SampledMaps:
    """Read maps written by :func:`save`."""
    with np.load(path) as z:
        return SampledMaps(**{name: z[name] for name in _FIELDS})


def cached_plant(cfg: RigConfig, scenario: Scenario, cache_dir: Path | str) -> SampledPlant:
    """The truth plant of ``cfg`` over ``scenario`` with its maps from ``cache_dir``, computed and stored there
    when missing or unreadable; computed alone when ``cache_dir`` is empty (no cache).

    Raises:
        ConfigError: the cache cannot be written.
    """
    if not cache_dir:
        return SampledPlant(cfg, scenario)
    maps = cached(Path(cache_dir) / f'maps-{SampledPlant.maps_digest(cfg, scenario)}.npz', load,
                  lambda: SampledPlant(cfg, scenario).maps, save, 'truth maps cache')
    return SampledPlant(cfg, scenario, maps)
