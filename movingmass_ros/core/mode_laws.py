"""The laws of the controller's modes, and what a change of mode does to them.

none, ti and tv run the paper's law (``core.control``) on the estimator's modal states; excite plays the
identification signal (``core.excitation``) from its start each time the mode is set; preview runs
``core.preview_law`` on the deflection samples, a new law (its filter from rest) each time the mode is
set. While preview or excite runs, the paper's law is in mode none (it still answers a failed tick).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from movingmass_ros.core.control import Command, ControlLaw, Passage
from movingmass_ros.core.excitation import ExcitationLaw
from movingmass_ros.core.guard import StabilityGuard
from movingmass_ros.core.notes import Note
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.preview_law import PLAN_PENDING, Planner, PreviewLaw
from movingmass_ros.core.schedule import GainSchedule
from movingmass_ros.params import RigConfig


def law_mode(mode: str) -> str:
    """The mode of the paper's law while the controller runs ``mode``: none under preview and excite,
    which have laws of their own."""
    return 'none' if mode in ('preview', 'excite') else mode


class ModeLaws:
    """The three laws of one controller (which mode runs, the caller says: ``core.supervisor``).

    Args:
        cfg: configuration (``controller.mode`` is the mode at start).
        schedule: the time-varying gain schedule.
        design: the preview design (shared by every preview law and the controller's load watch).
        planner: the preview plans' designer; its argument says whether it must be running (``True`` when a
            preview law is made in mode preview); ``None``: plans designed inline.
    """

    def __init__(self, cfg: RigConfig, schedule: GainSchedule, design: PreviewDesign,
                 planner: Callable[[bool], Planner | None]) -> None:
        self.cfg = cfg
        self.planner = planner
        mode = cfg.controller.mode
        self.law = ControlLaw(cfg.updated({'controller.mode': law_mode(mode)}), schedule, StabilityGuard(cfg, schedule))
        self.excitation = ExcitationLaw(cfg)
        self.model_refusal = ''                    # why preview may not plan on the model (core.model_check)
        self.preview = self._preview(design, mode == 'preview')
        self.late_since_s: float | None = None     # sample time of the first tick a due plan was not there

    def _preview(self, design: PreviewDesign, runs: bool) -> PreviewLaw:
        """A new preview law (the planner started if it ``runs`` now)."""
        law = PreviewLaw(self.cfg, design, self.planner(runs))
        law.post_passage = self.law.post_passage
        law.model_refusal = self.model_refusal
        return law

    def switch(self, was: str, mode: str) -> None:
        """``mode`` runs from now, ``was`` before: excite starts its signal, preview a new law, the others the
        paper's law."""
        if mode == 'excite' and was != 'excite':
            self.excitation = ExcitationLaw(self.cfg)
        if mode == 'preview' and was != 'preview':
            self.preview = self._preview(self.preview.design, True)
        else:
            self.law.set_mode(law_mode(mode))

    def set_post_passage(self, law: str) -> None:
        """The law after a passage (``controller.post_passage``) for the paper's law and preview."""
        self.law.post_passage = self.preview.post_passage = law

    def refuse_preview(self, refusal: str) -> None:
        """Why the model may not be used for a preview plan from now ('' : it may)."""
        self.model_refusal = self.preview.model_refusal = refusal

    def state_law(self, mode: str) -> ControlLaw | ExcitationLaw:
        """The law that answers a modal state in ``mode`` (not preview: it answers the samples)."""
        return self.excitation if mode == 'excite' else self.law

    def stale(self, mode: str, age_s: float) -> Command:
        """The command in ``mode`` while no state or sample came for ``age_s`` seconds."""
        return self.preview.stale(age_s) if mode == 'preview' else self.law.stale(age_s)

    def prepare_preview(self, decided_s: float, last_sample_s: float | None,
                        announced: Sequence[tuple[float, Passage]]) -> None:
        """Ask the preview law for the plan of passages decided at ``decided_s`` now, for the first tick after
        it on the grid of the last sample (the worker designs it while the ticks go on)."""
        if last_sample_s is None:
            return
        period = self.cfg.controller.period_s
        ticks = max(1, math.ceil((decided_s + period - last_sample_s) / period - 1e-6))
        self.preview.prepare(last_sample_s + ticks * period, announced)

    def late_plan(self, t_s: float, reason: str) -> Note | None:
        """What to say of the preview command at t_s with ``reason``: a plan not designed by its first tick,
        and when it came."""
        pending = reason.startswith(PLAN_PENDING)
        if pending and self.late_since_s is None:
            self.late_since_s = t_s
            return 'warning', f'{reason}: not designed by its first tick; the law it had runs on'
        if not pending and self.late_since_s is not None:
            ticks = round((t_s - self.late_since_s) / self.cfg.controller.period_s)
            self.late_since_s = None
            return 'info', f'preview plan taken up {ticks} ticks after its first tick'
        return None
