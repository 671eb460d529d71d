"""The simulated plant: the truth model sampled at the control period for a scenario of loads.

The scenario is known in advance, so the affine map of every tick, x_{k+1} = Phi_k x_k + Gamma_k u_k
+ g_k (u held over the tick), is computed once, all ticks in one batch (``core.ltv``). Ticks with no
load on the beam share one map. The maps to every piece end inside a tick give the deflection
between samples (the truth peak).

With a command delay d (``controller.delay_s``: the command of the sample of tick k reaches the
shaker at t_k + d) every tick is two intervals, [t_k, t_k + d] with the previous voltage and
[t_k + d, t_{k+1}] with the new one, each with its own map.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.beam import BeamModel, Load, event_times
from movingmass_ros.core.faults import Faults
from movingmass_ros.core.ltv import SampledMaps, sampled_maps
from movingmass_ros.params import RigConfig, short_hash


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


_KEY_S = 1e-9
"""Time quantum of an interval key, s: far above the rounding of a tick time, far below a map's change."""


def interval_keys(loads: Sequence[Load], length_m: float, t0: Array, t1: Array) -> list[tuple[float, ...]]:
    """A key per interval [t0[k], t1[k]] that is equal for two intervals only if their maps are equal:
    the beam's matrices A(t), b(t) depend on the loads on it and their positions only, so an interval
    without a load is keyed by its length, one with a single load by that load's mass and speed and the
    interval's start and length relative to the load's entry (a series passes the same load many times,
    one tick phase apart: :meth:`movingmass_ros.series.SeriesPlan.scenario`), and one with several loads
    by its own index (computed alone)."""
    t0, t1 = np.asarray(t0, dtype=float), np.asarray(t1, dtype=float)
    on = np.array([(t1 > ld.entry_s) & (t0 < ld.exit_s(length_m)) for ld in loads]).reshape(len(loads), t0.size)
    count = on.sum(axis=0)
    which = on.argmax(axis=0) if loads else count
    lengths = np.round((t1 - t0) / _KEY_S)
    keys: list[tuple[float, ...]] = []
    for k in range(t0.size):
        if count[k] == 0:
            keys.append((lengths[k],))
        elif count[k] == 1:
            ld = loads[which[k]]
            keys.append((ld.mass_kg, ld.speed_m_s, round((t0[k] - ld.entry_s) / _KEY_S), lengths[k]))
        else:
            keys.append((-1.0, float(k)))
    return keys


