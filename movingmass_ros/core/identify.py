"""Identification of the empty beam and the shaker from a multisine excitation: what the design uses.

The excitation (``core.excitation``, controller mode ``excite``) is periodic; the lasers' raw samples
(``BeamDeflectionRaw``, e.g. 1 kHz) see the modes above the ticks' Nyquist frequency. Over whole periods
after the first (its transient and fade left out), the Fourier coefficients at the multisine's lines are

    W_s(f) = sum_j w_s(t_j) e^{-i 2 pi f t_j} dt          (the raw samples, dt apart)
    U(f)   = sum_k u_k e^{-i 2 pi f (t_k + d)} (1 - e^{-i 2 pi f T}) / (i 2 pi f)

(u_k held from t_k + d to t_{k+1} + d: the command path's hold and its delay d = ``controller.delay_s``),
and the model says W_s(f) = H_s(f; theta) U(f) with H_s(f) = C_s (i 2 pi f I - A)^-1 B of the empty beam
with the shaker (``core.beam.BeamModel``, ``modes`` modes). theta = EI, the damping ratio, the shaker's
force constant gamma, its pole alpha and its stiffness k_a are fitted by least squares on the complex
output error (scipy.optimize.least_squares, each line weighted by the noise of its estimate across the
periods), from the configured values. The standard uncertainties are the fit's covariance
(J^T J)^-1 scaled by the residual. The static gain gamma beta / alpha is what the preview needs; the
pole alpha (1.6 kHz nominal) lies far above what a 1 kHz stream sees, so its uncertainty says how little
it is known.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from movingmass_ros.core.arrays import Array, Complex
from movingmass_ros.core.beam import BeamModel
from movingmass_ros.errors import ConfigError
from movingmass_ros.params import RigConfig

FITTED = ('beam.flexural_rigidity_n_m2', 'beam.damping_ratio', 'shaker.force_constant', 'shaker.pole_rad_s',
          'shaker.stiffness_n_m')
"""The parameters identification fits (scaled by their configured values)."""


@dataclass(frozen=True)
class Spectra:
    """Fourier coefficients at the multisine's lines: f (F,) Hz, W (F, S) m s, U (F,) V s, and the standard
    error of W's period average (F, S)."""

    f: Array
    W: Array
    U: Array
    W_err: Array


def spectra(cfg: RigConfig, t_raw: Array, w_raw: Array, t_ticks: Array, u_ticks: Array, period_s: float,
            lines_hz: Array, skip_periods: int = 1) -> Spectra:
    """The coefficients of whole periods of ``period_s`` from the first tick on (``skip_periods`` left out).

    Args:
        t_raw, w_raw: raw sample times (J,) s and deflections (J, S) m (NaN: invalid, left out as 0).
        t_ticks, u_ticks: the ticks' times (K,) s and the voltages the shaker got (K,) V.
        lines_hz: the multisine's lines.

    Raises:
        ConfigError: fewer than two whole periods after the skipped ones.
    """
    T, d = cfg.controller.period_s, cfg.controller.delay_s
    start = t_ticks[0] + skip_periods * period_s
    n = int(np.floor((t_ticks[-1] + T - start) / period_s + 1e-9))
    if n < 2:
        raise ConfigError(f'identification: {n} whole multisine period(s) of {period_s:g} s after the first '
                          f'{skip_periods} (expected at least 2)')
    dt = float(np.median(np.diff(t_raw)))
    w = np.nan_to_num(w_raw)
    f = np.asarray(lines_hz, dtype=float)
    hold = (1.0 - np.exp(-2j * np.pi * f * T)) / (2j * np.pi * f)
    within = np.exp(-2j * np.pi * np.outer(f, dt * np.arange(CHUNK)))     # a chunk's phases from its first sample
    Ws, Us = [], []
    for p in range(n):
        lo, hi = start + p * period_s, start + (p + 1) * period_s
        r = (t_raw >= lo - 1e-9) & (t_raw < hi - 1e-9)
        k = (t_ticks >= lo - 1e-9) & (t_ticks < hi - 1e-9)
        Ws.append(fourier_sums(f, t_raw[r] - lo, w[r], dt, within) * dt)
        Us.append(np.exp(-2j * np.pi * np.outer(f, t_ticks[k] - lo + d)) @ u_ticks[k] * hold)
    W, U = np.mean(Ws, axis=0), np.mean(Us, axis=0)
    W_err = np.std(Ws, axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.abs(W)
    return Spectra(f, W, U, W_err)


CHUNK = 64
"""Samples summed with one phase factor (:func:`fourier_sums`): F x 64 phases computed once, then one per chunk."""
_ON_GRID_S = 1e-10
"""A sample within this of its chunk's uniform grid is taken as on it: at 500 Hz a phase of 3e-7 rad."""


def fourier_sums(f: Array, t: Array, w: Array, dt: float, within: Complex | None = None) -> Complex:
    """sum_j w_j e^{-i 2 pi f t_j} (F, S) of samples at t (J,) s, w (J, S), by chunks of up to CHUNK samples on a
    grid dt apart: e^{-i 2 pi f t_c} sum_i w_{c+i} e^{-i 2 pi f i dt} (``within``: those phases, F x CHUNK, when
    computed already). A sample off the grid of the one before (a tick's block stamped late, a lost sample)
    starts a chunk, so the sum is the direct one for any times; the raw stream's blocks of a tick are on their
    grid."""
    if t.size == 0:
        return np.zeros((f.size, w.shape[1]), dtype=complex)
    within = within if within is not None else np.exp(-2j * np.pi * np.outer(f, dt * np.arange(CHUNK)))
    breaks = np.flatnonzero(np.abs(np.diff(t) - dt) > _ON_GRID_S) + 1
    first = [np.arange(a, b, CHUNK) for a, b in zip(np.r_[0, breaks], np.r_[breaks, t.size], strict=True)]
    starts = np.concatenate(first)
    length = np.diff(np.r_[starts, t.size])
    chunk = np.repeat(np.arange(starts.size), length)
    offset = np.arange(t.size) - np.repeat(starts, length)
    padded = np.zeros((starts.size, CHUNK, w.shape[1]))
    padded[chunk, offset] = w
    inner = within @ padded                                   # (chunks, F, S)
    outer = np.exp(-2j * np.pi * np.outer(f, t[starts]))      # (F, chunks)
    result: Complex = np.einsum('fc,cfs->fs', outer, inner)
    return result


def analysis_lines(lines_hz: Array, period_s: float, raw_rate_hz: float) -> Array:
    """The multisine's lines and their images through the tick hold (f + m / T and m / T - f), below the raw
    stream's Nyquist frequency: the held signal excites those too, and they reach the higher modes."""
    rate = 1.0 / period_s
    images = [lines_hz] + [m * rate + s * lines_hz for m in range(1, int(0.5 * raw_rate_hz / rate) + 1)
                           for s in (-1.0, 1.0)]
    f = np.unique(np.round(np.concatenate(images), 9))
    return f[(f > 0) & (f < 0.5 * raw_rate_hz)]


def frequency_response(cfg: RigConfig, f_hz: Array, modes: int) -> Complex:
    """H (F, S) of the empty beam with the shaker: sensor deflection per volt at the shaker, m/V."""
    model = BeamModel(cfg.beam, cfg.shaker, modes)
    A, B = model.unloaded_A(), model.B
    C = model.output_matrix(cfg.sensors.positions_m)
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    x = np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A, np.broadcast_to(B[:, None], (s.size, B.size, 1)))
    result: Complex = x[:, :, 0] @ C.T                     # every line's (i 2 pi f I - A)^-1 B at once
    return result


