"""The control law of one tick: modal estimate + known passages -> shaker voltage.

Used unchanged by the offline simulator and the controller node. Modes (paper 5.2-5.3):

- ``off``: 0 V.
- ``ti``: u = -k_TI x.
- ``tv``: while a passage is on the beam, u = -k(m, v, tau) x from the gain schedule, time-stretched
  to the passage's measured speed; otherwise the post-passage law (``ti`` or ``off``).

x = [q_1..q_n, qdot_1..qdot_n, z]: q and qdot from the estimator, z from the actuator model
(dz/dt = -alpha z + beta u integrated exactly over each held period), since no sensor measures it.
Only the fed-back states' gains are non-zero. The loop fails safe: an invalid estimate, a needed
state that is NaN or a non-finite result commands 0 V, with the reason in the command. With a
``guard`` (``core.guard.StabilityGuard``), a load whose scheduled loop is predicted unstable is not
controlled time-varying, and a time-invariant law predicted unstable is replaced by 0 V.

The last tick before t_f: with the continuous design the Riccati gain rises steeply in the last
20-30 ms (F = Q) and a 15 ms hold would apply that short-horizon gain for a whole period, most of
it after the load has left. By default (``controller.final_tick: post_passage``) a tick whose hold
would outlast t_f uses the post-passage law; ``sample`` applies the sampled gain anyway. The
discrete design needs no such rule: its gain for that tick is the exact one for a hold cut at t_f.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.params import LightGateParams, RigConfig

MODES = ('none', 'ti', 'tv')


class Guard(Protocol):
    """What the law asks before it applies a gain (``core.guard.StabilityGuard``)."""

    def check(self, mass_kg: float, speed_m_s: float) -> str:
        """Why a passage of this load must not be controlled time-varying ('' if it may)."""

    def ti_reason(self) -> str:
        """Why the time-invariant law must not run ('' if it may)."""


@dataclass(frozen=True)
class Passage:
    """A load passage as the light gates predict it.

    Attributes:
        passage_id: running number (from 1).
        entry_s: predicted time the load reaches x = 0.
        speed_m_s: measured speed.
        mass_kg: mass, NaN when unknown.
        length_m: beam length, for t_f = L / v.
    """

    passage_id: int
    entry_s: float
    speed_m_s: float
    mass_kg: float
    length_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0.0):
            raise ValueError(f'passage {self.passage_id}: speed {self.speed_m_s!r} m/s: expected a finite speed > 0')
        if not math.isfinite(self.entry_s):
            raise ValueError(f'passage {self.passage_id}: entry time {self.entry_s!r} s: expected a finite time')
        if not (math.isnan(self.mass_kg) or (math.isfinite(self.mass_kg) and self.mass_kg > 0.0)):
            raise ValueError(f'passage {self.passage_id}: mass {self.mass_kg!r} kg: expected > 0 (NaN: unknown)')

    @property
    def traverse_s(self) -> float:
        return self.length_m / self.speed_m_s

    @property
    def exit_s(self) -> float:
        return self.entry_s + self.traverse_s

    def on_beam(self, t_s: float) -> bool:
        return self.entry_s <= t_s < self.exit_s


def passage_problem(passage: Passage, t_first_s: float, t_second_s: float, traverse_s: float, decided_s: float,
                    now_s: float, started_s: float, gates: LightGateParams, max_delay_s: float = 0.1) -> str:
    """Why an announced passage must not be used ('' if it may): what the light gates would never say.

    The speed must be one the gates accept and agree with the two pulse times, the entry time with the
    second pulse and the distance to the beam, t_f with L / v. Against the node's clock (``now_s``):
    the announcement may not come from the future, nor arrive more than ``max_delay_s`` after it was
    decided (unless it was decided before the node started at ``started_s``: latched history after a
    restart), nor announce an entry further ahead than the gates can see (distance / slowest speed).
    """
    v, pid = passage.speed_m_s, passage.passage_id
    if pid < 1:
        return f'passage id {pid}: expected >= 1'
    if not gates.min_speed_m_s <= v <= gates.max_speed_m_s:
        return f'passage {pid}: speed {v:g} m/s outside {gates.min_speed_m_s:g}-{gates.max_speed_m_s:g} m/s'
    dt = t_second_s - t_first_s
    if not (dt > 0.0 and abs(gates.spacing_m / dt - v) <= 1e-6 * v):
        return f'passage {pid}: speed {v:g} m/s disagrees with its gate pulses ({dt:.6g} s apart)'
    if abs(t_second_s + gates.distance_to_beam_m / v - passage.entry_s) > 1e-6:
        return f'passage {pid}: entry {passage.entry_s:.6f} s disagrees with its second gate pulse'
    if not abs(traverse_s - passage.traverse_s) <= 1e-6 * passage.traverse_s:
        return f'passage {pid}: t_f {traverse_s!r} s disagrees with L / v = {passage.traverse_s:.6g} s'
    if decided_s - now_s > max_delay_s:
        return f'passage {pid}: decided {decided_s - now_s:.3g} s in the future'
    if now_s - decided_s > max_delay_s and decided_s >= started_s:
        return f'passage {pid}: arrived {now_s - decided_s:.3g} s after it was decided (at most {max_delay_s:g} s)'
    lead = gates.distance_to_beam_m / gates.min_speed_m_s + max_delay_s
    if passage.entry_s - now_s > lead:
        return f'passage {pid}: entry {passage.entry_s - now_s:.3g} s ahead (the gates see at most {lead:.3g} s)'
    return ''


@dataclass(frozen=True)
class Command:
    """The output of one tick. ``mode`` is the law applied; ``reason`` says why it differs from
    ``requested_mode`` (empty otherwise). NaN marks schedule fields that do not apply. ``state_ok``
    is False when the tick commanded 0 V because the state was missing, invalid or not finite;
    ``stale`` marks the 0 V sent because no state came at all (:meth:`ControlLaw.stale`)."""

    voltage: float
    voltage_unsaturated: float
    requested_mode: str
    mode: str
    reason: str
    passage_id: int
    schedule_mass_kg: float
    schedule_speed_m_s: float
    load_position_m: float
    gain: Array
    state_ok: bool = True
    stale: bool = False


class ControlLaw:
    """Stateful control law (the actuator-model state z between ticks).

    Args:
        cfg: the configuration (period, saturation, actuator, post-passage law, final-tick rule).
        schedule: the gain schedule (its ``ti_gain`` is the time-invariant law); None for a law that
            stays in mode none (the no-control reference of a simulation).
        guard: refuses loads (and a time-invariant law) predicted unstable; None: no check (the
            stability analysis itself studies the unguarded law).
    """

    def __init__(self, cfg: RigConfig, schedule: GainSchedule | None, guard: Guard | None = None) -> None:
        ctl, shaker = cfg.controller, cfg.shaker
        self.schedule = schedule
        self.guard = guard
        self.ti_refused = guard.ti_reason() if guard is not None else ''
        self.n = ctl.n_modes
        self.period = ctl.period_s
        self.u_max = shaker.voltage_limit_v
        self.post_passage = ctl.post_passage
        self.gain_mass = ctl.gain_mass_kg        # NaN: each load's own mass selects its gain
        self.mass_tolerance = ctl.schedule_mass_tolerance
        self.final_tick_post = ctl.design == 'continuous' and ctl.final_tick == 'post_passage'
        self.mode = ctl.mode if schedule is not None else 'none'
        self.length = cfg.beam.length_m
        # Exact update of the actuator model over one held period.
        decay = np.exp(-shaker.pole_rad_s * self.period)
        self._z_decay = decay
        self._z_gain = shaker.input_gain / shaker.pole_rad_s * (1.0 - decay)
        self._zero = np.zeros(2 * self.n + 1)
        self.z = 0.0

    def reset(self) -> None:
        """Forget the actuator state (the shaker is at rest)."""
        self.z = 0.0

    def set_mode(self, mode: str) -> None:
        """Switch the requested mode (none, ti, tv) at run time.

        Raises:
            ValueError: an unknown mode.
        """
        if mode not in MODES:
            raise ValueError(f'mode {mode!r}: expected one of {", ".join(MODES)}')
        if mode != 'none' and self.schedule is None:
            raise ValueError(f'mode {mode!r}: this law has no gain schedule (mode none only)')
        self.mode = mode

    @property
    def _schedule(self) -> GainSchedule:
        """The gain schedule of modes ti and tv (``set_mode`` refuses them without one)."""
        if self.schedule is None:
            raise ValueError(f'mode {self.mode!r}: this law has no gain schedule (mode none only)')
        return self.schedule

    def _active(self, t_s: float, passages: Sequence[Passage]) -> Passage | None:
        on = [p for p in passages if p.on_beam(t_s)]
        return min(on, key=lambda p: p.entry_s) if on else None

    def law_at(self, t_s: float, passages: Sequence[Passage]) -> tuple[str, str, Array, Passage | None, float]:
        """The law of the tick at t_s before the state is looked at: (mode, reason, gain, passage, tau).

        ``gain`` is the masked gain the tick applies (zeros for off); the stability analysis uses
        this too, so it analyses exactly the gains the loop runs with.
        """
        requested = self.mode
        if requested == 'none':
            return 'none', '', self._zero, None, np.nan
        if requested == 'ti':
            if self.ti_refused:
                return 'none', self.ti_refused, self._zero, None, np.nan
            return 'ti', '', self._schedule.ti_gain, None, np.nan
        passage = self._active(t_s, passages)
        if passage is None:
            reason = 'no load on the beam'
        else:
            reason = self.refusal(passage)
            if not reason and self.final_tick_post and t_s + self.period > passage.exit_s + 1e-12:
                reason = f'passage {passage.passage_id}: hold of the last tick outlasts t_f'
            if not reason:
                tau = (t_s - passage.entry_s) / passage.traverse_s
                return 'tv', '', self._schedule.gain(self.gain_mass_of(passage), passage.speed_m_s, tau), passage, tau
        fallback = self.post_passage
        if fallback == 'ti' and self.ti_refused:
            return 'none', f'{reason}; {self.ti_refused}', self._zero, passage, np.nan
        gain = self._schedule.ti_gain if fallback == 'ti' else self._zero
        return fallback, reason, gain, passage, np.nan

    def gain_mass_of(self, passage: Passage) -> float:
        """The mass whose gain the passage gets: ``controller.gain_mass_kg`` if set, else its own; a mass
        beyond the schedule's lightest or heaviest by at most ``controller.schedule_mass_tolerance`` is read
        at that edge (an identified 0.5101 kg for the paper's 0.509 kg ball gets the 0.509 kg gain)."""
        mass = self.gain_mass if np.isfinite(self.gain_mass) else passage.mass_kg
        return self.schedule.clamp(mass, self.mass_tolerance) if self.schedule is not None else mass

    def refusal(self, passage: Passage) -> str:
        """Why this passage cannot be controlled time-varying ('' if it can): its mass (or the fixed gain
        mass) is unknown or outside the schedule and its tolerance, or the guard predicts an unstable loop
        (for the gain applied to the load's mass, at the edge it was clamped to)."""
        s = self._schedule
        mass = self.gain_mass_of(passage)
        if not np.isfinite(mass):
            return f'passage {passage.passage_id}: mass unknown'
        if not s.covers(mass):
            return (f'passage {passage.passage_id}: mass {mass:g} kg outside the gain schedule '
                    f'({s.masses[0]:g}-{s.masses[-1]:g} kg, {100 * self.mass_tolerance:g} % beyond its edges '
                    f'read at them)')
        if self.guard is not None and not np.isfinite(self.gain_mass):
            why = self.guard.check(mass, passage.speed_m_s)
            if why:
                return f'passage {passage.passage_id}: {why}'
        return ''

    def stale(self, age_s: float) -> Command:
        """The command while no state comes (the last one is ``age_s`` old): 0 V, the actuator model
        restarted (the shaker is taken back to rest)."""
        return replace(self.fail(f'no modal state for {age_s * 1e3:.0f} ms'), stale=True)

    def fail(self, reason: str) -> Command:
        """The command of a tick that could not be computed (``reason``): 0 V, the actuator model restarted."""
        self.reset()
        return Command(voltage=0.0, voltage_unsaturated=0.0, requested_mode=self.mode, mode='none', reason=reason,
                       passage_id=0, schedule_mass_kg=np.nan, schedule_speed_m_s=np.nan, load_position_m=np.nan,
                       gain=self._zero.copy(), state_ok=False)

    def step(self, t_s: float, estimate: ModalEstimate | None, passages: Sequence[Passage] = ()) -> Command:
        """The command for the tick at time t_s (the sample time of ``estimate``)."""
        mode, reason, gain, passage, tau = self.law_at(t_s, passages)
        x = np.concatenate([estimate.q, estimate.qdot, [self.z]]) if estimate is not None else np.zeros(0)
        used = np.nonzero(gain)[0]
        state_ok = True
        if mode != 'none':
            if estimate is None or not estimate.valid:
                status = estimate.status if estimate is not None else 'no estimate'
                mode, reason, gain, state_ok = 'none', f'state invalid: {status}', self._zero, False
            elif not np.all(np.isfinite(x[used])):
                status = estimate.status or 'needed state is NaN'
                mode, reason, gain, state_ok = 'none', f'state invalid: {status}', self._zero, False
        u_raw = -float(gain[used] @ x[used]) if mode != 'none' else 0.0
        if not np.isfinite(u_raw):
            mode, reason, gain, u_raw, state_ok = 'none', 'non-finite control value', self._zero, 0.0, False
        u = max(-self.u_max, min(self.u_max, float(u_raw)))
        self.z = self._z_decay * self.z + self._z_gain * u
        p = passage
        return Command(
            voltage=u, voltage_unsaturated=u_raw, requested_mode=self.mode, mode=mode, reason=reason,
            passage_id=p.passage_id if p is not None else 0,
            schedule_mass_kg=self.gain_mass_of(p) if p is not None and mode == 'tv' else np.nan,
            schedule_speed_m_s=p.speed_m_s if p is not None and mode == 'tv' else np.nan,
            load_position_m=tau * self.length if mode == 'tv' else (
                (t_s - p.entry_s) * p.speed_m_s if p is not None else np.nan),
            gain=np.array(gain, dtype=float), state_ok=state_ok)
