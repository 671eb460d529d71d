"""The figures a researcher reads: each drawn from known data and checked on the figure itself (its axes,
lines, scales and texts), captured just before it is written."""

import numpy as np
import pytest

from movingmass_ros.analysis import plots


@pytest.fixture
def drawn(monkeypatch):
    """The figures the plot functions save, drawn (so texts have their extents) and kept open."""
    figures = []

    def keep(fig, path):
        fig.canvas.draw()
        figures.append(fig)
        fig.tight_layout()
        fig.savefig(path, dpi=60)
        return path

    monkeypatch.setattr(plots, '_save', keep)
    yield figures
    for fig in figures:
        plots.plt.close(fig)


def _passage(n=200):
    t = np.linspace(-0.5, 2.5, n)
    shape = -np.clip(np.sin(np.pi * t / 2.0), 0.0, None)[:, None] * np.array([1.0, 1.4, 1.3])[None] * 1e-3
    return t, shape


def test_ti_is_drawn_dashed_over_tv_and_the_legend_stands_above_the_curves(drawn, tmp_path):
    t, w = _passage()
    runs = {'none': (t, w), 'ti': (t, w * 1.02), 'tv': (t, w * 1.02), 'preview': (t, w * 0.05)}
    plots.plot_sensors(runs, [0.15, 0.25, 0.35], tmp_path / 'd.png', title='deflection', on_beam=(0.0, 2.0))
    (fig,) = drawn
    top = fig.axes[0]
    lines = {line.get_label(): line for line in top.get_lines()}
    ti, tv = lines['time-invariant'], lines['time-varying']
    assert ti.get_linestyle() == '--' and tv.get_linestyle() == '-', (ti.get_linestyle(), tv.get_linestyle())
    assert ti.get_zorder() > tv.get_zorder(), 'TI must be drawn over TV, which it nearly equals'
    legend = top.get_legend()
    assert legend is not None and len(legend.get_texts()) == 4
    renderer = fig.canvas.get_renderer()
    assert legend.get_window_extent(renderer).y0 >= top.get_window_extent(renderer).y1 - 1, \
        'the legend overlaps the top panel'


def test_voltages_get_a_panel_each_on_its_own_scale_and_every_panel_names_the_limit(drawn, tmp_path):
    t, _ = _passage()
    bump = np.clip(np.sin(np.pi * t / 2.0), 0.0, None)
    runs = {'ti': (t, -0.07 * bump), 'tv': (t, -0.055 * bump), 'preview': (t, 2.5 * bump)}
    plots.plot_voltages(runs, tmp_path / 'u.png', 4.0, title='control voltage', vlines=(0.0, 2.0))
    (fig,) = drawn
    assert len(fig.axes) == 3
    for ax, peak in zip(fig.axes, (0.07, 0.055, 2.5), strict=True):
        low, high = ax.get_ylim()
        assert low == pytest.approx(-high), "a symmetric scale"
        assert high >= peak and high <= max(1.5 * peak, 1.2 * 4.0), (ax.get_ylabel(), ax.get_ylim())
        assert '\u00b14 V' in ax.get_title(loc='right') and '+-' not in ax.get_title(loc='right')
    assert fig.axes[0].get_ylim()[1] < 0.2, 'TI squashed by the limit lines'
    dashed = [line.get_ydata()[0] for line in fig.axes[2].get_lines() if line.get_linestyle() == '--']
    assert sorted(dashed) == [-4.0, 4.0], 'the limit lines where the voltage comes near it'


def test_the_poles_figure_shows_the_sampled_loop_beside_the_continuous_poles_and_its_title_fits(drawn, tmp_path):
    poles = np.array([[-10 + 100j, -10 - 100j], [-20 + 90j, -20 - 90j]])
    long = 'poles along the passage, m = 0.5 kg, v = 5.6 m/s (discrete design, design model) ' * 2
    plots.plot_poles(poles, tmp_path / 'p.png', t=np.array([0.0, 0.1]), title=long,
                     sampled=(np.array([0.0, 0.015]), np.array([0.9, 1.02]), 1.004))
    (fig,) = drawn
    assert len([ax for ax in fig.axes if ax.get_label() != '<colorbar>']) == 2
    sampled = fig.axes[1]
    assert 'sampled loop' in sampled.get_title() and 'UNSTABLE' in sampled.get_title()
    assert 'not the sampled loop' in fig.axes[0].get_title()
    assert any(np.allclose(line.get_ydata(), 1.004) for line in sampled.get_lines())
    renderer = fig.canvas.get_renderer()
    box = fig._suptitle.get_window_extent(renderer)
    assert box.x0 >= 0 and box.x1 <= fig.bbox.width, 'the title is clipped'


def test_the_robustness_scale_runs_from_0_to_100_percent_and_its_labels_read_on_every_cell(drawn, tmp_path):
    rows = [{'control': 'none', 'belief_mass_error': 0.0, 'belief_speed_error': 0.0, 'peak_beam_pct': 100.0,
             'peak_voltage_v': 0.0}]
    rows += [{'control': 'tv', 'belief_mass_error': me, 'belief_speed_error': se, 'peak_beam_pct': pct,
              'peak_voltage_v': 0.05}
             for (me, se), pct in zip([(-0.2, 0.0), (0.2, 0.0), (-0.2, 0.05), (0.2, 0.05)], (102.3, 102.5, 102.4, 5.0),
                                      strict=True)]
    plots.plot_sweep(rows, tmp_path)
    robustness = drawn[1]
    ax = robustness.axes[0]
    (image,) = ax.get_images()
    assert image.norm.vmin == 0.0 and image.norm.vmax == pytest.approx(102.5)
    colours = {text.get_text(): text.get_color() for text in ax.texts}
    assert colours['5.0 %'] != colours['102.5 %'], 'one ink on light and dark cells'
    shade = {text.get_text(): image.norm(float(text.get_text().split()[0])) for text in ax.texts}
    assert abs(shade['102.3 %'] - shade['102.5 %']) < 0.01, 'a 0.2-point spread must not span the scale'


def test_the_frequency_response_figure_shows_measured_dots_and_fitted_lines_per_sensor(drawn, tmp_path):
    f = np.linspace(2.0, 33.0, 50)
    fitted = (1e-5 / (1 - (f / 26.0) ** 2 + 0.06j * f / 26.0))[:, None] * np.array([0.7, 1.0, 0.9])[None]
    measured = fitted * (1 + 0.01 * np.cos(f))[:, None]
    plots.plot_frf(f, measured, fitted, [0.15, 0.25, 0.35], tmp_path / 'frf.png')
    plots.plot_fit_residual(f, measured - fitted, np.full(measured.shape, 1e-8), [0.15, 0.25, 0.35],
                            tmp_path / 'residual.png')
    frf, residual = drawn
    mag, phase = frf.axes
    labels = [line.get_label() for line in mag.get_lines()]
    assert labels == [f'{x} m {kind}' for x in ('0.15', '0.25', '0.35') for kind in ('measured', 'fitted')], labels
    assert mag.get_yscale() == 'log' and len(phase.get_lines()) == 6
    peak = max(mag.get_lines()[3].get_ydata())          # 0.25 m fitted, in um/V: the resonance's height
    assert peak == pytest.approx(np.max(np.abs(fitted[:, 1])) * 1e6)
    assert len(residual.axes[0].get_lines()) == 6 and residual.axes[0].get_yscale() == 'log'
