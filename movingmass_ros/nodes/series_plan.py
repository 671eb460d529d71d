"""The SeriesPlan message <-> :class:`movingmass_ros.series.SeriesPlan` (the plan's topic and its checks)."""

from __future__ import annotations

import math

from movingmass_interfaces.msg import SeriesPlan as SeriesPlanMsg

from movingmass_ros.auth import Authenticator
from movingmass_ros.nodes.common import SERIES
from movingmass_ros.params import CONTROLS
from movingmass_ros.series import SeriesPlan, Step

SOURCES = ('series', 'sim_run_observer')
"""Who publishes plans: `movingmass series` on the rig, sim-run's observer in simulation."""


def plan_to_msg(plan: SeriesPlan) -> SeriesPlanMsg:
    """The message of a plan (unsigned, unstamped)."""
    s = plan.steps
    return SeriesPlanMsg(series_id=plan.series_id, mass_kg=[x.mass_kg for x in s], speed_m_s=[x.speed_m_s for x in s],
                         control=[x.control for x in s], repeat=[x.repeat for x in s], note=[x.note for x in s])


def plan_of_msg(msg: SeriesPlanMsg, auth: Authenticator) -> tuple[SeriesPlan | None, str]:
    """(plan, '') from an authentic, well-formed message, or (None, why it is refused)."""
    problem = auth.problem(SERIES, msg)
    if problem:
        return None, problem
    n = len(msg.control)
    if not n or not all(len(a) == n for a in (msg.mass_kg, msg.speed_m_s, msg.repeat, msg.note)):
        return None, (f'series plan {msg.series_id!r}: {len(msg.mass_kg)} masses, {len(msg.speed_m_s)} speeds, '
                      f'{n} controls, {len(msg.repeat)} repeats, {len(msg.note)} notes (expected as many, >= 1)')
    bad = next((c for c in msg.control if c not in CONTROLS), None)
    if bad is not None:
        return None, f'series plan {msg.series_id!r}: control {bad!r} (expected one of {", ".join(CONTROLS)})'
    if not all(math.isfinite(v) and v > 0 for v in (*msg.mass_kg, *msg.speed_m_s)):
        return None, f'series plan {msg.series_id!r}: a mass or speed that is not a positive finite number'
    steps = tuple(Step(m, v, c, int(r), note) for m, v, c, r, note in
                  zip(msg.mass_kg, msg.speed_m_s, msg.control, msg.repeat, msg.note, strict=True))
    return SeriesPlan(msg.series_id, steps), ''
