"""Preview laws of several passages stepped as one: their events each, their filters and gains as arrays.

A sweep runs many passages of one load under the preview law (beliefs, noise seeds: ``analysis.sweep``).
Each passage keeps its own :class:`PreviewLaw`: its plans, its guards, the voltages it applied. What costs
time in a tick is the arithmetic on small matrices, the same for every passage: the Kalman filters' prediction
and update and the gain on the state. Here the laws' filters keep their states in the rows of shared arrays
(:meth:`LoadKalmanFilter.bind`), and at a tick on which every law's sample follows its last one by a tick and
every sensor of every sample is valid, the rows predict and update together (``core.kalman``'s
:func:`predict_rows`, :func:`update_rows`: the operations a single filter runs) and the gains multiply the
states together. A tick that is not like that for some law (a sample missed, a sensor invalid) runs each
filter's own step, as :meth:`PreviewLaw.step` does. Each law's voltages are then those of its own ``step`` to
rounding (test/core/test_preview_stack.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from movingmass_ros.core.arrays import Array, Flags, Mask
from movingmass_ros.core.control import Passage
from movingmass_ros.core.kalman import predict_rows, update_rows
from movingmass_ros.core.preview_law import PreviewLaw, largest_deflection


@dataclass(frozen=True)
class StackTick:
    """What the laws of a stack did in one tick, a row per law.

    Attributes:
        voltage, voltage_unsaturated: (B,) the commands, V.
        mode, reason: the mode each law ran and why (its ``Command``'s).
        gain: (B, 2n + 1) the gains on the state [q, qdot, z].
        q, qdot: (B, n) the filters' modal estimates after the sample.
        state_ok: (B,) whether each estimate was valid.
    """

    voltage: Array
    voltage_unsaturated: Array
    mode: list[str]
    reason: list[str]
    gain: Array
    q: Array
    qdot: Array
    state_ok: Mask


class PreviewStack:
    """Steps ``laws`` (each a :class:`PreviewLaw` of the same configuration and design) as one.

    Args:
        laws: the laws, one a passage; their filters are bound to the stack's rows from now on.
    """

    def __init__(self, laws: Sequence[PreviewLaw]) -> None:
        self.laws = list(laws)
        first = self.laws[0].filter
        rows, dim = len(self.laws), first.N + first.n
        self.chi: Array = np.zeros((rows, dim))
        self.P: Array = np.zeros((rows, dim, dim))
        self.xi: Array = np.ones((rows, dim + 2))       # each law's [x; u_prev; delta; 1] for its gain
        for i, law in enumerate(self.laws):
            law.filter.bind(self.chi[i:i + 1], self.P[i:i + 1])
        self.C, self.r, self.Qn = first.C, first.R, first.Qn
        self.max_deflection = first.max_deflection
        self.n, self.N = first.n, first.N

    def step(self, t_s: float, w: Array, valid: Flags,
             announced: Sequence[Sequence[tuple[float, Passage]]]) -> StackTick:
        """Every law's command for its sample of time t_s: deflections ``w`` (B, S) in m, the sensors' validity
        (S,), each law's passages announced so far (as :meth:`PreviewLaw.step` takes them)."""
        w = np.asarray(w, dtype=float)
        self._predict(t_s)
        state_ok, status = self._update(w, np.asarray(valid, dtype=bool))
        n, N = self.n, self.N
        q, qdot = self.chi[:, :n].copy(), self.chi[:, n:2 * n].copy()
        seen = largest_deflection(w, valid)
        events = [law.gain(t_s, float(s), passages) for law, s, passages in zip(self.laws, seen, announced,
                                                                                strict=True)]
        gains = np.array([K for _j, K, _reason in events])        # np.array of equal rows: a third of np.stack's time
        xi = self.xi
        xi[:, :N], xi[:, N], xi[:, N + 1:-1] = self.chi[:, :N], [law.u_prev for law in self.laws], self.chi[:, N:]
        raw = -np.einsum('bd,bd->b', gains, xi)
        done = [law.finish(t_s, j, reason, float(u), ok, why)
                for law, (j, _K, reason), u, ok, why in zip(self.laws, events, raw, state_ok, status, strict=True)]
        return StackTick(np.array([d[0] for d in done]), np.array([d[1] for d in done]), [d[2] for d in done],
                         [d[3] for d in done], gains[:, :2 * n + 1].copy(), q, qdot, np.array([d[4] for d in done]))

    def _predict(self, t_s: float) -> None:
        """Every filter to the tick of t_s: as one when every law's sample is :meth:`PreviewLaw.steady`."""
        laws = self.laws
        if not all(law.steady(t_s) for law in laws):
            for law in laws:
                if law.t_last is not None:
                    law.predict_to(t_s)
            return
        ticks = [law.predicting() for law in laws]
        models = [(maps.with_forces, j) for maps, j, _u2, _u1 in ticks]
        F = np.array([transitions[j] for (transitions, _inputs), j in models])
        inputs = np.array([inputs[j] for (_transitions, inputs), j in models])
        predict_rows(self.chi, self.P, F, inputs, np.array([(u2, u1) for _maps, _j, u2, u1 in ticks]), self.Qn)

    def _update(self, w: Array, valid: Mask) -> tuple[list[bool], list[str]]:
        """Every filter with its sample: as one when every sensor of every sample is valid. Returns each
        estimate's validity and what is wrong with it ('' if nothing)."""
        with np.errstate(invalid='ignore'):
            every = bool(np.all(valid[None, :] & np.isfinite(w) & (np.abs(w) <= self.max_deflection)))
        if every:
            update_rows(self.chi, self.P, self.C, w, self.r)
            for law in self.laws:
                law.filter.measured()
            return [True] * len(self.laws), [''] * len(self.laws)
        estimates = [law.filter.update(row, valid) for law, row in zip(self.laws, w, strict=True)]
        return [e.valid for e in estimates], [e.status for e in estimates]
