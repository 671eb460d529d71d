"""Offline simulator: truth plant, sensors, estimator and control law, tick by tick, as the nodes run.

Every period T: the sensors sample the truth deflection (plus optional seeded noise), the
estimator turns the samples into a modal state, the control law computes the voltage for the
passages the light gates have announced by then (the second gate precedes the beam by
``light_gates.distance_to_beam_m``), and the plant integrates over the period with that voltage
held. The run continues ``simulation.t_after_s`` after the last load leaves.

Controllers: ``none`` (the powered shaker at 0 V), ``ti``, ``tv``, ``preview``. The time-varying
gains come from a :class:`GainSchedule`: ``gains='exact'`` computes one for each load's own mass and
speed (the paper's Tables 1-2), ``gains='schedule'`` uses the configured grid k(m) / k(m, v),
interpolated in mass and time-stretched to the speed (paper 5.3), as the controller node does.
``preview`` (``core.preview_law``) runs its own Kalman filter on the samples instead of the
estimator. The controller's belief of each load (``belief``: mass and speed factors) may differ
from the load that moves: the gates then announce the believed speed, with the entry time it
predicts from the second gate's pulse. The command reaches the plant ``controller.delay_s`` after
its sample (``core.plant``). Every load's mass is identified from the samples early in its passage
(``core.mass_id``); with ``mass_source='identified'`` the controller starts from
``controller.mass_id_prior_kg`` and takes the identified mass from the next tick on (the time-varying
law's schedule, a new preview plan), with ``'announced'`` it keeps the announced one and the
estimate is only reported.

:func:`simulate_previews` runs several preview passages of one scenario (beliefs, noise seeds) stepped
together, each as :func:`simulate` would alone (a sweep's load: ``analysis.sweep``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.beam import Load
from movingmass_ros.core.control import ControlLaw, Passage
from movingmass_ros.core.estimator import ModalEstimator
from movingmass_ros.core.excitation import ExcitationLaw
from movingmass_ros.core.guard import StabilityGuard
from movingmass_ros.core.mass_id import MassEstimate, MassIdentifier, MassRefusal, disagreement
from movingmass_ros.core.plant import SampledPlant, Scenario
from movingmass_ros.core.preview import PreviewDesign, PreviewPlan
from movingmass_ros.core.preview_law import InlinePlanner, PlanRequest, PreviewLaw
from movingmass_ros.core.preview_stack import PreviewStack
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.sensors import SimulatedSensors
from movingmass_ros.params import MODES, RigConfig

_BEAM_POINTS = 61  # positions (every 1 cm) at which the deflection over the whole beam is evaluated


@dataclass(frozen=True)
class Belief:
    """What the controller believes of every load, as factors of the truth: mass (1.2 = 20 % heavy) and
    speed (the gates' measurement)."""

    mass_factor: float = 1.0
    speed_factor: float = 1.0


@dataclass
class SimResult:
    """A simulated run. Arrays are indexed tick first (time along axis 0).

    Attributes:
        t: (K,) tick times, s.
        w: (K, S) sensor readings at the ticks (truth plus noise), m.
        w_true: (K, S) noise-free deflection at the sensors, m.
        t_fine, w_fine: deflection at the sensors between samples (every integration piece), s and m.
        x: (K, N) truth state at the ticks.
        u, u_unsat: (K,) voltage applied and before saturation, V.
        q_hat, qdot_hat: (K, n) estimated modal state (NaN where not estimated).
        mode: (K,) law applied per tick ('none', 'ti', 'tv').
        gain: (K, 2n+1) gain applied per tick.
        on_beam: (K,) whether a load was on the beam during the tick's sample.
    """

    cfg: RigConfig
    scenario: Scenario
    control: str
    t: Array
    w: Array
    w_true: Array
    t_fine: Array
    w_fine: Array
    x: Array
    u: Array
    u_unsat: Array
    q_hat: Array
    qdot_hat: Array
    mode: Array
    gain: Array
    on_beam: Array
    reasons: list[str] = field(default_factory=list)
    peak_beam: float = float('nan')
    identified: list[MassEstimate] = field(default_factory=list)

    def metrics(self) -> dict[str, Any]:
        """Peaks per sensor (keys: position in m as text), voltage, control energy, saturation."""
        pos = [f'{x:g}' for x in self.cfg.sensors.positions_m]
        L = self.cfg.beam.length_m
        fine_on = np.zeros(self.t_fine.size, dtype=bool)
        for ld in self.scenario.loads:
            fine_on |= (self.t_fine >= ld.entry_s) & (self.t_fine <= ld.exit_s(L))
        T = self.cfg.controller.period_s
        return {
            'peak_deflection': dict(zip(pos, np.max(np.abs(self.w), axis=0).tolist(), strict=True)),
            'peak_deflection_on_beam': dict(zip(pos, _peak(self.w, self.on_beam), strict=True)),
            'peak_deflection_truth': dict(zip(pos, np.max(np.abs(self.w_fine), axis=0).tolist(), strict=True)),
            'peak_deflection_truth_on_beam': dict(zip(pos, _peak(self.w_fine, fine_on), strict=True)),
            'peak_voltage': float(np.max(np.abs(self.u))),
            'control_energy': float(np.sum(self.u**2) * T),
            'saturation_time': float(np.sum(np.abs(self.u_unsat) > self.cfg.shaker.voltage_limit_v) * T),
            'ticks': int(self.t.size),
            'peak_deflection_beam': self.peak_beam,
            'identified_mass_kg': self.identified[0].mass_kg if self.identified else None,
            'identified_at_s': self.identified[0].after_entry_s if self.identified else None,
        }


def _peak(w: Array, mask: Array) -> list[float]:
    return np.max(np.abs(w[mask]), axis=0).tolist() if mask.any() else [0.0] * w.shape[1]


def gains_for(cfg: RigConfig, loads: Sequence[Load], gains: str) -> GainSchedule:
    """The schedule a run uses: each load's own (mass, speed) for ``exact`` (the mass
    ``controller.gain_mass_kg`` instead when that is set), the configured grid for ``schedule``."""
    if gains == 'exact':
        fixed = cfg.controller.gain_mass_kg
        masses = [fixed] if np.isfinite(fixed) else [ld.mass_kg for ld in loads]
        return GainSchedule.build(cfg, masses=masses, speeds=[ld.speed_m_s for ld in loads])
    if gains == 'schedule':
        return GainSchedule.build(cfg)
    raise ValueError(f'gains {gains!r}: expected exact or schedule')


def passages_of(cfg: RigConfig, loads: Sequence[Load], belief: Belief = Belief()) -> list[tuple[float, Passage]]:
    """(time the second gate fires, passage as the controller believes it) of each load, in order of entry."""
    out = []
    distance = cfg.light_gates.distance_to_beam_m
    for i, ld in enumerate(sorted(loads, key=lambda d: d.entry_s), start=1):
        gate2 = ld.entry_s - distance / ld.speed_m_s
        speed = ld.speed_m_s * belief.speed_factor
        out.append((gate2, Passage(i, gate2 + distance / speed, speed, ld.mass_kg * belief.mass_factor,
                                   cfg.beam.length_m)))
    return out


MASS_SOURCES = ('announced', 'identified')


def simulate(cfg: RigConfig, scenario: Scenario, control: str, *, schedule: GainSchedule | None = None,
             plant: SampledPlant | None = None, noise_m: float | None = None, seed: int | None = None,
             belief: Belief = Belief(), preview: PreviewDesign | None = None,
             mass_source: str = 'announced', identify: bool = False, truth: RigConfig | None = None,
             plans: dict[PlanRequest, PreviewPlan] | None = None) -> SimResult:
    """Run one scenario closed loop.

    Args:
        cfg: configuration.
        scenario: the loads and the duration.
        control: ``none``, ``ti``, ``tv``, ``preview``, or ``excite`` (the test signal from the first tick).
        schedule: gains to use (default: exact gains for the scenario's loads).
        plant: the sampled truth plant of this scenario, when already computed (it does not depend on
            the controller, so several controllers can share it).
        noise_m: sensor noise std, m (default ``simulation.sensor_noise_m``); offset and resolution
            come from ``simulation.sensor_offset_m`` and ``sensor_quantum_m``.
        seed: noise seed (default ``simulation.seed``).
        belief: the controller's belief of the loads (default: the truth).
        preview: the preview design of ``cfg`` (default: made here when the preview law or the
            identifier needs it).
        mass_source: ``announced`` (the belief's mass) or ``identified`` (``controller.mass_id_prior_kg``
            until the identifier has the mass).
        identify: identify the masses with the announced source too (reported; an announced mass off
            by more than ``controller.mass_id_disagreement`` is named in the reasons).
        truth: the configuration the plant integrates when the rig is not the model (``truth.truth_config``;
            default ``cfg``); the controller, estimator and filter design on ``cfg`` alone.
        plans: preview plans designed by earlier runs of ``preview``, by request, to reuse and add to
            (``InlinePlanner``: runs that differ in their noise alone share their plans).
    """
    if control not in MODES:
        raise ValueError(f'control {control!r}: expected one of {", ".join(MODES)}')
    if mass_source not in MASS_SOURCES:
        raise ValueError(f'mass source {mass_source!r}: expected one of {", ".join(MASS_SOURCES)}')
    identifying = mass_source == 'identified'
    identify = identify or identifying
    if preview is None and (control == 'preview' or identify):
        preview = PreviewDesign(cfg)
    believed = passages_of(cfg, scenario.loads, belief)
    prior = cfg.controller.mass_id_prior_kg
    announced = [(t, replace(p, mass_kg=prior)) for t, p in believed] if identifying else believed
    plant = plant if plant is not None else SampledPlant(truth if truth is not None else cfg, scenario)
    if control == 'preview' and preview is not None:
        law: ControlLaw | PreviewLaw | ExcitationLaw = PreviewLaw(cfg, preview, InlinePlanner(preview, plans))
    elif control == 'excite':              # the test signal (refused while a load is announced or on the beam)
        law = ExcitationLaw(cfg)
    elif control == 'none':                # 0 V throughout: no gains to design, no loads to check
        law = ControlLaw(cfg, schedule)
        law.set_mode('none')
    else:
        designed = [Load(p.mass_kg, p.speed_m_s) for _, p in believed]
        if identifying:    # the prior first, then the mass identified (close to the truth)
            designed += [Load(prior, ld.speed_m_s) for ld in designed]
        schedule = schedule if schedule is not None else gains_for(cfg, designed, 'exact')
        law = ControlLaw(cfg, schedule, StabilityGuard(cfg, schedule))
        law.set_mode(control)
    estimator = ModalEstimator.from_config(cfg)
    sensors = SimulatedSensors.from_config(cfg, noise_m, seed)
    identifier = (MassIdentifier(preview, prior, cfg.controller.mass_id_fraction, cfg.controller.preview_settle_s)
                  if identify and preview is not None else None)
    identified: list[MassEstimate] = []

    K, N, n = plant.n_ticks, plant.model.n_states, cfg.controller.n_modes
    n_s = len(cfg.sensors.positions_m)
    x: Array = np.zeros(N)
    xs, us, uraw = np.empty((K, N)), np.empty(K), np.empty(K)
    w_true = np.empty((K, n_s))
    w_meas = np.empty((K, n_s))
    q_hat, qd_hat = np.empty((K, n)), np.empty((K, n))
    modes = np.empty(K, dtype='<U7')
    gains = np.empty((K, 2 * n + 1))
    reasons: list[str] = []
    valid = np.ones(n_s, dtype=bool)
    for k in range(K):
        t = float(plant.t[k])           # a Python float: round() of a numpy one is ten times slower
        xs[k] = x
        w_true[k] = plant.C_sensors @ x
        w_meas[k] = sensors.read(w_true[k])
        known = [p for t_gate, p in announced if t_gate <= t]
        if isinstance(law, PreviewLaw):
            cmd = law.step(t, w_meas[k], valid, [(t_gate, p) for t_gate, p in announced if t_gate <= t])
            est = law.last_estimate
            if est is None:
                raise RuntimeError('the preview law stepped without an estimate')
        else:
            est = estimator.step(w_meas[k], valid)
            cmd = law.step(t, est, known)
        q_hat[k], qd_hat[k] = est.q, est.qdot
        us[k], uraw[k], modes[k], gains[k] = cmd.voltage, cmd.voltage_unsaturated, cmd.mode, cmd.gain
        _say(reasons, cmd.reason)
        estimate = identifier.observe(announced, t, w_meas[k], valid, us[k - 1] if k > 0 else 0.0,
                                      cmd.voltage) if identifier is not None else None
        if isinstance(estimate, MassRefusal):
            reasons.append(estimate.reason)
            if identifying:                # the announced (believed) mass, from the next tick
                mass = next(p.mass_kg for _, p in believed if p.passage_id == estimate.passage_id)
                announced = [(t_gate, replace(p, mass_kg=mass) if p.passage_id == estimate.passage_id else p)
                             for t_gate, p in announced]
        elif estimate is not None:
            identified.append(estimate)
            if identifying:                # the controller has it from the next tick
                announced = [(t_gate, replace(p, mass_kg=estimate.mass_kg) if p.passage_id == estimate.passage_id
                              else p) for t_gate, p in announced]
            else:
                why = disagreement(estimate, next(p for _, p in announced if p.passage_id == estimate.passage_id),
                                   cfg.controller.mass_id_disagreement)
                if why:
                    reasons.append(why)
        x = plant.step(k, x, cmd.voltage, us[k - 1] if k > 0 else 0.0)
    t_fine, states = plant.between_samples(xs, us)
    return SimResult(cfg, scenario, control, plant.t, w_meas, w_true, t_fine, states @ plant.C_sensors.T, xs, us, uraw,
                     q_hat, qd_hat, modes, gains, _on_beam(cfg, scenario, plant.t), reasons,
                     float(_peak_beam(cfg, plant, states)), identified)


def simulate_previews(cfg: RigConfig, scenario: Scenario, runs: Sequence[tuple[Belief, int]], *, plant: SampledPlant,
                      preview: PreviewDesign, noise_m: float | None = None,
                      plans: dict[PlanRequest, PreviewPlan] | None = None) -> list[SimResult]:
    """The preview passages of one scenario on one plant that differ in the controller's belief and the noise
    seed, each ``runs`` entry (belief, seed) a passage, stepped together (``core.preview_stack``). Each result is
    :func:`simulate`'s of ``control='preview'`` with that belief and seed (the masses announced, none identified),
    to rounding; arguments as there."""
    if not runs:
        return []
    ModalEstimator.from_config(cfg)        # the sensors' layout checked as simulate checks it
    laws = [PreviewLaw(cfg, preview, InlinePlanner(preview, plans)) for _ in runs]
    stack = PreviewStack(laws)
    sensors = [SimulatedSensors.from_config(cfg, noise_m, seed) for _belief, seed in runs]
    believed = [passages_of(cfg, scenario.loads, belief) for belief, _seed in runs]
    B, K, N, n = len(runs), plant.n_ticks, plant.model.n_states, cfg.controller.n_modes
    n_s = len(cfg.sensors.positions_m)
    x: Array = np.zeros((B, N))
    xs, us, uraw = np.empty((B, K, N)), np.empty((B, K)), np.empty((B, K))
    w_true, w_meas = np.empty((B, K, n_s)), np.empty((B, K, n_s))
    q_hat, qd_hat = np.empty((B, K, n)), np.empty((B, K, n))
    modes = np.empty((B, K), dtype='<U7')
    gains = np.empty((B, K, 2 * n + 1))
    reasons: list[list[str]] = [[] for _ in runs]
    valid = np.ones(n_s, dtype=bool)
    ahead = [sensor.noise_ahead(K, n_s) for sensor in sensors]     # each run's own stream, as simulate reads it
    noise = None if ahead[0] is None else np.stack([a for a in ahead if a is not None])
    for k in range(K):
        t = float(plant.t[k])           # a Python float: round() of a numpy one is ten times slower
        xs[:, k] = x
        w_true[:, k] = x @ plant.C_sensors.T
        w_meas[:, k] = sensors[0].reading(w_true[:, k], None if noise is None else noise[:, k])
        tick = stack.step(t, w_meas[:, k], valid, [[(t_gate, p) for t_gate, p in passages if t_gate <= t]
                                                   for passages in believed])
        us[:, k], uraw[:, k], modes[:, k], gains[:, k] = tick.voltage, tick.voltage_unsaturated, tick.mode, tick.gain
        q_hat[:, k], qd_hat[:, k] = tick.q, tick.qdot
        for said, reason in zip(reasons, tick.reason, strict=True):
            _say(said, reason)
        x = plant.step(k, x, tick.voltage, us[:, k - 1] if k > 0 else np.zeros(B))
    t_fine, states = plant.between_samples(xs, us)
    w_fine, peaks = states @ plant.C_sensors.T, _peak_beam(cfg, plant, states)
    on_beam = _on_beam(cfg, scenario, plant.t)
    return [SimResult(cfg, scenario, 'preview', plant.t, w_meas[i], w_true[i], t_fine, w_fine[i], xs[i], us[i],
                      uraw[i], q_hat[i], qd_hat[i], modes[i], gains[i], on_beam, reasons[i], float(peaks[i]))
            for i in range(B)]


def _say(reasons: list[str], reason: str) -> None:
    """A tick's reason joins the run's reasons unless it is empty or the last one again."""
    if reason and (not reasons or reasons[-1] != reason):
        reasons.append(reason)


def _on_beam(cfg: RigConfig, scenario: Scenario, t: Array) -> Array:
    """(K,) whether a load of ``scenario`` is on the beam at each of the ticks' times t (K,)."""
    L = cfg.beam.length_m
    on_beam = np.zeros(t.size, dtype=bool)
    for ld in scenario.loads:
        on_beam |= (t >= ld.entry_s) & (t <= ld.exit_s(L))
    return on_beam


def _peak_beam(cfg: RigConfig, plant: SampledPlant, states: Array) -> Array:
    """The largest |deflection| over the whole beam (``_BEAM_POINTS`` points) of the states (P, N), m; of each
    run's states (B, P, N) as (B,), a run at a time (the beam's deflections of all runs at once would be large)."""
    beam = plant.model.output_matrix(np.linspace(0.0, cfg.beam.length_m, _BEAM_POINTS)).T
    runs = states.reshape(-1, *states.shape[-2:])
    peaks: Array = np.array([np.max(np.abs(run @ beam)) for run in runs]).reshape(states.shape[:-2])
    return peaks
