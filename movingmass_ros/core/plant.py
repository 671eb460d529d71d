"""The simulated plant: the truth model sampled at the control period for a scenario of loads.

The scenario is known in advance, so the affine map of every tick, x_{k+1} = Phi_k x_k + Gamma_k u_k
+ g_k (u held over the tick), is computed once, all ticks in one batch (``core.ltv``). Ticks with no
load on the beam share one map. The maps to every piece end inside a tick give the deflection
between samples (the truth peak).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from movingmass_ros.core.beam import BeamModel, Load, event_times
from movingmass_ros.core.faults import Faults
from movingmass_ros.core.ltv import SampledMaps, sampled_maps
from movingmass_ros.params import RigConfig

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Scenario:
    """Loads, the simulated time span [0, duration_s], and the faults the simulated rig injects."""

    loads: tuple[Load, ...]
    duration_s: float
    faults: Faults = field(default_factory=Faults)

    @classmethod
    def for_loads(cls, cfg: RigConfig, loads: Sequence[Load]) -> Scenario:
        """Loads as given; the run lasts until ``simulation.t_after_s`` after the last exit."""
        last_exit = max((ld.exit_s(cfg.beam.length_m) for ld in loads), default=0.0)
        return cls(tuple(loads), last_exit + cfg.simulation.t_after_s)

    @classmethod
    def single(cls, cfg: RigConfig, mass_kg: float, speed_m_s: float) -> Scenario:
        """One load whose first light-gate pulse comes ``simulation.t_before_s`` after the start."""
        return cls.for_loads(cfg, [Load(mass_kg, speed_m_s, cfg.simulation.t_before_s + gate_lead_s(cfg, speed_m_s))])


def gate_lead_s(cfg: RigConfig, speed_m_s: float) -> float:
    """Time from the first light-gate pulse to the load's entry: (spacing + distance to beam) / v."""
    g = cfg.light_gates
    return (g.spacing_m + g.distance_to_beam_m) / speed_m_s


class SampledPlant:
    """The truth plant of ``cfg`` (``simulation.n_modes`` modes) over a scenario, tick by tick.

    Args:
        cfg: configuration (model, period, integration step).
        scenario: loads and duration; ticks start at t_k = k T, k = 0 .. ceil(duration / T) - 1.
    """

    def __init__(self, cfg: RigConfig, scenario: Scenario) -> None:
        self.model = BeamModel.truth_model(cfg)
        self.scenario = scenario
        self.period = cfg.controller.period_s
        self.t = self.period * np.arange(self.tick_count(cfg, scenario))
        self.maps = self._maps(cfg.simulation.max_step_s)
        self.C_sensors = self.model.output_matrix(cfg.sensors.positions_m)

    @staticmethod
    def tick_count(cfg: RigConfig, scenario: Scenario) -> int:
        """Ticks of a scenario: ceil(duration / period), at least one."""
        return max(1, int(np.ceil(scenario.duration_s / cfg.controller.period_s - 1e-9)))

    @property
    def n_ticks(self) -> int:
        return self.t.size

    def _maps(self, max_step: float) -> SampledMaps:
        loads, L = self.scenario.loads, self.model.length
        t0, t1 = self.t, self.t + self.period
        loaded = np.zeros(t0.size, dtype=bool)
        for ld in loads:
            loaded |= (t1 > ld.entry_s) & (t0 < ld.exit_s(L))
        breaks = event_times(loads, L)
        model = self.model

        def A_fn(t: Array) -> Array:
            return model.state_matrices(loads, t)[0]

        def b_fn(t: Array) -> Array:
            return model.state_matrices(loads, t)[1]

        # One representative for the unloaded ticks: they share A = A_0, b = 0.
        idx = np.nonzero(loaded)[0]
        if (~loaded).any():
            idx = np.append(idx, np.argmin(loaded))
        part = sampled_maps(A_fn, model.B, b_fn, t0[idx], t1[idx], max_step, breaks)
        # Spread back over all ticks; the unloaded ones copy the representative, shifted in time.
        src = np.full(t0.size, idx.size - 1)
        src[idx] = np.arange(idx.size)
        starts = np.searchsorted(part.piece_owner, np.arange(idx.size))
        counts = np.bincount(part.piece_owner, minlength=idx.size)
        pieces = np.concatenate([starts[s] + np.arange(counts[s]) for s in src])
        owner = np.repeat(np.arange(t0.size), counts[src])
        shift = np.repeat(t0 - t0[idx][src], counts[src])
        return SampledMaps(t0, t1, part.Phi[src], part.Gamma[src], part.g[src],
                           part.piece_t[pieces] + shift, owner, part.piece_map[pieces])

    def step(self, k: int, x: Array, u: float) -> Array:
        """The state at t_{k+1} from the state at t_k and the voltage held over tick k."""
        m = self.maps
        return m.Phi[k] @ x + m.Gamma[k] * u + m.g[k]

    def between_samples(self, x: Array, u: Array, C: Array) -> tuple[Array, Array]:
        """Outputs C x at every piece end of every tick, from the tick states x (K, N) and inputs u (K,).

        Returns:
            ``(t, y)``: times (P,) and outputs (P, rows of C).
        """
        m = self.maps
        aug = np.concatenate([x, u[:, None], np.ones((u.size, 1))], axis=1)[m.piece_owner]
        states = np.einsum('pij,pj->pi', m.piece_map, aug)
        return m.piece_t, states @ C.T
