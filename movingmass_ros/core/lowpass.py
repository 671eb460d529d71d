"""Causal streaming low-pass filter: second-order sections, state kept between samples.

Direct form II transposed, the form ``scipy.signal.sosfilt`` uses, vectorised over channels; one
call to :meth:`LowPass.step` per sample gives the output of ``sosfilt`` on the whole record (to
rounding). The cascade is linear, so a step is one state-space update, z' = A z + B x, y = C z + D x,
with (A, B, C, D) read off the sections once: two small matrix products per sample, whatever the order.
"""

from __future__ import annotations

import numpy as np
import scipy.signal
from numpy.typing import NDArray

Array = NDArray[np.float64]


class LowPass:
    """A designed-once, applied-per-sample SOS filter over ``channels`` independent signals.

    Args:
        sos: second-order sections (S, 6) as scipy returns them: [b0, b1, b2, a0=1, a1, a2].
        channels: number of signals filtered side by side.
    """

    def __init__(self, sos: Array, channels: int) -> None:
        self.sos = np.asarray(sos, dtype=float)
        if self.sos.ndim != 2 or self.sos.shape[1] != 6 or not np.allclose(self.sos[:, 3], 1.0):
            raise ValueError(f'sos: expected shape (S, 6) with a0 = 1, got {self.sos.shape}')
        self.channels = int(channels)
        self.z = np.zeros((self.sos.shape[0], 2, self.channels))
        self.A, self.B, self.C, self.D = self._state_space()

    def _sections(self, z: Array, x: float) -> tuple[Array, float]:
        """One sample of one channel through the sections (the reference DF2T recursion)."""
        z = z.reshape(-1, 2).copy()
        y = x
        for s, (b0, b1, b2, _a0, a1, a2) in enumerate(self.sos):
            out = b0 * y + z[s, 0]
            z[s] = b1 * y - a1 * out + z[s, 1], b2 * y - a2 * out
            y = out
        return z.reshape(-1), y

    def _state_space(self) -> tuple[Array, Array, Array, float]:
        """(A, B, C, D) of one channel, state z.reshape(2S): columns from unit states and a unit input."""
        n = 2 * self.sos.shape[0]
        A, C = np.empty((n, n)), np.empty(n)
        for i in range(n):
            A[:, i], C[i] = self._sections(np.eye(n)[i], 0.0)
        B, D = self._sections(np.zeros(n), 1.0)
        return A, B, C, float(D)

    @classmethod
    def butterworth(cls, order: int, cutoff_hz: float, sample_rate_hz: float, channels: int) -> LowPass:
        """A Butterworth low-pass of ``order`` with -3 dB at ``cutoff_hz`` (paper 5.1: 10th order, 10 Hz)."""
        sos = scipy.signal.butter(order, cutoff_hz, btype='low', output='sos', fs=sample_rate_hz)
        return cls(sos, channels)

    def step(self, x: Array) -> Array:
        """Filter one sample per channel; returns the outputs (channels,)."""
        x = np.asarray(x, dtype=float)
        z = self.z.reshape(-1, self.channels)          # a view: the state is updated in place
        y = self.C @ z + self.D * x
        z[:] = self.A @ z + np.outer(self.B, x)
        return y

    def reset(self, channel: int | None = None) -> None:
        """Zero the state (of one channel, or all): the filter then assumes a zero input history."""
        if channel is None:
            self.z[:] = 0.0
        else:
            self.z[:, :, channel] = 0.0

    def settle_samples(self, tolerance: float = 0.01) -> int:
        """Samples after which the impulse response has fallen below ``tolerance`` of its total
        absolute sum: how long a restarted channel must run before its output is trusted."""
        impulse = np.zeros(4096)
        impulse[0] = 1.0
        h = np.abs(scipy.signal.sosfilt(self.sos, impulse))
        tail = np.cumsum(h[::-1])[::-1]
        return int(np.argmax(tail < tolerance * tail[0]))
