"""Offline simulator: deterministic, consistent with its parts, and the final-tick hazard."""

import numpy as np
import pytest

from movingmass_ros.core.beam import Load
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.simulate import gains_for, simulate


def test_noise_is_seeded_and_deterministic(cfg):
    sc = Scenario.single(cfg, 0.371, 0.55)
    plant = SampledPlant(cfg, sc)
    a = simulate(cfg, sc, 'tv', plant=plant, noise_m=2e-6, seed=7)
    b = simulate(cfg, sc, 'tv', plant=plant, noise_m=2e-6, seed=7)
    c = simulate(cfg, sc, 'tv', plant=plant, noise_m=2e-6, seed=8)
    np.testing.assert_array_equal(a.u, b.u)
    assert a.metrics() == b.metrics()
    assert not np.array_equal(a.u, c.u)


def test_no_control_static_limit_and_sampling(cfg):
    """A very slow load deflects the beam as its static weight does, and samples are the truth at ticks."""
    sc = Scenario.single(cfg, 0.509, 0.05)        # 12 s on the beam: 2e-4 from static at mid-span (0.02 m/s: 8e-5)
    res = simulate(cfg, sc, 'none')
    t_mid = sc.loads[0].entry_s + 0.3 / 0.05
    k = int(np.argmin(np.abs(res.t - t_mid)))
    from movingmass_ros.core.beam import BeamModel

    model = BeamModel.truth_model(cfg)
    _Mt, _, Kt, f = model.load_matrices(sc.loads, np.array([res.t[k]]))
    w_static = model.output_matrix([0.25])[:, :model.n] @ np.linalg.solve(Kt[0], f[0])
    assert res.w[k, 1] == pytest.approx(w_static[0], rel=2e-3)
    np.testing.assert_array_equal(res.w, res.w_true)  # no noise configured
    assert np.all(res.u == 0.0)


def test_several_loads_on_the_beam_at_once(cfg):
    loads = [Load(0.509, 0.3, 0.1), Load(0.261, 0.55, 0.9)]  # the second enters before the first leaves
    sc = Scenario.for_loads(cfg, loads)
    both = simulate(cfg, sc, 'none').metrics()['peak_deflection']['0.25']
    one = simulate(cfg, Scenario.for_loads(cfg, loads[:1]), 'none').metrics()['peak_deflection']['0.25']
    assert both > one * 1.1
    res = simulate(cfg, sc, 'tv', schedule=gains_for(cfg, loads, 'schedule'))
    assert set(res.mode[res.on_beam]) <= {'tv', 'ti'}


def test_sampling_the_rising_gain_on_the_last_tick_kicks_the_beam(cfg):
    """Continuous design, F = Q: the tick before t_f lands in the gain's rise. Applying that gain for a
    whole period (final_tick: sample) drives the shaker much harder than the default rule, which hands
    the tick to the post-passage law; the discrete design needs no rule."""
    c = cfg.updated({'controller.design': 'continuous'})
    # entry chosen so that tick 80 (t = 1.2 s) starts 4 ms before the load leaves, inside the rise
    t_f = 0.6 / 0.55
    entry = 80 * 0.015 + 0.004 - t_f
    sc = Scenario.for_loads(c, [Load(0.509, 0.55, entry)])
    plant = SampledPlant(c, sc)
    sched = gains_for(c, sc.loads, 'exact')
    k_last = int(np.nonzero(plant.t < entry + t_f)[0][-1])
    assert entry + t_f - plant.t[k_last] == pytest.approx(0.004, abs=1e-9)
    ruled = simulate(c, sc, 'tv', plant=plant, schedule=sched)
    sampled = simulate(c.updated({'controller.final_tick': 'sample'}), sc, 'tv', plant=plant, schedule=sched)
    assert ruled.mode[k_last] == 'ti' and sampled.mode[k_last] == 'tv'
    assert abs(sampled.u[k_last]) > 3 * abs(ruled.u[k_last])
    disc = simulate(cfg, sc, 'tv')
    assert abs(disc.u[k_last]) < abs(sampled.u[k_last])
