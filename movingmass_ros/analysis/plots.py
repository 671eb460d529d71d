"""Figures in the style of the paper. matplotlib is imported here only (Agg backend, files only)."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
import numpy as np

from movingmass_ros.core.arrays import Array, Complex, Eigenvalues

_STYLE: dict[str, tuple[str, str | None, str]] = {
    'none': ('no control', 'tab:gray', '-'), 'ti': ('time-invariant', 'tab:blue', '--'),
    'tv': ('time-varying', 'tab:red', '-'), 'preview': ('preview', 'tab:green', '-')}
_ON_TOP = {'ti': 3}   # TI and TV nearly coincide on this model: TI's dashes are drawn over TV's line


def _save(fig: plt.Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_gains(t: Mapping[str, Array], gains: Mapping[str, Array], state_names: Sequence[str], path: str | Path,
               title: str = '', body: float = 0.95) -> Path:
    """k(t) of each fed-back state (paper Fig. 8): one panel per state, one line per label (e.g. mass).

    The y range covers the first ``body`` of each passage; the rise just before t_f (up to two
    orders of magnitude with F = Q) would flatten everything else, so it is clipped and its extreme
    written on the panel.

    Args:
        t: label -> times (s).
        gains: label -> gains (len(t), len(state_names)).
        state_names: names of the gain columns (e.g. q1, q2, q1dot).
    """
    units = {'q': 'V/m', 'd': 'V s/m', 'z': 'V'}
    fig, axes = plt.subplots(len(state_names), 1, figsize=(8, 2.4 * len(state_names)), sharex=True, squeeze=False)
    for j, name in enumerate(state_names):
        ax = axes[j, 0]
        lo, hi, extreme = np.inf, -np.inf, 0.0
        for label in t:
            tt, k = t[label], gains[label][:, j]
            ax.plot(tt, k, label=label)
            inside = tt <= tt[0] + body * (tt[-1] - tt[0])
            lo, hi = min(lo, k[inside].min()), max(hi, k[inside].max())
            extreme = max(extreme, float(np.abs(k).max()), key=abs)
        pad = 0.1 * (hi - lo) if hi > lo else 1.0
        ax.set_ylim(lo - pad, hi + pad)
        unit = units['z'] if name == 'z' else units['d'] if name.endswith('dot') else units['q']
        ax.set_ylabel(f'k for {name} ({unit})')
        if abs(extreme) > hi + pad or -abs(extreme) < lo - pad:
            ax.text(0.99, 0.95, f'terminal rise clipped: |k| up to {abs(extreme):.3g}', transform=ax.transAxes,
                    ha='right', va='top', fontsize=8, color='0.3')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc='best', fontsize=8)
    axes[-1, 0].set_xlabel('time since the load entered the beam (s)')
    if title:
        axes[0, 0].set_title(title)
    return _save(fig, path)


def plot_poles(poles: Eigenvalues, path: str | Path, reference: Eigenvalues | None = None, title: str = '',
               max_abs_real: float = 5000.0, t: Array | None = None,
               sampled: tuple[Array, Array, float] | None = None) -> Path:
    """Frozen-time poles of the continuous closed loop along a passage in the complex plane (paper Fig. 9-10),
    and, with ``sampled``, beside them what decides for a loop that runs sampled: the spectral radius of
    its map per tick and the mean growth of the state per tick over the passage (>= 1: it amplifies).

    Args:
        poles: (K, N) poles, 1/s; poles with |Re| > max_abs_real (the actuator pole) are left out.
        reference: time-invariant poles to mark with crosses.
        t: (K,) time since the load entered, s, for the colours (default: the sample number).
        sampled: (tick times since entry in s, spectral radius per tick, growth per tick).
    """
    fig, axes = plt.subplots(1, 2 if sampled is not None else 1, figsize=(13 if sampled is not None else 7, 5.5),
                             squeeze=False, gridspec_kw={'width_ratios': [1.3, 1]} if sampled is not None else None)
    ax = axes[0, 0]
    keep = np.abs(poles.real) <= max_abs_real
    when = np.arange(poles.shape[0]) if t is None else np.asarray(t)
    sc = ax.scatter(poles.real[keep], poles.imag[keep], c=np.broadcast_to(when[:, None], poles.shape)[keep],
                    cmap='viridis', s=6)
    if reference is not None:
        r = reference[np.abs(reference.real) <= max_abs_real]
        ax.plot(r.real, r.imag, 'kx', markersize=8, label='time-invariant loop')
        ax.legend(loc='upper left', fontsize=8)
    ax.axvline(0.0, color='k', lw=0.8)
    unstable = poles[keep & (poles.real > 0)]
    if unstable.size:
        ax.plot(unstable.real, unstable.imag, 'k*', markersize=5, label='unstable')
    ax.set_xlabel('real part (1/s)')
    ax.set_ylabel('imaginary part (rad/s)')
    cbar = fig.colorbar(sc, ax=ax)
    cbar.set_label('sample along the passage (entry -> exit)' if t is None else 'time since the load entered (s)')
    ax.grid(alpha=0.3)
    ax.set_title('continuous loop, frozen in time (not the sampled loop)', fontsize=9)
    if sampled is not None:
        t_rho, rho, growth = sampled
        ax2 = axes[0, 1]
        ax2.plot(t_rho, rho, '.-', ms=3, lw=0.8, label='spectral radius of the tick map')
        ax2.axhline(1.0, color='k', lw=0.8, ls='--', label='1: amplifies')
        ax2.axhline(growth, color='tab:red', lw=1.0, label=f'growth per tick over the passage: {growth:.3f}')
        ax2.set_xlabel('tick time since entry (s)')
        ax2.set_ylabel('spectral radius per tick')
        ax2.legend(loc='best', fontsize=8)
        ax2.grid(alpha=0.3)
        ax2.set_title('the sampled loop (what decides): ' + ('stable' if growth < 1.0 else 'UNSTABLE'), fontsize=9)
    fig.suptitle(textwrap.fill(title or 'closed-loop poles along the passage', 90), fontsize=10)
    return _save(fig, path)


def plot_stability_map(masses: Array, speeds: Array, max_real: Array, growth: Array, path: str | Path,
                       title: str = '') -> Path:
    """Where the loop goes unstable over mass x speed, one cell per designed point with its value:
    the continuous loop's largest pole real part (left) and the sampled loop's growth per tick (right).
    Red cells are unstable (> 0 and >= 1 respectively)."""
    panels = [('continuous loop: max Re of the poles (1/s)', max_real, 0.0, '{:.0f}', max_real > 0.0)]
    if np.isfinite(growth).any():
        panels.append(('sampled loop: mean growth of the state per tick', growth, 1.0, '{:.3f}', growth >= 1.0))
    fig, axes = plt.subplots(1, len(panels), figsize=(1.2 * speeds.size * len(panels) + 3, 0.55 * masses.size + 2.2),
                             squeeze=False)
    for ax, (label, data, limit, fmt, unstable) in zip(axes[0], panels, strict=True):
        # Colour by side of the limit first, then by the margin on a log scale (the values span decades).
        margin = np.where(np.isfinite(data), data - limit, np.nan)
        big = float(np.nanmax(np.abs(margin))) or 1.0
        small = big / 1000.0
        shade = np.log1p(np.abs(margin) / small) / np.log1p(big / small)
        colour = np.where(unstable, 1.0, -1.0) * (0.3 + 0.7 * shade)
        ax.imshow(colour, cmap='RdYlGn_r', vmin=-1, vmax=1, origin='lower', aspect='auto')
        for i in range(masses.size):
            for j in range(speeds.size):
                text = fmt.format(data[i, j]) if np.isfinite(data[i, j]) else '-'
                ax.text(j, i, text, ha='center', va='center', fontsize=8,
                        fontweight='bold' if unstable[i, j] else 'normal')
        ax.set_xticks(range(speeds.size), [f'{v:g}' for v in speeds])
        ax.set_yticks(range(masses.size), [f'{m:g}' for m in masses])
        ax.set_xlabel('speed v (m/s)')
        ax.set_ylabel('mass m (kg)')
        ax.set_title(f'{label}\nred: unstable ({">" if limit == 0 else ">="} {limit:g}), green: stable', fontsize=10)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_sampled_rho(t: Array, rho: Array, path: str | Path, title: str = '') -> Path:
    """Spectral radius of the sampled loop's map per tick along the passage."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t, rho, '.-')
    ax.axhline(1.0, color='k', lw=0.8, ls='--', label='stability limit')
    ax.set_xlabel('tick time since entry (s)')
    ax.set_ylabel('spectral radius of the tick map')
    ax.legend(loc='best', fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(title or 'sampled loop along the passage')
    return _save(fig, path)


def plot_frf(f_hz: Array, measured: Array, fitted: Complex, positions_m: Sequence[float], path: str | Path,
             title: str = '') -> Path:
    """Frequency response of the empty beam with the shaker, sensor deflection per volt (m/V, drawn in um/V):
    magnitude (log) and phase per sensor, the measurement at the excitation's lines as dots, the fitted
    model as a line of the same colour."""
    fig, (mag, phase) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, x in enumerate(positions_m):
        color = f'C{i}'
        mag.semilogy(f_hz, np.abs(measured[:, i]) * 1e6, '.', color=color, ms=3, label=f'{x:g} m measured')
        mag.semilogy(f_hz, np.abs(fitted[:, i]) * 1e6, '-', color=color, lw=1.0, label=f'{x:g} m fitted')
        phase.plot(f_hz, np.degrees(np.angle(measured[:, i])), '.', color=color, ms=3)
        phase.plot(f_hz, np.degrees(np.angle(fitted[:, i])), '-', color=color, lw=1.0)
    mag.set_ylabel('|H| (um/V)')
    phase.set_ylabel('phase (deg)')
    phase.set_xlabel('frequency (Hz)')
    phase.set_xscale('log')                # shared: a Bode plot
    for ax in (mag, phase):
        ax.grid(alpha=0.3, which='both')
    _legend_above(fig, mag, title or 'frequency response: measured and fitted', 3)
    return _save(fig, path)


def plot_fit_residual(f_hz: Array, residual: Array, noise: Array, positions_m: Sequence[float], path: str | Path,
                      title: str = '') -> Path:
    """The fit's residual at each line per sensor, |W_measured - W_fitted| (m s, drawn in um s), beside the
    standard error of the measurement's period average (dashed): a residual at the noise is a fit the
    data cannot improve."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for i, x in enumerate(positions_m):
        ax.semilogy(f_hz, np.abs(residual[:, i]) * 1e6, '.', color=f'C{i}', ms=3, label=f'{x:g} m residual')
        ax.semilogy(f_hz, noise[:, i] * 1e6, '--', color=f'C{i}', lw=0.8, label=f'{x:g} m standard error')
    ax.set_xscale('log')
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('|residual| (um s)')
    ax.grid(alpha=0.3, which='both')
    _legend_above(fig, ax, title or 'residual of the fit at each line', 3)
    return _save(fig, path)


def plot_runs(runs: Mapping[str, tuple[Array, Array]], path: str | Path, ylabel: str, title: str = '',
              scale: float = 1e3, xlabel: str = 'time (s)', spans: Sequence[tuple[float, float, str]] = ()) -> Path:
    """Several runs' sampled signals over time on one axis, each held over its sample period (steps;
    paper Fig. 12 style).

    Args:
        runs: label ('none', 'ti', 'tv' or free text) -> (t in s, values).
        scale: factor applied to the values (1e3: m -> mm).
        spans: (start, end, label) intervals to shade, in s (e.g. a fault, the load on the beam).
    """
    fig, ax = plt.subplots(figsize=(8, 4))
    for (start, end, label), color in zip(spans, ('tab:red', '0.6', 'tab:blue'), strict=False):
        ax.axvspan(start, end, color=color, alpha=0.15, lw=0, label=label)
    for label, (t, y) in runs.items():
        name, line_color, ls = _STYLE.get(label, (label, None, '-'))
        ax.step(t, np.asarray(y) * scale, ls, where='post', color=line_color, label=name, lw=1.2)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_sensors(runs: Mapping[str, tuple[Array, Array]], positions_m: Sequence[float], path: str | Path,
                 title: str = '', on_beam: tuple[float, float] | None = None,
                 bands: Mapping[str, tuple[Array, Array]] | None = None) -> Path:
    """Deflection at each sensor over time, one panel per sensor, one line per run (paper Fig. 11, 13).

    Args:
        runs: label ('none', 'ti', 'tv' or free text) -> (t in s, deflections (len(t), len(positions_m)) in m).
        on_beam: (entry, exit) times of the load, shaded.
        bands: label -> (lower, upper) deflections on that run's times (repeated runs' range), shaded.
    """
    fig, axes = plt.subplots(len(positions_m), 1, figsize=(8, 2.3 * len(positions_m) + 0.6), sharex=True,
                             squeeze=False)
    for j, x in enumerate(positions_m):
        ax = axes[j, 0]
        for label, (t, w) in runs.items():
            name, color, ls = _STYLE.get(label, (label, None, '-'))
            line, = ax.plot(t, np.asarray(w)[:, j] * 1e3, ls, color=color, label=name, lw=1.3,
                            zorder=_ON_TOP.get(label, 2))
            if bands and label in bands:
                lo, hi = bands[label]
                ax.fill_between(t, np.asarray(lo)[:, j] * 1e3, np.asarray(hi)[:, j] * 1e3, color=line.get_color(),
                                alpha=0.25, lw=0)
        if on_beam is not None:
            ax.axvspan(*on_beam, color='0.92', zorder=0)
        ax.set_ylabel(f'w at {x:g} m (mm)')
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel('time since the load entered the beam (s)' + ('; grey: load on the beam' if on_beam else ''))
    _legend_above(fig, axes[0, 0], title, len(runs))
    return _save(fig, path)


def _legend_above(fig: plt.Figure, ax: plt.Axes, title: str, columns: int) -> None:
    """The legend in a row above the top panel (never over a curve), the title above it."""
    ax.legend(loc='lower center', bbox_to_anchor=(0.5, 1.0), ncol=max(1, columns), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)


def plot_voltages(runs: Mapping[str, tuple[Array, Array]], path: str | Path, limit_v: float, title: str = '',
                  vlines: Sequence[float] = ()) -> Path:
    """The shaker voltage of each controller in a panel of its own (each on its own scale: preview's volts
    would flatten TI's and TV's tens of millivolts), held over each sample period (paper Fig. 12 style).
    Every panel shows the voltage limit: as lines where the voltage comes within a quarter of it, else
    named in the panel (the lines would squash the curve).

    Args:
        runs: label ('ti', 'tv', 'preview' or free text) -> (t in s, volts).
        limit_v: the shaker's voltage limit, V.
        vlines: times to mark (load entry and exit).
    """
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.2 * len(runs) + 0.9), sharex=True, squeeze=False)
    for ax, (label, (t, u)) in zip(axes[:, 0], runs.items(), strict=True):
        name, color, ls = _STYLE.get(label, (label, None, '-'))
        u = np.asarray(u, dtype=float)
        ax.step(t, u, ls, where='post', color=color, label=name, lw=1.2)
        peak = float(np.nanmax(np.abs(u))) if np.isfinite(u).any() else 0.0
        if peak >= 0.25 * limit_v:
            for y in (-limit_v, limit_v):
                ax.axhline(y, color='0.4', lw=0.8, ls='--')
            ax.set_ylim(-1.12 * limit_v, 1.12 * limit_v)
            note = f'dashed: limit \u00b1{limit_v:g} V'
        else:
            span = max(peak, 1e-6) * 1.3
            ax.set_ylim(-span, span)
            note = f'limit \u00b1{limit_v:g} V (off this scale)'
        ax.set_title(f'{name}: peak {peak:.3g} V; {note}', loc='right', fontsize=8, color='0.25')
        for x in vlines:
            ax.axvline(x, color='k', lw=0.6, ls=':')
        ax.set_ylabel(f'{name}: u (V)')
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel('time since the load entered the beam (s)' + ('; dotted: entry and exit' if vlines else ''))
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_stretch(curves: Mapping[float, tuple[Array, Array, Array, Array]], path: str | Path, title: str = '',
                 body: float = 0.95) -> Path:
    """Paper Fig. 16(b): per speed, the gain applied (markers: the controller's ticks) and the gain
    designed for that speed (line), over the load's position on the beam.

    Args:
        curves: speed (m/s) -> (positions of the ticks (m), gains applied, positions of the design (m), design gains).
    """
    fig, ax = plt.subplots(figsize=(9, 5))
    colours = plt.cm.viridis(np.linspace(0.0, 0.9, len(curves)))
    lo, hi = np.inf, -np.inf
    for colour, (v, (x, applied, x_ref, ref)) in zip(colours, curves.items(), strict=True):
        ax.plot(x_ref, ref, '-', color=colour, lw=1.2, label=f'{v:g} m/s')
        ax.plot(x, applied, 'o', color=colour, ms=3)
        limit = body * x_ref[-1]
        lo = min(lo, ref[x_ref <= limit].min(), applied[x <= limit].min(initial=np.inf))
        hi = max(hi, ref[x_ref <= limit].max(), applied[x <= limit].max(initial=-np.inf))
    pad = 0.1 * (hi - lo) if hi > lo else 1.0
    ax.set_ylim(lo - pad, hi + pad)
    ax.plot([], [], 'k-', label='designed for the speed')
    ax.plot([], [], 'ko', ms=3, label='applied by the controller (stretched)')
    ax.set_xlabel('load position on the beam (m)')
    ax.set_ylabel('k1 (V/m)')
    ax.text(0.99, 0.02, f'terminal rise in the last {100 * (1 - body):.0f} % clipped', transform=ax.transAxes,
            ha='right', va='bottom', fontsize=8, color='0.3')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8, ncol=2)
    ax.set_title(title or 'time-stretched gain', fontsize=9)
    return _save(fig, path)


def plot_simulation(result: Any, path: str | Path) -> Path:
    """Deflection at every sensor and the voltage of one simulated run."""
    r = result  # a core.simulate.SimResult (not imported: keeps this module free of the core)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for j, x in enumerate(r.cfg.sensors.positions_m):
        ax1.plot(r.t_fine, r.w_fine[:, j] * 1e3, label=f'x = {x:g} m')
    ax1.set_ylabel('deflection w (mm)')
    ax1.legend(loc='best', fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.step(r.t, r.u, where='post', color='tab:red')
    ax2.set_ylabel('shaker voltage u (V)')
    ax2.set_xlabel('time (s)')
    ax2.grid(alpha=0.3)
    L = r.cfg.beam.length_m
    for ld in r.scenario.loads:
        for ax in (ax1, ax2):
            ax.axvspan(ld.entry_s, ld.exit_s(L), color='0.9', zorder=0)
    ax1.set_title(f'{r.control}: ' + ', '.join(f'{ld.mass_kg:g} kg at {ld.speed_m_s:g} m/s' for ld in r.scenario.loads)
                  + ' (grey: load on the beam)')
    return _save(fig, path)


def plot_sweep(rows: Sequence[Mapping[str, Any]], directory: str | Path) -> dict[str, Path]:
    """A sweep's figures: peak reduction against peak voltage per controller (every passage a dot), and
    with belief errors the robustness corners (the worst peak over the beam of each mass and speed
    error, over loads, settings and seeds)."""
    directory = Path(directory)
    controls = list(dict.fromkeys(str(r['control']) for r in rows))
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for control in controls:
        mine = [r for r in rows if r['control'] == control]
        name, color, _ls = _STYLE.get(control, (control, None, '-'))
        ax.scatter([float(r['peak_voltage_v']) for r in mine], [float(r['peak_beam_pct']) for r in mine],
                   s=18, color=color, label=f'{name} ({len(mine)})', alpha=0.8)
    ax.set_xlabel('peak voltage (V)')
    ax.set_ylabel('peak deflection over the beam (% of no control)')
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title('every passage of the sweep')
    out = {'reduction_vs_voltage': _save(fig, directory / 'reduction_vs_voltage.png')}
    controlled = [c for c in controls if c != 'none']
    mass_errors = sorted({float(r['belief_mass_error']) for r in rows if r['control'] != 'none'})
    speed_errors = sorted({float(r['belief_speed_error']) for r in rows if r['control'] != 'none'})
    if controlled and (len(mass_errors) > 1 or len(speed_errors) > 1):
        fig, axes = plt.subplots(1, len(controlled), figsize=(4.2 * len(controlled), 3.6), squeeze=False)
        for ax, control in zip(axes[0], controlled, strict=True):
            worst = np.full((len(speed_errors), len(mass_errors)), np.nan)
            for r in rows:
                if r['control'] == control:
                    i, j = speed_errors.index(float(r['belief_speed_error'])), mass_errors.index(
                        float(r['belief_mass_error']))
                    worst[i, j] = np.nanmax([worst[i, j], float(r['peak_beam_pct'])])
            # One scale for every panel and sweep: 0 (the beam held still) to 100 % (no better than no control),
            # extended only if a corner is worse; a 0.2-point spread then looks like one.
            top = max(100.0, float(np.nanmax(worst)) if np.isfinite(worst).any() else 100.0)
            image = ax.imshow(worst, origin='lower', cmap='viridis_r', aspect='auto', vmin=0.0, vmax=top)
            for (i, j), value in np.ndenumerate(worst):
                r, g, b, _ = image.cmap(image.norm(value))
                ink = 'k' if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else 'w'    # legible on light and dark cells
                ax.text(j, i, f'{value:.1f} %', ha='center', va='center', color=ink, fontsize=9)
            ax.set_xticks(range(len(mass_errors)), [f'{e * 100:+g} %' for e in mass_errors])
            ax.set_yticks(range(len(speed_errors)), [f'{e * 100:+g} %' for e in speed_errors])
            ax.set_xlabel('belief: mass error')
            ax.set_ylabel('belief: speed error')
            ax.set_title(f'{_STYLE.get(control, (control,))[0]}: worst peak')
            fig.colorbar(image, ax=ax, label='% of no control')
        out['robustness'] = _save(fig, directory / 'robustness.png')
    return out
