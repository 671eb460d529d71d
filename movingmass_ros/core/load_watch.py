"""What the controller learns from each passage while it runs: the load's mass and the model's fitness.

Every tick's sample and the voltage commanded for it go to the mass identifier (``core.mass_id``) and to
the model check (``core.model_check``). :meth:`LoadWatch.observe` returns what came of the tick: an
identified mass to publish, a new verdict on preview (refused while the model does not fit the last
no-control passage), and what a person should read, at its level. Under ``controller.mass_source:
identified`` an identified mass replaces the prior in the supervisor's passages from the next tick; under
``announced`` it is only compared with the announced one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from movingmass_ros.core.arrays import Array, Flags
from movingmass_ros.core.mass_id import MassEstimate, MassIdentifier, MassRefusal, disagreement
from movingmass_ros.core.model_check import ModelCheck
from movingmass_ros.core.notes import Note
from movingmass_ros.core.preview import PreviewDesign
from movingmass_ros.core.supervisor import Supervisor


@dataclass
class Learned:
    """What one tick taught: the mass to publish, preview's refusal if the model check decided (None: no
    verdict this tick; '' accepted), and notes (level, text) to log."""

    estimate: MassEstimate | None = None
    model_refusal: str | None = None
    notes: list[Note] = field(default_factory=list)


class LoadWatch:
    """The identifier and the model check of one controller, fed every tick.

    Args:
        design: the controller model's preview design (its tick maps serve both).
        prior_kg: the identifier's prior mass (``controller.mass_id_prior_kg``).
        fraction: the part of a passage the identifier fits on (``controller.mass_id_fraction``).
        settle_s: how long a load's response lasts after its exit (``controller.preview_settle_s``).
        model_nrmse: the worst fit preview accepts (``controller.preview_model_nrmse``).
        disagreement: the relative difference of identified and announced mass that is reported.
    """

    def __init__(self, design: PreviewDesign, prior_kg: float, fraction: float, settle_s: float,
                 model_nrmse: float, disagreement: float) -> None:
        self.identifier = MassIdentifier(design, prior_kg, fraction, settle_s)
        self.model_check = ModelCheck(design, model_nrmse)
        self.disagreement = disagreement
        self.u_prev = 0.0                          # the voltage of the tick before the last one observed

    def observe(self, sup: Supervisor, t_s: float, w: Array, valid: Flags, voltage_v: float) -> Learned:
        """The tick at t_s: its sample (m, validity per sensor) and the voltage commanded for it (V)."""
        learned = Learned()
        announced = sup.announced()
        if (verdict := self.model_check.observe(announced, t_s, w, valid, voltage_v)) is not None:
            learned.model_refusal = verdict.refusal
            fit = ', '.join(f'{f:.3f}' for f in verdict.nrmse)
            learned.notes.append(('error', f'{verdict.refusal} (NRMSE per sensor {fit})') if verdict.refusal else
                                 ('info', f'model check: no-control passage {verdict.passage_id} fitted, NRMSE per '
                                          f'sensor {fit}'))
        est = self.identifier.observe(announced, t_s, w, valid, self.u_prev, voltage_v)
        self.u_prev = voltage_v
        if isinstance(est, MassRefusal):
            learned.notes.append(('warning', est.reason))
            sup.keep_announced_mass(est.passage_id)
        elif est is not None:
            learned.estimate = est
            self._use(sup, est, learned)
        return learned

    def _use(self, sup: Supervisor, est: MassEstimate, learned: Learned) -> None:
        """Take up an identified mass, or compare it with the announced one, as ``sup.mass_source`` says."""
        as_announced = sup.announced_as.get(est.passage_id)
        if as_announced is None:
            return
        if sup.mass_source == 'identified':
            if sup.take_mass(est.passage_id, est.mass_kg):
                learned.notes.append(('info', f'passage {est.passage_id}: mass identified {est.mass_kg:.3f} kg '
                                              f'{est.after_entry_s:.3f} s after entry: the controller takes it from '
                                              'the next tick'))
        elif why := disagreement(est, as_announced, self.disagreement):
            learned.notes.append(('warning', why))
