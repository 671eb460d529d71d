"""Identification on the simulated rig: an excitation run on a truth apart from the model, measured as a bag
of it would hold it (the ticks' voltages and the lasers' raw samples), and its spectra (``core.identify``)."""

from __future__ import annotations

import numpy as np

from movingmass_ros.core import identify as idf
from movingmass_ros.core.excitation import multisine_frequencies, multisine_period_s
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.simulate import simulate
from movingmass_ros.params import RigConfig


def simulated_spectra(cfg: RigConfig, truth: RigConfig, noise_m: float, seed: int,
                      raw_rate_hz: float = 1000.0) -> tuple[idf.Spectra, float]:
    """The configured excitation (``controller.excitation_*``, a multisine) played on ``truth`` in lockstep, the
    lasers sampled at ``raw_rate_hz`` (the plant's pieces: ``simulation.max_step_s`` must be 1 / rate) with
    ``noise_m`` of white noise: its spectra, and the largest voltage played (V)."""
    scenario = Scenario((), cfg.controller.excitation_duration_s + 0.5)
    run = simulate(cfg, scenario, 'excite', truth=truth, noise_m=noise_m, seed=seed)
    plant = SampledPlant(truth, scenario)
    t, states = plant.between_samples(run.x, run.u)
    w = states @ plant.C_sensors.T + noise_m * np.random.default_rng(seed + 1).normal(size=(t.size, 3))
    period = multisine_period_s(cfg)
    lines = idf.analysis_lines(multisine_frequencies(cfg.controller.excitation_band_hz, period),
                               cfg.controller.period_s, raw_rate_hz)
    return idf.spectra(cfg, t, w, plant.t, run.u, period, lines), float(np.max(np.abs(run.u)))
