"""Integration of linear time-varying systems over sample intervals, with exponentials.

dx/dt = A(t) x + B u + b(t), u held constant over each interval (zero-order hold). Over a piece
[t, t + h] the augmented system d/dt [x; u; 1] = [[A, B, b], [0, 0, 0], [0, 0, 0]] [x; u; 1] is
propagated with the fourth-order commutator-free Magnus integrator

    exp(h (b2 A1 + b1 A2)) exp(h (b1 A1 + b2 A2)),   A1,2 = A(t + (1/2 -+ sqrt(3)/6) h),
    b1 = 1/4 + sqrt(3)/6,  b2 = 1/4 - sqrt(3)/6

(Blanes and Moan, "Fourth- and sixth-order commutator-free Magnus integrators for linear and
non-linear dynamical systems", Appl. Numer. Math. 56, 2006). The exponentials treat the shaker pole
at -10^4 1/s and the fast beam modes exactly, so the step is limited only by how fast A(t) changes.
Unlike the classical Magnus form, it has no commutator term, which grows with ||A|| h and made that
form diverge at steps above 1 ms on this stiff system (docs/model.md has the measurements).
Pieces are split at the given break times (load entry and exit), where A(t) has a kink.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from movingmass_ros.core.arrays import Array, Index

MatrixFn = Callable[[Array], Array]
"""times (T,) -> matrices (T, N, N)"""
SystemFn = Callable[[Array], tuple[Array, Array]]
"""times (T,) -> (A (T, N, N), b (T, N)) of dx/dt = A x + B u + b"""

C1, C2 = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0  # Gauss nodes of a step
B1, B2 = 0.25 + np.sqrt(3.0) / 6.0, 0.25 - np.sqrt(3.0) / 6.0  # weights of the two exponentials


def piece_exponentials(matrix_fn: MatrixFn, t0: Array, t1: Array) -> Array:
    """Transition matrices of dX/dt = A(t) X from t0[i] to t1[i] (either direction); shape (P, N, N)."""
    t0 = np.asarray(t0, dtype=float)
    h = np.asarray(t1, dtype=float) - t0
    A = matrix_fn(np.concatenate([t0 + C1 * h, t0 + C2 * h]))
    A1, A2 = A[: t0.size], A[t0.size:]
    h3 = h[:, None, None]
    first = scipy.linalg.expm(h3 * (B1 * A1 + B2 * A2))
    second = scipy.linalg.expm(h3 * (B2 * A1 + B1 * A2))
    result: Array = second @ first
    return result


def split_pieces(t0: Array, t1: Array, max_step: float, breaks: Array) -> tuple[Array, Array, Index]:
    """Cut each interval [t0[k], t1[k]] at the break times inside it and into steps <= max_step.

    Returns:
        ``(a, b, owner)``: piece starts, ends and the interval each piece belongs to, in time order.
    """
    breaks = np.asarray(breaks, dtype=float)
    starts, ends, owner = [], [], []
    for k, (lo, hi) in enumerate(zip(np.asarray(t0, float), np.asarray(t1, float), strict=True)):
        cuts = np.concatenate([[lo], breaks[(breaks > lo) & (breaks < hi)], [hi]])
        for a, b in itertools.pairwise(cuts):
            m = max(1, int(np.ceil((b - a) / max_step - 1e-9)))
            edges = np.linspace(a, b, m + 1)
            starts.append(edges[:-1])
            ends.append(edges[1:])
            owner.append(np.full(m, k))
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(owner)


@dataclass(frozen=True)
class SampledMaps:
    """x(t1[k]) = Phi[k] x(t0[k]) + Gamma[k] u + g[k] for u held over [t0[k], t1[k]].

    ``piece_t`` (P,), ``piece_owner`` (P,) and ``piece_of`` (P,) give the state at every piece end:
    x(piece_t[p]) = piece_maps[piece_of[p]] @ [x(t0[k]); u; 1] with k = piece_owner[p] (intervals with
    equal maps share their pieces' maps).
    """

    t0: Array
    t1: Array
    Phi: Array
    Gamma: Array
    g: Array
    piece_t: Array
    piece_owner: Index
    piece_maps: Array
    piece_of: Index

    def piece_states(self, x0: Array, u: Array) -> Array:
        """The state at every piece end (P, N), from each interval's start state x0 (K, N) and input u (K,); or of
        B runs at once, (B, P, N) from (B, K, N) and (B, K)."""
        aug = np.concatenate([x0, u[..., None], np.ones((*u.shape, 1))], axis=-1)
        out = np.empty((*x0.shape[:-2], self.piece_of.size, x0.shape[-1]))
        for lo in range(0, self.piece_of.size, _CHUNK):
            part = slice(lo, lo + _CHUNK)
            maps, owner = self.piece_maps[self.piece_of[part]], self.piece_owner[part]
            if aug.ndim == 2:
                out[part] = np.einsum('pij,pj->pi', maps, aug[owner])
            else:                      # a matrix product a piece over the runs: 4x the einsum over (B, P)
                out[:, part] = np.matmul(maps, aug[:, owner].transpose(1, 2, 0)).transpose(2, 0, 1)
        return out


_CHUNK = 8192
"""Pieces whose maps are gathered at a time: those of a whole series would take a quarter of a GB."""


def sampled_maps(system_fn: SystemFn, B: Array, t0: Array, t1: Array, max_step: float, breaks: Array) -> SampledMaps:
    """The affine maps of dx/dt = A(t) x + B u + b(t) over the intervals [t0[k], t1[k]].

    Args:
        system_fn: times (T,) -> (A (T, N, N), forcing b (T, N)), both from one evaluation.
        B: input vector (N,).
        t0, t1: interval starts and ends, s.
        max_step: longest piece, s.
        breaks: times where A has a kink (load entry and exit), s.
    """
    N = B.size

    def augmented(t: Array) -> Array:
        out = np.zeros((t.size, N + 2, N + 2))
        out[:, :N, :N], out[:, :N, N + 1] = system_fn(t)
        out[:, :N, N] = B
        return out

    a, b, owner = split_pieces(t0, t1, max_step, breaks)
    E = piece_exponentials(augmented, a, b)[:, :N, :]  # the last two rows stay [0 1 0], [0 0 1]
    n_int = len(t0)
    total = np.zeros((n_int, N, N + 2))
    total[:, :, :N] = np.eye(N)
    kept = np.empty((a.size, N, N + 2))
    # Compose the pieces of every interval in time order, all intervals at once: the j-th piece of each.
    first = np.searchsorted(owner, np.arange(n_int))
    count = np.bincount(owner, minlength=n_int)
    for j in range(int(count.max())):
        active = np.nonzero(count > j)[0]
        p = first[active] + j
        new = E[p][:, :, :N] @ total[active]
        new[:, :, N:] += E[p][:, :, N:]
        total[active] = new
        kept[p] = new
    return SampledMaps(np.asarray(t0, float), np.asarray(t1, float), total[:, :, :N], total[:, :, N],
                       total[:, :, N + 1], b, owner, kept, np.arange(a.size))
