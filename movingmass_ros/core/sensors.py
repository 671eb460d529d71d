"""The simulated laser sensors: truth deflection plus offset, noise and quantisation.

One class for the offline simulator and the sim_plant node, so both see the same readings for the
same seed.
"""

from __future__ import annotations

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.params import RigConfig


class SimulatedSensors:
    """Readings w_meas = round_q(w + offset + noise), seeded.

    Args:
        offset_m: constant error per sensor, m.
        noise_m: standard deviation of white noise per sample, m.
        quantum_m: resolution, m (0: none).
        seed: seed of the noise generator.
    """

    def __init__(self, offset_m: tuple[float, ...], noise_m: float, quantum_m: float, seed: int) -> None:
        self.offset = np.asarray(offset_m, dtype=float)
        self.noise = float(noise_m)
        self.quantum = float(quantum_m)
        self.rng = np.random.default_rng(seed)

    @classmethod
    def from_config(cls, cfg: RigConfig, noise_m: float | None = None, seed: int | None = None) -> SimulatedSensors:
        sim = cfg.simulation
        return cls(sim.sensor_offset_m, sim.sensor_noise_m if noise_m is None else noise_m, sim.sensor_quantum_m,
                   sim.seed if seed is None else seed)

    def read(self, w_true: Array) -> Array:
        """One sample of every sensor from the true deflections (m)."""
        w = np.asarray(w_true, dtype=float)
        return self.reading(w, self.rng.normal(0.0, self.noise, w.shape) if self.noise > 0.0 else None)

    def noise_ahead(self, samples: int, sensors: int) -> Array | None:
        """The noise (m) of the next ``samples`` reads of ``sensors`` sensors, (samples, sensors), drawn now: what
        :meth:`read` would draw, read after read (the generator's stream is the same in one draw); None without
        noise. The reads themselves are then :meth:`reading` with each row."""
        noise: Array | None = self.rng.normal(0.0, self.noise, (samples, sensors)) if self.noise > 0.0 else None
        return noise

    def reading(self, w_true: Array, noise: Array | None) -> Array:
        """The readings of true deflections w_true (m; one sample (S,), or several (..., S)) with this noise
        (the same shape, m; None: none): offset added, quantised."""
        w = np.asarray(w_true, dtype=float) + self.offset
        if noise is not None:
            w = w + noise
        if self.quantum > 0.0:
            w = self.quantum * np.round(w / self.quantum)
        result: Array = w
        return result
