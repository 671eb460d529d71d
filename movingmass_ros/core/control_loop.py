"""The controller without ROS: every decision between an input that was admitted and the command it gets.

:class:`ControlLoop` joins the supervision (``core.supervisor``: which mode runs from which tick, the
passages, a series' steps, the driver's answers, stale commands), the laws of the modes
(``core.mode_laws``) and what is learned from each passage (``core.load_watch``). The controller node
checks and converts its messages, hands them here, and publishes what comes back; the three things the
loop does on its own go through the callables it is given: ``set_mode`` (a series' step changes the mode:
the node sets its ``controller.mode`` parameter, whose change comes back as :meth:`request`), ``say`` (a
note for the log) and ``publish_mass`` (an identified mass).

The order of a tick: the first of its messages (the sample or the modal state) begins it
(:meth:`begin_tick`: a mode set since the last tick starts now). Preview answers the sample
(:meth:`sample`), the other modes the state (:meth:`state`); after the command went out, the node
reports it (:meth:`sent`) and the load watch learns from the tick (:meth:`learn` in preview,
:meth:`pair` otherwise, where a tick's sample and its voltage meet in either order).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from movingmass_ros.core.arrays import Array, Flags
from movingmass_ros.core.control import Command, Passage
from movingmass_ros.core.estimator import ModalEstimate
from movingmass_ros.core.load_watch import LoadWatch
from movingmass_ros.core.loop_stats import LoopStats
from movingmass_ros.core.mass_id import MassEstimate
from movingmass_ros.core.mode_laws import ModeLaws
from movingmass_ros.core.notes import Note
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import UNCONFIRMED, Planner
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.core.supervisor import StepCursor, Supervisor
from movingmass_ros.params import RigConfig

DRIVER_INACTIVE = 'the shaker driver is not active'
UNCONFIRMED_TICKS = 3    # preview: commands in a row the driver has not answered by the next sample -> open loop


class ControlLoop:
    """One controller's decisions, tick by tick.

    Args:
        cfg: configuration (``controller.mode`` runs from the start).
        schedule: the time-varying gain schedule.
        planner: the preview plans' designer, started if its argument is True (``ModeLaws``).
        stale_after_s: no state for this long: stale commands (the node's ``stale_after_s``).
        deadline_s: a tick computed in longer missed its deadline (the loop's statistics, ``stats``).
        lockstep: the run is on simulated time: a due plan is waited for, and a command counts as unanswered
            one sample later (the plant may send the next sample before the status reaches the node).
        set_mode: how a series step changes the mode (default: :meth:`request` directly).
        say: where notes go (default: dropped).
        publish_mass: where identified masses go (default: dropped).
    """

    def __init__(self, cfg: RigConfig, schedule: GainSchedule, planner: Callable[[bool], Planner | None], *,
                 stale_after_s: float, deadline_s: float, lockstep: bool, set_mode: Callable[[str], None] | None = None,
                 say: Callable[[Note], None] = lambda _note: None,
                 publish_mass: Callable[[MassEstimate], None] = lambda _estimate: None) -> None:
        ctl = cfg.controller
        self.cfg = cfg
        self.lockstep = lockstep
        self.sup = Supervisor(ctl.mode, ctl.period_s, mass_source=ctl.mass_source, prior_mass_kg=ctl.mass_id_prior_kg,
                              stale_after_s=stale_after_s, status_slack_ticks=int(lockstep),
                              unconfirmed_ticks=UNCONFIRMED_TICKS)
        design = PreviewDesign(cfg)
        self.laws = ModeLaws(cfg, schedule, design, planner)
        self.watch = LoadWatch(design, ctl.mass_id_prior_kg, ctl.mass_id_fraction, ctl.preview_settle_s,
                               ctl.preview_model_nrmse, ctl.mass_id_disagreement)
        self.planner = planner
        self.set_mode = set_mode if set_mode is not None else self.request
        self.say = say
        self.publish_mass = publish_mass
        self.stats = LoopStats(deadline_s)
        self.driver_inactive = False                 # the shaker driver said it is not active (lifecycle)
        self.last_sample_s: float | None = None      # of any mode: a series switches to preview between samples
        if self.laws.law.ti_refused:
            say(('error', f'{self.laws.law.ti_refused}: 0 V instead of the time-invariant law'))

    @property
    def mode(self) -> str:
        """The mode that runs."""
        return self.sup.mode

    @property
    def passages(self) -> dict[int, Passage]:
        """The passages known, by id, as the laws get them."""
        return self.sup.passages

    # ---- parameters, passages, series ------------------------------------------------------------

    def request(self, mode: str) -> None:
        """``mode`` runs from the next tick that begins."""
        self.sup.request(mode)

    def set_parameter(self, name: str, value: Any) -> Note | None:
        """A run-time change of one of the controller's parameters (checked already); what to log."""
        if name == 'controller.mode':
            self.request(value)
            return 'info', f'mode -> {value}'
        if name == 'controller.post_passage':
            self.laws.set_post_passage(value)
        elif name == 'controller.mass_source':
            self.sup.mass_source = value
            return 'info', f'mass source -> {value} (from the next passage)'
        elif name == 'controller.gain_mass_kg':
            self.laws.law.gain_mass = value
            return 'info', 'time-varying gain: ' + (f'of {value:g} kg for every load' if math.isfinite(value)
                                                    else 'scheduled by each load\'s mass')
        return None

    def offer(self, passage: Passage, decided_s: float, problem: Callable[[], str]) -> str:
        """A passage the gates decided at ``decided_s``: why it is refused ('' if it is taken, or is the same
        announcement again); ``problem`` says what is wrong with its gates' stamps, asked for a new one only.
        A passage taken runs its series step, asks preview for its plan, and says if tv will not control it."""
        if (known := self.sup.known(passage)) is not None:
            return known
        if why := problem():
            return why
        passage = self.sup.accept(passage, decided_s)
        if self.sup.series is not None:
            self._series_step(passage.passage_id)
        if self.mode == 'preview':
            self.laws.prepare_preview(decided_s, self.last_sample_s, self.sup.announced())
        refusal = self.laws.law.refusal(passage)  # decided now, before the load reaches the beam
        if refusal and self.mode == 'tv':
            self.say(('warning', f'{refusal}: not controlled time-varying, {self.laws.law.post_passage} instead'))
        return ''

    def start_series(self, cursor: StepCursor, n_steps: int, preview: bool) -> None:
        """A series plan of ``n_steps`` (``preview``: some run preview): no control until its first passage;
        the same plan again changes nothing."""
        if not self.sup.start_series(cursor):
            return
        self.planner(preview)
        self.say(('info', f'series {cursor.plan.series_id}: {n_steps} passages planned; no control between them'))
        self._change_mode('none')

    def _series_step(self, passage_id: int) -> None:
        """An accepted passage of a series runs its step's control until preview_settle_s after its exit."""
        assert self.sup.series is not None
        plan = self.sup.series.plan
        if (taken := self.sup.series_step(passage_id, self.cfg.controller.preview_settle_s)) is None:
            self.say(('warning', f'series {plan.series_id} is done: passage {passage_id} runs mode {self.mode}'))
            return
        index, step = taken
        self.say(('info', f'series {plan.series_id}: passage {passage_id} is step {index + 1} of {len(plan.steps)}: '
                          f'{step.control} (planned {step.mass_kg:g} kg at {step.speed_m_s:g} m/s, repeat '
                          f'{step.repeat})'))
        self._change_mode(step.control)

    def _change_mode(self, mode: str) -> None:
        if self.sup.differs(mode):
            self.set_mode(mode)

    # ---- ticks -----------------------------------------------------------------------------------

    def leaves_preview(self, tick: int, t_s: float, authentic: Callable[[], bool]) -> bool:
        """In preview, a tick's modal state: whether it begins the tick and the mode then is no longer preview
        (a mode set, or a series step that ended). ``authentic`` is asked only when the tick could change
        the mode."""
        if (self.sup.series_until_s is not None or self.sup.next_mode is not None) and authentic():
            self.begin_tick(tick, t_s)
        return self.mode != 'preview'

    def begin_tick(self, tick: int, t_s: float) -> None:
        """The first message of a tick (its sample or its state, whichever came first): a series step that is
        over ends, and a mode set since the last tick starts, so both messages of a tick see one mode."""
        if not self.sup.begin(tick):
            return
        if self.sup.series_over(t_s):
            self._change_mode('none')              # (requested through set_mode: this tick on)
        if (was := self.sup.switch()) is not None:
            self.laws.switch(was, self.mode)

    def sample(self, tick: int, t_s: float, now_s: float, w: Array, valid: Flags) -> Command | None:
        """A new tick's deflection sample (m, validity per sensor): in preview its command; in the other modes
        None (kept until the tick's state is answered, :meth:`pair`)."""
        self.last_sample_s = t_s
        if self.mode != 'preview':
            self.pair(tick, sample=(t_s, w, valid))
            return None
        self._arrived(tick, t_s, now_s)
        if self.sup.unanswered(now_s):
            why = f'{UNCONFIRMED} {UNCONFIRMED_TICKS} commands in time'
            self.laws.preview.open_loop(why)
            self.say(('error', f'{why}: preview loop opened, 0 V until the next load'))
        cmd = self.laws.preview.step(t_s, w, valid, self.sup.announced(), wait=self.lockstep)
        if (note := self.laws.late_plan(t_s, cmd.reason)) is not None:
            self.say(note)
        return self._held(cmd)

    def state(self, tick: int, t_s: float, now_s: float, estimate: ModalEstimate) -> Command:
        """A new tick's modal state (not in preview): its command."""
        self._arrived(tick, t_s, now_s)
        return self._held(self.laws.state_law(self.mode).step(t_s, estimate, list(self.sup.passages.values())))

    def _held(self, cmd: Command) -> Command:
        """0 V while the shaker driver is not active, with the reason (the law ran: its filter follows the
        0 V the driver reports)."""
        if not self.driver_inactive:
            return cmd
        return replace(cmd, voltage=0.0, voltage_unsaturated=0.0, mode='none',
                       reason=f'{DRIVER_INACTIVE}: 0 V until it is active again')

    def _arrived(self, tick: int, t_s: float, now_s: float) -> None:
        """The input a tick is answered on came (counted; passages long gone are dropped)."""
        self.sup.state_came(now_s)
        self.stats.arrival(tick, now_s, t_s)
        self.sup.forget(t_s)

    def sent(self, tick: int, cmd: Command, now_s: float) -> None:
        """A command for ``tick`` went out at ``now_s``."""
        self.sup.sent(tick, cmd.stale, now_s)

    def fail(self, reason: str) -> Command:
        """The command of a tick that could not be computed: 0 V."""
        return self.laws.law.fail(reason)

    def status(self, tick: int, voltage_v: float, inactive: bool = False) -> str:
        """The driver's status for ``tick`` with the voltage it applied and whether it is not active: why it
        is refused ('' if taken; the first status of the last command gives the preview filter the voltage
        the shaker got)."""
        refused, first = self.sup.status(tick)
        if refused:
            return refused
        if first:
            self.laws.preview.set_applied(voltage_v)
        if inactive != self.driver_inactive:
            self.driver_inactive = inactive
            self.say(('error', f'{DRIVER_INACTIVE} (lifecycle): commanding 0 V until it is active again')
                     if inactive else ('info', 'the shaker driver is active again: the law\'s commands go out'))
        return ''

    def stale(self, now_s: float) -> Command | None:
        """The stale command due now (no state for ``stale_after_s``), else None."""
        if (age := self.sup.stale_due(now_s)) is None:
            return None
        self.stats.stale()
        return self.laws.stale(self.mode, age)

    # ---- what each passage teaches -----------------------------------------------------------------

    def pair(self, tick: int, **part: Any) -> None:
        """ti/tv: a tick's ``sample=(t_s, w, valid)`` or its command's ``voltage=V``; once both came, the load
        watch learns from the tick."""
        if (pair := self.sup.pair(tick, **part)) is not None:
            self.learn(pair.t_s, pair.w, pair.valid, pair.voltage)

    def learn(self, t_s: float, w: Array, valid: Flags, voltage_v: float) -> None:
        """The load watch's tick (after the command: it needs the voltage); a mass identified is published."""
        learned = self.watch.observe(self.sup, t_s, w, valid, voltage_v)
        if learned.model_refusal is not None:
            self.laws.refuse_preview(learned.model_refusal)
        for note in learned.notes:
            self.say(note)
        if learned.estimate is not None:
            self.publish_mass(learned.estimate)
