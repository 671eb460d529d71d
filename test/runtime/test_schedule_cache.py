"""runtime/schedule_cache.py: a configuration's gain schedule stored and read back by its digest."""

import numpy as np

from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.runtime import schedule_cache


def test_cache_round_trip_and_key(cfg, tmp_path):
    schedule = GainSchedule.build(cfg)
    first = schedule_cache.cached(cfg, tmp_path)
    assert len(list(tmp_path.glob('schedule-*.npz'))) == 1
    again = schedule_cache.cached(cfg, tmp_path)
    np.testing.assert_array_equal(again.gains, first.gains)
    np.testing.assert_array_equal(first.gains, schedule.gains)
    other = cfg.updated({'controller.r_weight': 2e-4})
    assert schedule_cache.cached(other, tmp_path).digest == other.schedule_digest() != cfg.schedule_digest()
    schedule_cache.cached(cfg.updated({'controller.mode': 'none', 'simulation.seed': 7}), tmp_path)
    assert len(list(tmp_path.glob('schedule-*.npz'))) == 2
