"""Run a series of passages in one start of the simulated graph, then the report on its bags.

The plan's loads roll one after the other (:meth:`SeriesPlan.scenario`); the observer publishes the
plan, the controller runs each passage's control, the recorder writes each passage's bag with its
step (movingmass_ros.series). ``make demo`` and `movingmass series --sim` run through here.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from movingmass_ros import params
from movingmass_ros.analysis.report import Report, build_report
from movingmass_ros.errors import BagError
from movingmass_ros.io.bag import run_metadata
from movingmass_ros.params import RigConfig
from movingmass_ros.progress import Progress
from movingmass_ros.run.graph import run_graph
from movingmass_ros.run.launcher import RunError
from movingmass_ros.series import SeriesPlan, step_of_metadata

PRE_TRIGGER_S = 1.2
"""recorder.pre_trigger_s of a series: a passage bag starts with the estimator's 10th-order 10 Hz derivative
filter mid-run, which replay starts from rest; its slowest pole (9.8 1/s) must forget that difference to
below replay's 1e-9 V by the announcement. With the default 0.5 s (0.83 s to the announcement at 0.3 m/s)
the time-varying law differed by 2e-8 V with 1 um noise; 1.2 s leaves ~1e-11 V."""


def series_bags(bags: list[str], plan: SeriesPlan) -> list[Path]:
    """The bags of ``plan``'s passages in step order.

    Raises:
        RunError: a step has no bag, or a bag of another series is among them.
    """
    by_index: dict[int, Path] = {}
    for bag in map(Path, bags):
        step = step_of_metadata(run_metadata(bag))
        if step is None or step[0] != plan.series_id:
            raise RunError(f'{bag}: not a passage of series {plan.series_id}')
        by_index[step[1]] = bag
    missing = [i + 1 for i in range(len(plan.steps)) if i not in by_index]
    if missing:
        raise RunError(f'series {plan.series_id}: no bag of step(s) {", ".join(map(str, missing))} of '
                       f'{len(plan.steps)} (bags: {len(bags)})')
    return [by_index[i] for i in range(len(plan.steps))]


def run_sim_series(cfg: RigConfig, plan: SeriesPlan, runs_root: Path, *, lockstep: bool = True,
                   schedule_cache: str = '', maps_cache: str = '', report_dir: Path | None = None,
                   progress: Progress | None = None,
                   report_progress: Progress | None = None, truth: Mapping[str, Any] | None = None,
                   live: Mapping[str, Mapping[str, Any]] | None = None) -> tuple[dict[str, Any], Report]:
    """Every passage of ``plan`` in one start of the simulated graph, each its own bag under
    ``runs_root``/<series id>/, and the report (in ``report_dir``, default its report/): the keys of
    `movingmass series --json`, and the report. ``truth``: the simulated rig apart from the model
    (``movingmass_ros.truth``; default ``simulation.truth_file``). ``schedule_cache``, ``maps_cache``: the
    directories of the controller's gain schedules and of the plant's truth maps (empty: none). ``live``: the
    live view's settings (``{'live_view': {'port': 8765}}``; it runs when given).

    Raises:
        RunError: the graph failed, or a passage has no bag.
        BagError: a bag cannot be read back.
    """
    started = time.monotonic()
    root = Path(runs_root) / plan.series_id
    recorder = params.node_settings('recorder', {'pre_trigger_s': PRE_TRIGGER_S})
    scenario = plan.scenario(cfg, recorder['pre_trigger_s'], recorder['settle_s'])
    settings: dict[str, dict[str, Any]] = {'recorder': {'pre_trigger_s': PRE_TRIGGER_S}}
    if schedule_cache:
        settings['controller'] = {'schedule_cache': schedule_cache}
    if maps_cache:
        settings['sim_plant'] = {'maps_cache': maps_cache}
    settings.update({node: dict(values) for node, values in (live or {}).items()})
    run = run_graph(cfg.updated({'controller.mode': 'none'}), scenario, lockstep=lockstep, record_root=root,
                    series=plan, settings=settings, progress=progress,
                    timeout_s=max(600.0, 5.0 * scenario.duration_s), streams=False, truth=truth, live=bool(live))
    if run['recorder_error']:
        raise RunError(f'series {plan.series_id}: {run["recorder_error"]}')
    bags = series_bags(run['bags'], plan)
    report = build_report(bags, report_dir or root / 'report', report_progress)
    return {'series_id': plan.series_id, 'graph_starts': 1, 'clock': run['clock'],
            'passages': passage_rows(plan, bags, report), 'ticks': run['ticks'], 'missed_ticks': run['missed_ticks'],
            'simulated_s': scenario.duration_s, 'graph_wall_s': run['wall_s'], 'wall_s': time.monotonic() - started,
            'runs_root': str(root), 'truth': run['truth'], **report_keys(report)}, report


def report_keys(report: Report) -> dict[str, Any]:
    """What `movingmass series --json` says of the series' report: its files and how many passages replayed."""
    return {'report': str(report.markdown), 'summary_csv': str(report.directory / 'summary.csv'),
            'reproduced': sum(r['reproduced'] for r in report.runs)}


def passage_rows(plan: SeriesPlan, bags: list[Path], report: Report) -> list[dict[str, Any]]:
    """One row per passage: the step, its bag, its peak |w| at the evaluation sensor (m) and per sensor."""
    by_bag = {r['bag']: r for r in report.runs}
    key = f'{report.position_m:g}'
    rows = []
    for step, bag in zip(plan.steps, bags, strict=True):
        run = by_bag.get(str(bag))
        if run is None:
            raise BagError(f'{bag}: not in the report (no load of known mass and speed)')
        rows.append({'mass_kg': step.mass_kg, 'speed_m_s': step.speed_m_s, 'control': step.control,
                     'repeat': step.repeat, 'bag': str(bag), 'peak_deflection': run['peak_deflection'][key],
                     'peak_deflection_per_sensor': run['peak_deflection'], 'peak_voltage': run['peak_voltage'],
                     'reproduced': run['reproduced']})
    return rows
