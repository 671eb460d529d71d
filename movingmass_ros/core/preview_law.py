"""The preview controller of one tick: deflection samples + announced passages -> shaker voltage.

It runs the load-aware Kalman filter (``core.kalman``) on the samples and the preview LQ law
(``core.preview``) on the filter's state. When the light gates announce a load, the plan is designed
for the loads known then (their believed mass and speed, and the entry time the gates predict), over
the ticks from that one until the last of them has left and the beam settled; the filter predicts
with the same model (gravity of the believed loads, the delay, the voltages the shaker got). Outside
a plan (before a load, after the horizon, a load of unknown mass) the empty-beam law runs. A model
that did not explain the last no-control passage (``core.model_check``, set as ``model_refusal`` by
whoever runs the check) gets no plan: the post-passage law runs instead (``controller.post_passage``:
ti, the empty-beam law; none, 0 V). It fails safe like :class:`core.control.ControlLaw`: an invalid or
non-finite state commands 0 V, and so does a loop that runs away (``core.divergence``), until the next load.

Who designs the plan is a :class:`Planner`: :class:`InlinePlanner` designs it when asked (offline,
replay); the controller node hands it to a worker process (``runtime.plan_worker``), so the design does
not hold up the ticks, and the law runs on with the plan it has (the reason says ``PLAN_PENDING``)
until the new one is there.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from movingmass_ros.core.arrays import Array, Flags
from movingmass_ros.core.beam import Load
from movingmass_ros.core.control import Command, Passage
from movingmass_ros.core.delayed import DelayedMaps
from movingmass_ros.core.divergence import DivergenceGuard
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.kalman import LoadKalmanFilter
from movingmass_ros.core.preview import PreviewDesign, PreviewPlan
from movingmass_ros.params import RigConfig

NO_LOAD = 'no load announced'
"""The reason of a preview tick before any plan: the empty-beam law."""
PLAN_PENDING = 'preview plan pending'
"""The start of the reason of a tick whose plan was due but not designed yet (the law it had runs on)."""
UNCONFIRMED = 'the shaker driver confirmed none of the last'
"""The start of the reason of a loop the node opened because the driver did not answer its commands."""
MODEL_CHECK = 'model check:'
"""The start of the reason of a tick refused preview because the model did not fit the last no-control passage."""
LIMITED = 'the load needs more than the voltage limit: its plan keeps within'
"""The start of the reason of a preview tick whose plan was designed inside the limit (``core.preview_limit``):
the shaker, as the model knows it, is too weak for this load."""
_BRIDGE_TICKS = 67
"""Ticks without a sample (1 s) the filter predicts through when the samples come back; after a longer gap
(the law resumed in preview after another mode) it predicts one tick."""


@dataclass(frozen=True)
class PlanRequest:
    """A plan to design: the believed ``loads`` (passages ``ids``) over the ticks from ``t0_s``."""

    loads: tuple[Load, ...]
    t0_s: float
    ids: tuple[int, ...]


class Planner(Protocol):
    """Designs plans for a :class:`PreviewLaw`."""

    def submit(self, request: PlanRequest) -> None:
        """Start designing the plan of ``request``."""

    def collect(self, wait_for: PlanRequest | None = None) -> list[tuple[PlanRequest, PreviewPlan | None, str]]:
        """The plans designed since the last call, as (request, plan, error): plan None and the error
        in words if the design failed. ``wait_for``: block until that request's plan is there."""


class InlinePlanner:
    """Designs each plan when it is submitted (offline and replay: the plan is there at once).

    Args:
        design: the preview design.
        shared: plans designed before, by request, to take instead of designing them again, and to which
            this planner adds its own (a sweep's passages that differ only in their noise share one dict:
            the plan depends on the believed loads and the first tick alone).
    """

    def __init__(self, design: PreviewDesign, shared: dict[PlanRequest, PreviewPlan] | None = None) -> None:
        self.design = design
        self.shared = shared if shared is not None else {}
        self.done: list[tuple[PlanRequest, PreviewPlan | None, str]] = []

    def submit(self, request: PlanRequest) -> None:
        plan = self.shared.get(request)
        if plan is None:
            plan = self.shared[request] = self.design.plan(request.loads, request.t0_s)
        self.done.append((request, plan, ''))

    def collect(self, wait_for: PlanRequest | None = None) -> list[tuple[PlanRequest, PreviewPlan | None, str]]:
        done, self.done = self.done, []
        return done



