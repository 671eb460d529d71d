"""The truth maps' cache (runtime/maps_cache.py): a cached plant's maps are the computed ones exactly, the second
plant of a load reads them from the file, another load or truth gets its own, and a sweep with the cache gives
the rows of one without."""

import dataclasses

import numpy as np
import pytest

from movingmass_ros import params
from movingmass_ros.analysis.sweep import Grid, sweep
from movingmass_ros.core.ltv import SampledMaps
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.runtime.maps_cache import cached_plant


@pytest.fixture(scope='module')
def cfg():
    return params.load()


def _same(a: SampledMaps, b: SampledMaps) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(SampledMaps))


def test_a_cached_plant_has_the_computed_maps_and_the_second_reads_them_from_the_file(cfg, tmp_path):
    scenario = Scenario.single(cfg, 0.371, 0.55)
    fresh = SampledPlant(cfg, scenario)
    first = cached_plant(cfg, scenario, tmp_path)
    (file,) = tmp_path.glob('maps-*.npz')
    file_bytes = file.stat().st_size
    second = cached_plant(cfg, scenario, tmp_path)
    print(f'{file.name}: {file_bytes / 1e6:.1f} MB for {fresh.n_ticks} ticks')
    assert _same(first.maps, fresh.maps) and _same(second.maps, fresh.maps)
    x = np.zeros(fresh.model.n_states)
    for k in range(fresh.n_ticks):
        x_fresh, x = fresh.step(k, x, 0.5), second.step(k, x, 0.5)
        assert np.array_equal(x, x_fresh)


def test_another_load_or_truth_gets_its_own_maps_and_a_controller_setting_keeps_them(cfg, tmp_path):
    scenario = Scenario.single(cfg, 0.371, 0.55)
    digests = {SampledPlant.maps_digest(cfg, scenario),
               SampledPlant.maps_digest(cfg, Scenario.single(cfg, 0.509, 0.55)),
               SampledPlant.maps_digest(cfg.updated({'shaker.force_constant': 2 * cfg.shaker.force_constant}),
                                        scenario)}
    assert len(digests) == 3
    assert SampledPlant.maps_digest(cfg.updated({'controller.r_weight': 2 * cfg.controller.r_weight}), scenario) \
        == SampledPlant.maps_digest(cfg, scenario)


def test_a_sweep_with_the_cache_gives_the_rows_of_one_without(cfg, tmp_path):
    grid = Grid(masses_kg=(0.261, 0.509), speeds_m_s=(0.55,), controls=('tv', 'preview'), mass_errors=(0.0, 0.2),
                speed_errors=(0.0,), sets=(), seeds=1, noise_m=1e-6)
    plain = sweep(cfg, grid)
    cold = sweep(cfg, grid, maps_cache=str(tmp_path))
    warm = sweep(cfg, grid, maps_cache=str(tmp_path))
    print(f'{plain.meta["passages"]} passages: {plain.wall_s:.2f} s without the cache, {cold.wall_s:.2f} s filling it, '
          f'{warm.wall_s:.2f} s from it ({len(list(tmp_path.glob("maps-*.npz")))} files)')
    assert cold.rows == plain.rows and warm.rows == plain.rows
    assert len(list(tmp_path.glob('maps-*.npz'))) == 2