class SampledPlant:
    """The truth plant of ``cfg`` (``simulation.n_modes`` modes) over a scenario, tick by tick.

    Args:
        cfg: configuration (model, period, integration step).
        scenario: loads and duration; ticks start at t_k = k T, k = 0 .. ceil(duration / T) - 1.
    """

    def __init__(self, cfg: RigConfig, scenario: Scenario, maps: SampledMaps | None = None) -> None:
        self.model = BeamModel.truth_model(cfg)
        self.scenario = scenario
        self.period = cfg.controller.period_s
        self.delay = cfg.controller.delay_s
        self.t = self.period * np.arange(self.tick_count(cfg, scenario))
        if self.delay > 0.0:       # interval 2k: [t_k, t_k + d] (previous voltage), 2k + 1: the rest of the tick
            t0 = np.stack([self.t, self.t + self.delay], axis=1).ravel()
            t1 = np.stack([self.t + self.delay, self.t + self.period], axis=1).ravel()
        else:
            t0, t1 = self.t, self.t + self.period
        self.maps = maps if maps is not None else self._maps(t0, t1, cfg.simulation.max_step_s)
        self.C_sensors = self.model.output_matrix(cfg.sensors.positions_m)

    @staticmethod
    def maps_digest(cfg: RigConfig, scenario: Scenario) -> str:
        """A short hash of what the maps depend on: the truth model (``beam``, ``shaker``, ``simulation.n_modes``),
        the ticks (``controller.period_s``, ``controller.delay_s``, the scenario's duration), the integration
        step (``simulation.max_step_s``) and the loads; not the controller, the sensors or the noise, so a
        study that changes those keeps the maps (``runtime.maps_cache``)."""
        flat = cfg.flat()
        keys = [*sorted(k for k in flat if k.split('.')[0] in ('beam', 'shaker')),
                'simulation.n_modes', 'simulation.max_step_s', 'controller.period_s', 'controller.delay_s']
        return short_hash({'values': {k: flat[k] for k in keys}, 'ticks': SampledPlant.tick_count(cfg, scenario),
                           'loads': [[ld.mass_kg, ld.speed_m_s, ld.entry_s] for ld in scenario.loads]})

    @staticmethod
    def tick_count(cfg: RigConfig, scenario: Scenario) -> int:
        """Ticks of a scenario: ceil(duration / period), at least one."""
        return max(1, int(np.ceil(scenario.duration_s / cfg.controller.period_s - 1e-9)))

    @property
    def n_ticks(self) -> int:
        return self.t.size

    def _maps(self, t0: Array, t1: Array, max_step: float) -> SampledMaps:
        """The maps of every interval, each computed once per :func:`interval_keys` key: intervals with
        the same key get the same map (shifted in time)."""
        loads, model = self.scenario.loads, self.model
        breaks = event_times(loads, model.length)

        first: dict[tuple[float, ...], int] = {}
        rep = np.array([first.setdefault(key, k) for k, key in enumerate(interval_keys(loads, model.length, t0, t1))])
        idx, src = np.unique(rep, return_inverse=True)     # the intervals computed; which one each interval copies
        part = sampled_maps(lambda t: model.state_matrices(loads, t), model.B, t0[idx], t1[idx], max_step, breaks)
        starts = np.searchsorted(part.piece_owner, np.arange(idx.size))
        counts = np.bincount(part.piece_owner, minlength=idx.size)
        pieces = np.concatenate([starts[s] + np.arange(counts[s]) for s in src])
        owner = np.repeat(np.arange(t0.size), counts[src])
        shift = np.repeat(t0 - t0[idx][src], counts[src])
        return SampledMaps(t0, t1, part.Phi[src], part.Gamma[src], part.g[src],
                           part.piece_t[pieces] + shift, owner, part.piece_maps, part.piece_of[pieces])

    def step(self, k: int, x: Array, u: float | Array, u_prev: float | Array = 0.0) -> Array:
        """The state at t_{k+1} from the state at t_k, the voltage of tick k and (with a delay) the
        voltage of tick k - 1, which the shaker still gets until t_k + d. x (N,) with voltages in V, or the
        states of B passages of this scenario (B, N) with their voltages (B,)."""
        m = self.maps
        if self.delay > 0.0:
            x = _affine(m.Phi[2 * k], m.Gamma[2 * k], m.g[2 * k], x, u_prev)
            k = 2 * k + 1
        return _affine(m.Phi[k], m.Gamma[k], m.g[k], x, u)

    def within_tick(self, k: int, x: Array, u: float, u_prev: float, times_s: Array) -> Array:
        """The states (len(times_s), N) at ``times_s`` in [t_k, t_{k+1}], from the state x at t_k and the voltages
        of :meth:`step`: exact at the integration pieces' ends (``simulation.max_step_s`` apart), linear
        between them (a raw sample stream at 1 kHz falls on the 1 ms pieces' ends)."""
        m = self.maps
        if self.delay > 0.0:
            parts = [(2 * k, x, u_prev), (2 * k + 1, m.Phi[2 * k] @ x + m.Gamma[2 * k] * u_prev + m.g[2 * k], u)]
        else:
            parts = [(k, x, u)]
        t, states = [self.t[k]], [x]
        for interval, x0, ui in parts:
            lo, hi = np.searchsorted(m.piece_owner, [interval, interval + 1])
            aug = np.concatenate([x0, [ui, 1.0]])
            t.extend(m.piece_t[lo:hi])
            states.extend(m.piece_maps[m.piece_of[lo:hi]] @ aug)
        t_arr, s_arr = np.asarray(t), np.asarray(states)
        return np.stack([np.interp(times_s, t_arr, s_arr[:, j]) for j in range(s_arr.shape[1])], axis=1)

    def between_samples(self, x: Array, u: Array) -> tuple[Array, Array]:
        """The state at every piece end of every tick, from the tick states x (K, N) and inputs u (K,), or
        those of B passages of this scenario (B, K, N) and (B, K).

        Returns:
            ``(t, states)``: times (P,) and states (P, N) (or (B, P, N)); C @ state is an output between samples.
        """
        m = self.maps
        if self.delay > 0.0:       # the states at the interval starts and the voltage each interval gets
            u_prev = np.concatenate([np.zeros((*u.shape[:-1], 1)), u[..., :-1]], axis=-1)
            x_mid = (np.einsum('kij,kj->ki', m.Phi[0::2], x) if x.ndim == 2 else
                     np.matmul(m.Phi[0::2], x.transpose(1, 2, 0)).transpose(2, 0, 1)) \
                + m.Gamma[0::2] * u_prev[..., None] + m.g[0::2]
            x = np.stack([x, x_mid], axis=-2).reshape(*x.shape[:-2], -1, x.shape[-1])
            u = np.stack([u_prev, u], axis=-1).reshape(*u.shape[:-1], -1)
        return m.piece_t, m.piece_states(x, u)


def _affine(Phi: Array, Gamma: Array, g: Array, x: Array, u: float | Array) -> Array:
    """Phi x + Gamma u + g of one state (N,) and voltage, or of a row of states (B, N) each with its voltage (B,)."""
    if x.ndim == 1:
        one: Array = Phi @ x + Gamma * u + g
        return one
    rows: Array = x @ Phi.T + np.multiply.outer(u, Gamma) + g
    return rows