class PreviewLaw:
    """Stateful preview controller (filter state, plans, the last two voltages applied).

    A plan takes 7-42 ms to design (1-0.15 m/s, docs/results/preview.md). ``prepare`` asks the planner for it
    as soon as the passage is known, for the first tick that may use it (a node calls it when the
    gates' message arrives); ``step`` prepares it itself when nobody did (offline, replay), so the plan
    and the tick it starts at are the same either way. A plan that comes after its first tick is taken
    up at the tick it comes (its gains are indexed by time).

    Args:
        cfg: configuration.
        design: the preview design of ``cfg`` (shared between runs: the empty-beam law is solved once).
        planner: who designs the plans (default: :class:`InlinePlanner` of ``design``).
    """

    def __init__(self, cfg: RigConfig, design: PreviewDesign | None = None, planner: Planner | None = None) -> None:
        self.design = design if design is not None else PreviewDesign(cfg)
        self.planner = planner if planner is not None else InlinePlanner(self.design)
        self.period = cfg.controller.period_s
        self.u_max = cfg.shaker.voltage_limit_v
        self.length = cfg.beam.length_m
        self.n = cfg.controller.n_modes
        self.filter = LoadKalmanFilter(cfg)
        self.guard = DivergenceGuard(cfg)
        self.deflection_limit = cfg.controller.preview_guard_deflection
        self.plan: PreviewPlan | None = None
        self.plan_ids: tuple[int, ...] = ()     # the passages of the current plan
        self.pending: tuple[PreviewPlan | None, tuple[int, ...], float] | None = None   # (plan, ids, from t)
        self.awaited: PlanRequest | None = None  # the plan asked for and not designed yet
        self.planned: dict[int, Passage] = {}   # passages a plan (current or pending) has taken up, as it had them
        self.u_prev = 0.0                       # the voltage of the last tick (u_{k-1})
        self.u_prev2 = 0.0                      # and of the one before (u_{k-2})
        self.t_last: float | None = None
        self.last_estimate: ModalEstimate | None = None
        self.reason = ''                        # why the current plan is not a preview (e.g. mass unknown)
        self.model_refusal = ''                 # why the model may not be used for a plan (core.model_check)
        self.post_passage = cfg.controller.post_passage
        self.coast = cfg.controller.preview_coast_s
        self.release = cfg.controller.preview_release_s
        self.gap: deque[float] = deque(maxlen=_BRIDGE_TICKS)   # the stale commands' voltages since the last sample (V)

    def _maps(self, t_s: float) -> tuple[DelayedMaps, int]:
        """The filter's model over the tick starting at t_s: the plan's, or the empty beam's (maps, tick)."""
        plan = self.plan
        j = plan.index(t_s) if plan is not None else None
        return (plan.maps, j) if plan is not None and j is not None else (self.design.empty, 0)

    def steady(self, t_s: float) -> bool:
        """Whether the sample of t_s follows the last one by one tick, with no stale command between them: the
        filter's prediction to it is then the one tick :meth:`predicting` gives (what :meth:`predict_to` runs then)."""
        return self.t_last is not None and not self.gap and round((t_s - self.t_last) / self.period) == 1

    def predicting(self) -> tuple[DelayedMaps, int, float, float]:
        """The one tick a :meth:`steady` sample's prediction runs: (maps, tick, u_{k-2}, u_{k-1})."""
        assert self.t_last is not None
        maps, j = self._maps(self.t_last)
        return maps, j, self.u_prev2, self.u_prev

    def open_loop(self, reason: str) -> None:
        """Stop the feedback for ``reason`` (the shaker does not confirm the commands it gets): the
        voltage ramps to 0 V from the last one applied, until the next load (``core.divergence``)."""
        self.guard.trip(reason, self.u_prev)

    def stale(self, age_s: float) -> Command:
        """The command while no sample comes (the last one is ``age_s`` old, s): the last voltage held while
        ``age_s`` <= ``controller.preview_coast_s`` (a stalled host), then ramped to 0 V over
        ``controller.preview_release_s`` (the sensors are gone): a step to 0 V mid-passage drops the load's
        whole weight onto the beam at once (140-150 % of no control). The law is not stepped; what was
        commanded is kept for its next sample, whose filter predicts through the ticks it missed."""
        held = self.u_prev if np.isfinite(self.u_prev) else 0.0
        hold = age_s <= self.coast
        past = age_s - self.coast
        u = held if hold else (held * max(0.0, 1.0 - past / self.release) if self.release > 0 else 0.0)
        self.gap.append(u)
        what = 'the last voltage held' if hold else ('ramping to 0 V' if u else '0 V')
        return Command(voltage=u, voltage_unsaturated=u, requested_mode='preview', mode='preview' if hold else 'none',
                       reason=f'no sample for {age_s * 1e3:.0f} ms: {what}',
                       passage_id=0, schedule_mass_kg=np.nan, schedule_speed_m_s=np.nan, load_position_m=np.nan,
                       gain=np.zeros(2 * self.n + 1), state_ok=False, stale=True)

    def predict_to(self, t_s: float) -> None:
        """The filter from the last sample's tick to the tick of t_s: over each tick missed between them
        (at most _BRIDGE_TICKS; a law resumed after longer predicts one tick, as from a standstill) with
        the voltage the shaker had then: the last one until the stale commands began, then theirs."""
        assert self.t_last is not None
        missed = max(0, round((t_s - self.t_last) / self.period) - 1)
        missed = missed if missed <= _BRIDGE_TICKS else 0
        tail = list(self.gap)[-missed:] if missed else []
        held = [self.u_prev] * (missed - len(tail)) + tail
        u2, u1 = self.u_prev2, self.u_prev
        maps, j = self._maps(self.t_last)
        self.filter.predict(maps, u2, u1, j)
        for i, u in enumerate(held, start=1):
            maps, j = self._maps(self.t_last + i * self.period)
            self.filter.predict(maps, u1, u, j)
            u2, u1 = u1, u
        self.u_prev2, self.u_prev = u2, u1
        self.gap.clear()

    def set_applied(self, voltage_v: float) -> None:
        """The voltage the shaker really applied for the last tick (its driver's status), when it differs
        from the command (a late or refused command, the watchdog): the filter predicts with it."""
        if np.isfinite(voltage_v):
            self.u_prev = float(voltage_v)

    def prepare(self, t_s: float, announced: Sequence[tuple[float, Passage]]) -> None:
        """Ask for the plan of the tick at t_s if a passage that no plan has taken up may be used then.

        A passage decided at t_d is used from the first tick after the one during which it was decided
        (t_d <= t - T): the node receives it one hop after the sample of that tick, and replay must
        reproduce the same tick. The plan covers every load still on the beam or settling at t_s. A
        passage whose values changed since it was planned (its mass identified) is planned again."""
        passages = [p for decided, p in announced if decided <= t_s - self.period + 1e-9]
        if all((q := self.planned.get(p.passage_id)) is p or q == p for p in passages):    # identity: cheap
            return
        self.planned.update({p.passage_id: p for p in passages})
        live = [p for p in passages if p.exit_s + self.design.settle > t_s]
        ids = tuple(p.passage_id for p in live)
        unknown = [p.passage_id for p in live if not np.isfinite(p.mass_kg)]
        self.reason = f'passage {unknown[0]}: mass unknown, no preview' if unknown else ''
        if live and self.model_refusal:
            self.reason = f'{self.model_refusal}; {self.post_passage} instead'
        self.awaited = None
        if unknown or not live or self.model_refusal:
            self.pending = (None, (), t_s)            # no plan: no passage of it
            return
        self.awaited = PlanRequest(tuple(Load(p.mass_kg, p.speed_m_s, p.entry_s) for p in live), t_s, ids)
        self.planner.submit(self.awaited)

    def awaited_due(self, t_s: float) -> bool:
        """Whether a plan asked for should be in use at t_s and is not designed yet."""
        return self.awaited is not None and self.awaited.t0_s <= t_s + 0.25 * self.period

    def _collect(self, t_s: float, wait: bool) -> None:
        """Take the awaited plan from the planner (waiting for it if ``wait`` and it is due at t_s)."""
        for request, plan, error in self.planner.collect(self.awaited if wait and self.awaited_due(t_s) else None):
            if request != self.awaited:
                continue                         # superseded by a later announcement
            self.awaited = None
            self.pending = (plan, request.ids if plan is not None else (), request.t0_s)
            self.reason = f'passage {request.ids[-1]}: preview plan failed ({error}), no preview' if error else ''

    def _install(self, t_s: float) -> None:
        """The pending plan replaces the current one from its first tick on. A load whose mass the new
        plan corrects (identified): the filter's modal forces no longer carry that error."""
        if self.pending is not None and self.pending[2] <= t_s + 0.25 * self.period:
            old = dict(zip(self.plan_ids, self.plan.loads, strict=True)) if self.plan is not None else {}
            self.plan, self.plan_ids, _ = self.pending
            self.pending = None
            self.guard.reset()                   # a new load: the loop starts afresh
            for pid, load in zip(self.plan_ids, self.plan.loads if self.plan is not None else (), strict=True):
                before = old.get(pid)
                x = load.position(t_s)
                if before is not None and before.mass_kg != load.mass_kg and 0.0 <= x <= self.length:
                    g = self.design.model.beam.gravity_m_s2     # the force the old plan lacked: -(m - m_old) g psi
                    self.filter.explain(-(load.mass_kg - before.mass_kg) * g * self.design.model.psi(x))

    def _deflection_guard(self, plan: PreviewPlan, seen_m: float) -> None:
        """Open the loop when a sensor sees more than ``preview_guard_deflection`` of the no-control peak
        the model predicts for ``plan`` (``PreviewPlan.none_peak_m``, from its design): whatever the model
        got wrong (the shaker's gain above all), the beam is then on its way to worse than no control, and
        no control is what opening the loop leaves (the voltage ramps to 0 V from the last one applied: a
        step to the plan's feedforward kicked the beam harder). ``seen_m``: the largest deflection of the
        sample's valid sensors (:func:`largest_deflection`; -inf if none)."""
        limit = self.deflection_limit * plan.none_peak_m
        if self.guard.tripped or not math.isfinite(limit) or not seen_m > limit:
            return
        self.guard.trip(f'deflection guard: {seen_m * 1e3:.3f} mm at a sensor, '
                        f'{100 * seen_m / plan.none_peak_m:.0f} % of the no-control peak the model predicts',
                        self.u_prev)

    def step(self, t_s: float, w: Array, valid: Flags, announced: Sequence[tuple[float, Passage]] = (),
             install: bool = True, wait: bool = True) -> Command:
        """The command for the sample of time t_s (deflections w in m, per-sensor validity), with the
        passages announced so far as (time decided, passage). ``install`` False: a pending plan is not
        taken up at this tick (replay of a run whose node had not received the passage or the plan yet:
        its command said NO_LOAD or PLAN_PENDING). ``wait`` False: a plan that is due but not designed
        yet is not waited for (real time); the law it had runs on."""
        if self.t_last is not None:
            self.predict_to(t_s)
        estimate = self.filter.update(w, valid)
        self.last_estimate = estimate
        j, K, reason = self.gain(t_s, float(largest_deflection(w, valid)), announced, install, wait)
        u_raw = -float(K @ np.concatenate([self.filter.x, [self.u_prev], self.filter.delta, [1.0]]))
        u, u_raw, mode, reason, state_ok = self.finish(t_s, j, reason, u_raw, estimate.valid, estimate.status)
        on = [(pid, ld) for pid, ld in zip(self.plan_ids, self.plan.loads, strict=True)
              if 0.0 <= ld.position(t_s) <= self.length] if j is not None and self.plan is not None else []
        pid, load = on[0] if on else (0, None)
        return Command(
            voltage=u, voltage_unsaturated=u_raw, requested_mode='preview', mode=mode,
            reason=reason,
            passage_id=pid,
            schedule_mass_kg=load.mass_kg if load is not None else np.nan,
            schedule_speed_m_s=load.speed_m_s if load is not None else np.nan,
            load_position_m=float(load.position(t_s)) if load is not None else np.nan,
            gain=np.array(K[:2 * self.n + 1], dtype=float), state_ok=state_ok)

    def gain(self, t_s: float, seen_m: float, announced: Sequence[tuple[float, Passage]], install: bool = True,
             wait: bool = True) -> tuple[int | None, Array, str]:
        """The events of the tick at t_s (the plan asked for, taken up, the deflection guard on the sample's
        largest deflection ``seen_m``) and the gain on [x; u_prev; delta; 1] they leave: (the plan's tick or
        None, gain, reason). Arguments as :meth:`step`."""
        self.prepare(t_s, announced)
        self._collect(t_s, wait)
        if install:
            self._install(t_s)
        plan = self.plan
        j = plan.index(t_s) if plan is not None else None
        if plan is not None and j is not None:
            self._deflection_guard(plan, seen_m)
            K = plan.gains[j]
            reason = f'{LIMITED} {self.design.bound_v:g} V' if plan.constrained else ''
        else:
            K = self.design.empty_gain()
            reason = self.reason or (NO_LOAD if self.plan is None else 'after the preview horizon')
        if self.awaited is not None and self.awaited_due(t_s):
            reason = f'{PLAN_PENDING} (passage {self.awaited.ids[-1]})'
        return j, K, reason

    def finish(self, t_s: float, j: int | None, reason: str, u_raw: float, state_ok: bool,
               status: str) -> tuple[float, float, str, str, bool]:
        """The voltage of the tick at t_s from the law's ``u_raw`` (V) and :meth:`gain`'s tick and reason: 0 V for
        a state that is not ``state_ok`` (``status`` says why) or a non-finite value, the divergence guard's, the
        limit. Returns (voltage, voltage before the limit, mode, reason, whether the state and its value were
        usable); the law moves on to the next tick."""
        mode = 'preview'
        if j is None and reason.startswith(MODEL_CHECK) and self.post_passage == 'none':
            mode, u_raw = 'none', 0.0
        if not state_ok:
            mode, reason, u_raw = 'none', f'state invalid: {status}', 0.0
        elif not math.isfinite(u_raw):
            mode, reason, u_raw, state_ok = 'none', 'non-finite control value', 0.0, False
        else:
            u_raw, why = self.guard.command(u_raw)
            mode, reason = ('none', why) if why else (mode, reason)
        u = max(-self.u_max, min(self.u_max, float(u_raw)))
        self.u_prev2, self.u_prev, self.t_last = self.u_prev, u, t_s
        return u, u_raw, mode, reason, state_ok


def largest_deflection(w: Array, valid: Flags) -> Array:
    """The largest |deflection| (m) of a sample's valid, finite sensors, -inf if there is none: of one sample
    (S,), or of each of several (B, S) with the same validity (S,)."""
    w = np.asarray(w, dtype=float)
    with np.errstate(invalid='ignore'):
        seen: Array = np.max(np.where(np.asarray(valid, dtype=bool) & np.isfinite(w), np.abs(w), -np.inf), axis=-1)
    return seen
