"""core.plant: the truth plant's tick maps, each (mass, speed, phase) integrated once."""

import numpy as np

from movingmass_ros import params
from movingmass_ros.core.beam import Load
from movingmass_ros.core.plant import SampledPlant, Scenario, interval_keys
from movingmass_ros.series import SeriesPlan


def test_a_repeated_load_one_tick_phase_apart_reuses_its_maps_and_they_match_its_own():
    """Two passes of one load a whole number of periods apart share their maps; each pass's maps equal those
    of the same load alone (an independent integration of its own intervals) to the integrator's rounding."""
    cfg = params.load()
    T = cfg.controller.period_s
    first = Load(0.371, 0.55, 0.2)
    again = Load(0.371, 0.55, first.entry_s + 150 * T)
    other = Load(0.261, 0.55, first.entry_s + 300 * T + 0.3 * T)     # another mass, another phase
    both = SampledPlant(cfg, Scenario((first, again, other), other.entry_s + 1.5))
    keys = interval_keys(both.scenario.loads, cfg.beam.length_m, both.maps.t0, both.maps.t1)
    loaded = [k for k in keys if len(k) == 4]
    assert len(set(loaded)) < len(loaded) and len({k for k in loaded if k[0] == 0.371}) * 2 == \
        len([k for k in loaded if k[0] == 0.371])                      # the second pass computes nothing
    alone = SampledPlant(cfg, Scenario((again,), again.entry_s + 1.5))
    m = alone.maps
    on = (m.t1 > again.entry_s) & (m.t0 < again.exit_s(cfg.beam.length_m))     # the second pass, in both grids
    assert on.sum() > 100
    for name in ('Phi', 'Gamma', 'g'):
        ours, own = getattr(both.maps, name)[: on.size][on], getattr(m, name)[on]
        np.testing.assert_allclose(ours, own, rtol=0, atol=1e-10 * np.max(np.abs(own)), err_msg=name)


def test_a_series_scenario_enters_every_load_a_whole_number_of_periods_after_the_first():
    cfg = params.load()
    plan = SeriesPlan.grid([0.261, 0.509], [0.3, 0.55], ['none', 'tv'], 2, 'x')
    loads = plan.scenario(cfg, 1.2, 1.0).loads
    periods = np.array([(ld.entry_s - loads[0].entry_s) / cfg.controller.period_s for ld in loads])
    np.testing.assert_allclose(periods, np.round(periods), atol=1e-9)
    assert np.all(np.diff(periods) > 0)
