"""Tick maps of the beam model with the command delay and unknown modal forces, for design and filtering.

The command computed from the sample of tick k reaches the shaker ``delay_s`` later (the graph's
latency). Over tick k, [t_k, t_k + T], the shaker therefore still gets u_{k-1} until t_k + d, then
u_k. With an unknown modal force vector delta (held over the tick; what the Kalman filter estimates,
``core.kalman``) and the gravity of the believed loads, the state x = [q, qdot, z] moves as

    x_{k+1} = Phi_k x_k + G0_k u_{k-1} + G1_k u_k + E_k delta + g_k.

Each part of the tick is integrated with the exponential integrator of ``core.ltv`` on the augmented
generator d/dt [x; u; delta; 1] = [[A(t), B, Bd(t), b(t)], 0], Bd = [0; Mt(t)^-1; 0], split at the
loads' entry and exit and into steps of at most ``max_step_s``.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from movingmass_ros.core.arrays import Array, Index
from movingmass_ros.core.beam import BeamModel, Load, event_times
from movingmass_ros.core.ltv import piece_exponentials, split_pieces

_SAME_S = 1e-9      # s: times closer than this are one time
_TAYLOR_TERMS = 12  # of exp(X) after scaling to ||X||_1 <= 1/2: truncation below 1e-14 relative



@dataclass(frozen=True)
class DelayedMaps:
    """The maps of ticks starting at ``t`` (K,): Phi (K, N, N), G0, G1, g (K, N), E (K, N, n)."""

    t: Array
    Phi: Array
    G0: Array
    G1: Array
    E: Array
    g: Array

    @functools.cached_property
    def with_forces(self) -> tuple[Array, Array]:
        """The maps of chi = [x; delta] (the Kalman filter's state, ``core.kalman``; delta held): the transition
        (K, N + n, N + n) and the input matrix (K, N + n, 3) of [u_{k-1}, u_k, 1]; computed once."""
        K, N = self.Phi.shape[:2]
        n = self.E.shape[2]
        F = np.zeros((K, N + n, N + n))
        F[:, :N, :N] = self.Phi
        F[:, :N, N:] = self.E
        F[:, N:, N:] = np.eye(n)
        inputs = np.zeros((K, N + n, 3))
        inputs[:, :N, 0], inputs[:, :N, 1], inputs[:, :N, 2] = self.G0, self.G1, self.g
        return F, inputs


def delayed_maps(model: BeamModel, loads: Sequence[Load], t_s: Array, period_s: float, delay_s: float,
                 max_step_s: float, order: int = 4) -> DelayedMaps:
    """The maps of the ticks [t_s[k], t_s[k] + period_s] (see the module docstring). ``order`` 4: the
    commutator-free Magnus pair of ``core.ltv`` (two exponentials a piece); 2: one exponential at the
    piece's midpoint, half the cost (what the preview design uses when a load is announced).

    Raises:
        ValueError: a delay outside [0, period).
    """
    if not 0.0 <= delay_s < period_s:
        raise ValueError(f'delay {delay_s!r} s: expected 0 <= delay < the period {period_s} s')
    t = np.asarray(t_s, dtype=float)
    N, n = model.n_states, model.n
    size = N + 1 + n + 1
    loads = tuple(loads)

    def generator(times: Array) -> Array:
        A, b = model.state_matrices(loads, times)
        Mt = model.load_matrices(loads, times)[0]
        out = np.zeros((times.size, size, size))
        out[:, :N, :N] = A
        out[:, :N, N] = model.B
        out[:, n:2 * n, N + 1:N + 1 + n] = np.linalg.inv(Mt)
        out[:, :N, -1] = b
        return out

    # the two parts of every tick: [t, t + d] (u_{k-1}) and [t + d, t + T] (u_k); part 2k is the first
    starts = np.stack([t, t + delay_s], axis=1).ravel()
    ends = np.stack([t + delay_s, t + period_s], axis=1).ravel()
    keep = ends > starts
    a, b, owner = _pieces(starts[keep], ends[keep], max_step_s, event_times(loads, model.length))
    if order == 4:
        X = piece_exponentials(generator, a, b)[:, :N, :]
    elif order == 2:
        X = expm_stack((b - a)[:, None, None] * generator(0.5 * (a + b)))[:, :N, :]
    else:
        raise ValueError(f'order {order!r}: expected 2 or 4')
    # compose the pieces of each part, x_end = Xx x_start + Xu u + Xd delta + X1: the i-th piece of every
    # part at once (pieces come in time order, grouped by part)
    K = t.size
    maps = np.zeros((2 * K, N, size))
    maps[:, :, :N] = np.eye(N)
    start = np.searchsorted(owner, np.arange(int(keep.sum())))
    count = np.bincount(owner, minlength=int(keep.sum()))
    parts = np.nonzero(keep)[0]
    for i in range(int(count.max())):
        active = np.nonzero(count > i)[0]
        p = start[active] + i
        j = parts[active]
        new = X[p][:, :, :N] @ maps[j]
        new[:, :, N:] += X[p][:, :, N:]
        maps[j] = new
    first, second = maps[0::2], maps[1::2]
    Phi = second[:, :, :N] @ first[:, :, :N]
    G0 = np.einsum('kij,kj->ki', second[:, :, :N], first[:, :, N])
    G1 = second[:, :, N]
    E = second[:, :, :N] @ first[:, :, N + 1:N + 1 + n] + second[:, :, N + 1:N + 1 + n]
    g = np.einsum('kij,kj->ki', second[:, :, :N], first[:, :, -1]) + second[:, :, -1]
    return DelayedMaps(t, Phi, G0, G1, E, g)


def _pieces(t0: Array, t1: Array, max_step: float, breaks: Array) -> tuple[Array, Array, Index]:
    """``core.ltv.split_pieces`` without its per-interval Python loop: the intervals without a break
    inside are cut into equal steps at once, only the few with a load's entry or exit go through
    split_pieces. Same pieces, same order."""
    breaks = np.asarray(breaks, dtype=float)
    # a break within a nanosecond of an interval's end is at the end (stamps are rounded to ns: a grid from
    # a stamp and one from a sum of periods must give the same pieces)
    within = (breaks[None, :] > t0[:, None] + _SAME_S) & (breaks[None, :] < t1[:, None] - _SAME_S)
    inside = within.any(axis=1) if breaks.size else np.zeros(t0.size, dtype=bool)
    breaks = breaks[within.any(axis=0)] if breaks.size else breaks
    m = np.maximum(1, np.ceil((t1 - t0) / max_step - 1e-9).astype(int))
    m[inside] = 0
    owner = np.repeat(np.arange(t0.size), m)
    j = np.arange(owner.size) - np.repeat(np.cumsum(m) - m, m)
    h = ((t1 - t0) / np.maximum(m, 1))[owner]
    a, b = t0[owner] + j * h, t0[owner] + (j + 1) * h
    b[j == m[owner] - 1] = t1[owner][j == m[owner] - 1]
    if inside.any():
        idx = np.nonzero(inside)[0]
        sa, sb, so = split_pieces(t0[idx], t1[idx], max_step, breaks)
        a, b, owner = np.concatenate([a, sa]), np.concatenate([b, sb]), np.concatenate([owner, idx[so]])
        order = np.lexsort((a, owner))
        a, b, owner = a[order], b[order], owner[order]
    return a, b, owner


def expm_stack(M: Array) -> Array:
    """exp of every matrix of a stack (P, D, D), by scaling and squaring with a Taylor series, all
    matrices at once (scipy's expm loops over a stack in Python: 30 ms for 270 matrices of 12 x 12)."""
    norm = float(np.abs(M).sum(axis=1).max()) if M.size else 0.0
    s = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = M / 2.0**s
    out = np.broadcast_to(np.eye(M.shape[-1]), M.shape).copy()
    term = out.copy()
    for k in range(1, _TAYLOR_TERMS + 1):
        term = term @ X / k
        out += term
    for _ in range(s):
        out = out @ out
    return out