def poles(cfg: RigConfig, modes: int, count: int = 3) -> tuple[Array, Array]:
    """The ``count`` lowest poles of the empty beam with the shaker at 0 V: f = |lambda| / 2 pi (Hz) and
    zeta = -Re lambda / |lambda|, ascending in f (the oscillatory ones: the actuator's real pole left out)."""
    lam = np.linalg.eigvals(BeamModel(cfg.beam, cfg.shaker, modes).unloaded_A())
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))][:count]
    return np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam)


@dataclass(frozen=True)
class Identified:
    """What identification found: the parameters (name -> value, the overlay), their standard uncertainties,
    the poles of the fitted model, the static gain gamma beta / alpha (N/V) and the fit's relative residual."""

    parameters: dict[str, float]
    uncertainty: dict[str, float]
    frequencies_hz: tuple[float, ...]
    damping_ratio: tuple[float, ...]
    static_gain_n_per_v: float
    static_gain_uncertainty: float
    pole_rad_s: float
    residual: float


def identify(cfg: RigConfig, data: Spectra, modes: int = 8) -> Identified:
    """Fit :data:`FITTED` to the spectra, starting from ``cfg``'s values."""
    flat = cfg.flat()
    base = np.array([float(flat[name]) for name in FITTED])
    scale = np.where(data.W_err > 0, data.W_err, np.max(data.W_err))
    scale = np.maximum(scale, 1e-3 * np.max(np.abs(data.W)) + 1e-300)

    def config(theta: Array) -> RigConfig:
        return cfg.updated(dict(zip(FITTED, (base * theta).tolist(), strict=True)))

    def residual(theta: Array) -> Array:
        err = (frequency_response(config(theta), data.f, modes) * data.U[:, None] - data.W) / scale
        return np.concatenate([err.real.ravel(), err.imag.ravel()])

    fit = least_squares(residual, np.ones(base.size), x_scale='jac', bounds=(0.05, 20.0), method='trf')
    dof = max(1, fit.fun.size - base.size)
    s2 = float(fit.fun @ fit.fun) / dof
    cov = np.linalg.pinv(fit.jac.T @ fit.jac) * s2
    values = base * fit.x
    sigma = base * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    found = config(fit.x)
    freq, zeta = poles(found, modes)
    sh = found.shaker
    gain = sh.force_constant * sh.input_gain / sh.pole_rad_s
    # the static gain's uncertainty from gamma's and alpha's (with their correlation)
    i, j = FITTED.index('shaker.force_constant'), FITTED.index('shaker.pole_rad_s')
    grad = np.zeros(base.size)
    grad[i], grad[j] = gain / fit.x[i], -gain / fit.x[j]
    gain_sigma = float(np.sqrt(max(0.0, grad @ cov @ grad)))
    model_w = frequency_response(found, data.f, modes) * data.U[:, None]
    rel = float(np.linalg.norm(model_w - data.W) / np.linalg.norm(data.W))
    return Identified(dict(zip(FITTED, values.tolist(), strict=True)), dict(zip(FITTED, sigma.tolist(), strict=True)),
                      tuple(freq.tolist()), tuple(zeta.tolist()), gain, gain_sigma, float(sh.pole_rad_s), rel)
