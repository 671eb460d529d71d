"""The paper's Tables 1 and 2 (relative maximum deflection) and their Markdown form, for the offline
table (`movingmass table`) and for reports of recorded runs (`movingmass report`)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

# Relative maximum deflection at x_s2 = 0.25 m in percent (paper Tables 1 and 2): (time-invariant, time-varying)
PAPER: dict[float, dict[float, tuple[float, float]]] = {
    0.3: {0.261: (96.9, 88.0), 0.371: (97.7, 85.7), 0.509: (96.6, 83.2)},
    0.55: {0.261: (99.2, 87.2), 0.371: (97.1, 83.0), 0.509: (92.0, 82.1)},
}


def paper_percent(speed_m_s: float, mass_kg: float) -> dict[str, float] | None:
    """The paper's relative peaks for this load (matched to 1 mm/s and 1 g), None when it gives none."""
    for v, row in PAPER.items():
        for m, (ti, tv) in row.items():
            if abs(v - speed_m_s) < 1e-3 and abs(m - mass_kg) < 1e-3:
                return {'none': 100.0, 'ti': ti, 'tv': tv}
    return None


def _pct(value: float | None) -> str:
    return '-' if value is None or not math.isfinite(value) else f'{value:.1f}'


def format_table(rows: Sequence[Mapping[str, Any]], position: float, source: str = 'model',
                 gain_mass_kg: float | None = None) -> str:
    """Rows (speed_m_s, mass_kg, peak_m and relative_percent by controller, paper_percent or None) as a
    Markdown table, one line per load, ``source`` (model, bags) beside the paper. A controller missing
    from a row shows as '-'. ``gain_mass_kg``: a column ``tv_fixed`` (the time-varying law with that
    mass's gain for every load)."""
    fixed = gain_mass_kg is not None
    lines = [f'Relative maximum deflection at x = {position:g} m in percent of no control '
             f'({source} / paper)',
             '',
             f'| v (m/s) | m (kg) | no control: peak (mm) | TI {source} | TI paper | TV {source} | TV paper | '
             + (f'TV, gain of {gain_mass_kg:g} kg {source} | ' if fixed else '') + f'preview {source} |',
             '|---:|---:|---:|---:|---:|---:|---:|---:|' + ('---:|' if fixed else '')]
    for r in rows:
        rel, paper = r['relative_percent'], r['paper_percent'] or {}
        none = r['peak_m'].get('none')
        lines.append(f"| {r['speed_m_s']:g} | {r['mass_kg']:g} | "
                     f"{'-' if none is None else f'{none * 1e3:.3f}'} | "
                     f"{_pct(rel.get('ti'))} | {_pct(paper.get('ti'))} | {_pct(rel.get('tv'))} | "
                     f"{_pct(paper.get('tv'))} | " + (f"{_pct(rel.get('tv_fixed'))} | " if fixed else '')
                     + f"{_pct(rel.get('preview'))} |")
    return '\n'.join(lines)
