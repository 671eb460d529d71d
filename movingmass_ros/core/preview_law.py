"""The preview controller of one tick: deflection samples + announced passages -> shaker voltage.

It runs the load-aware Kalman filter (``core.kalman``) on the samples and the preview LQ law
(``core.preview``) on the filter's state. When the light gates announce a load, the plan is designed
for the loads known then (their believed mass and speed, and the entry time the gates predict), over
the ticks from that one until the last of them has left and the beam settled; the filter predicts
with the same model (gravity of the believed loads, the delay, the voltages the shaker got). Outside
a plan (before a load, after the horizon, a load of unknown mass) the empty-beam law runs. It fails
safe like :class:`core.control.ControlLaw`: an invalid or non-finite state commands 0 V.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from movingmass_ros.core.beam import Load
from movingmass_ros.core.control import Command, Passage
from movingmass_ros.core.delayed import DelayedMaps
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.kalman import LoadKalmanFilter
from movingmass_ros.core.preview import PreviewDesign, PreviewPlan
from movingmass_ros.params import RigConfig

Array = NDArray[np.float64]

NO_LOAD = 'no load announced'
"""The reason of a preview tick before any plan: the empty-beam law."""



class PreviewLaw:
    """Stateful preview controller (filter state, plans, the last two voltages applied).

    A plan takes 5-21 ms to design (1-0.15 m/s, docs/preview.md). ``prepare`` designs it as soon as
    the passage is known, for the first tick that may use it (a node calls it when the gates' message
    arrives, between two samples); ``step`` prepares it itself when nobody did (offline, replay), so
    the plan and the tick it starts at are the same either way.

    Args:
        cfg: configuration.
        design: the preview design of ``cfg`` (shared between runs: the empty-beam law is solved once).
    """

    def __init__(self, cfg: RigConfig, design: PreviewDesign | None = None) -> None:
        self.design = design if design is not None else PreviewDesign(cfg)
        self.period = cfg.controller.period_s
        self.u_max = cfg.shaker.voltage_limit_v
        self.length = cfg.beam.length_m
        self.n = cfg.controller.n_modes
        self.filter = LoadKalmanFilter(cfg)
        self.plan: PreviewPlan | None = None
        self.plan_ids: tuple[int, ...] = ()     # the passages of the current plan
        self.pending: tuple[PreviewPlan | None, tuple[int, ...], float] | None = None   # (plan, ids, from t)
        self.planned: set[int] = set()          # passages a plan (current or pending) has taken up
        self.u_prev = 0.0                       # the voltage of the last tick (u_{k-1})
        self.u_prev2 = 0.0                      # and of the one before (u_{k-2})
        self.t_last: float | None = None
        self.last_estimate: ModalEstimate | None = None
        self.reason = ''                        # why the current plan is not a preview (e.g. mass unknown)

    def _maps(self, t_s: float) -> DelayedMaps:
        """The filter's model over the tick starting at t_s: the plan's, or the empty beam's."""
        j = self.plan.index(t_s) if self.plan is not None else None
        return self.plan.maps.tick(j) if j is not None else self.design.empty

    def set_applied(self, voltage_v: float) -> None:
        """The voltage the shaker really applied for the last tick (its driver's status), when it differs
        from the command (a late or refused command, the watchdog): the filter predicts with it."""
        if np.isfinite(voltage_v):
            self.u_prev = float(voltage_v)

    def prepare(self, t_s: float, announced: Sequence[tuple[float, Passage]]) -> None:
        """Design the plan of the tick at t_s if a passage that no plan has taken up may be used then.

        A passage decided at t_d is used from the first tick after the one during which it was decided
        (t_d <= t - T): the node receives it one hop after the sample of that tick, and replay must
        reproduce the same tick. The plan covers every load still on the beam or settling at t_s."""
        passages = [p for decided, p in announced if decided <= t_s - self.period + 1e-9]
        if all(p.passage_id in self.planned for p in passages):
            return
        self.planned |= {p.passage_id for p in passages}
        live = [p for p in passages if p.exit_s + self.design.settle > t_s]
        ids = tuple(p.passage_id for p in live)
        unknown = [p.passage_id for p in live if not np.isfinite(p.mass_kg)]
        plan = None if unknown or not live else self.design.plan(
            [Load(p.mass_kg, p.speed_m_s, p.entry_s) for p in live], t_s)
        self.pending = (plan, ids, t_s)
        self.reason = f'passage {unknown[0]}: mass unknown, no preview' if unknown else ''

    def _install(self, t_s: float) -> None:
        """The pending plan replaces the current one from its first tick on."""
        if self.pending is not None and self.pending[2] <= t_s + 0.25 * self.period:
            self.plan, self.plan_ids, _ = self.pending
            self.pending = None

    def step(self, t_s: float, w: Array, valid: Sequence[bool], announced: Sequence[tuple[float, Passage]] = (),
             install: bool = True) -> Command:
        """The command for the sample of time t_s (deflections w in m, per-sensor validity), with the
        passages announced so far as (time decided, passage). ``install`` False: a pending plan is not
        taken up at this tick (replay of a run whose node had not received the passage yet: its
        command said NO_LOAD)."""
        if self.t_last is not None:
            self.filter.predict(self._maps(self.t_last), self.u_prev2, self.u_prev)
        estimate = self.filter.update(w, valid)
        self.last_estimate = estimate
        self.prepare(t_s, announced)
        if install:
            self._install(t_s)
        reason = self.reason
        j = self.plan.index(t_s) if self.plan is not None else None
        if j is not None:
            K = self.plan.gains[j]
        else:
            K = self.design.empty_gain()
            reason = reason or (NO_LOAD if self.plan is None else 'after the preview horizon')
        xi = np.concatenate([self.filter.x, [self.u_prev], self.filter.delta, [1.0]])
        mode, state_ok = 'preview', True
        u_raw = -float(K @ xi)
        if not estimate.valid:
            mode, reason, u_raw, state_ok = 'none', f'state invalid: {estimate.status}', 0.0, False
        elif not np.isfinite(u_raw):
            mode, reason, u_raw, state_ok = 'none', 'non-finite control value', 0.0, False
        u = float(np.clip(u_raw, -self.u_max, self.u_max))
        self.u_prev2, self.u_prev, self.t_last = self.u_prev, u, t_s
        on = [(pid, ld) for pid, ld in zip(self.plan_ids, self.plan.loads, strict=True)
              if 0.0 <= ld.position(t_s) <= self.length] if j is not None and self.plan is not None else []
        pid, load = on[0] if on else (0, None)
        return Command(
            voltage=u, voltage_unsaturated=u_raw, requested_mode='preview', mode=mode,
            reason='' if j is not None and mode == 'preview' else reason,
            passage_id=pid,
            schedule_mass_kg=load.mass_kg if load is not None else np.nan,
            schedule_speed_m_s=load.speed_m_s if load is not None else np.nan,
            load_position_m=float(load.position(t_s)) if load is not None else np.nan,
            gain=np.array(K[:2 * self.n + 1], dtype=float), state_ok=state_ok)
