"""Time-varying Kalman filter of the modal state with the load as a known input (an estimator option).

The filter's model is the controller's tick map with the delay (``core.delayed``): the applied
(clipped) voltages u_{k-1}, u_k and the believed load's gravity are known inputs, and n modal forces
delta are states of their own, a random walk:

    chi = [x; delta],  chi_{k+1} = [[Phi, E], [0, I]] chi_k + [G0 u_{k-1} + G1 u_k + g; 0] + w_k,
    y_k = Psi q_k + v_k        (the valid sensors of the sample).

delta absorbs what the believed load gets wrong (mass, speed, entry time), the actuator's gain and
the modes the model leaves out; with delta the filter does not trust the load model blindly (the
preview law then counteracts delta, which is integral action). Noise: ``estimator.kalman_sensor_noise_m``
per sample (the lasers' noise plus modes 4-8, which alias through Psi), ``estimator.kalman_force_noise_n``
per tick on each modal force, ``estimator.kalman_velocity_noise_m_s`` per tick on each modal velocity
(unmodelled dynamics). A sample with no valid sensor is a prediction only; more than
``max_blind_ticks`` of those in a row make the estimate invalid.

The arithmetic is on stacks of filters (:func:`predict_rows`, :func:`update_rows`): a filter keeps its state in
one row of arrays that several filters may share (:meth:`LoadKalmanFilter.bind`), so that the passages of a
sweep are filtered together (``core.preview_stack``) by the same operations a single filter uses.
"""

from __future__ import annotations

import functools

import numpy as np

from movingmass_ros.core.arrays import Array, Flags
from movingmass_ros.core.delayed import DelayedMaps
from movingmass_ros.core.estimator import ModalEstimate, mode_shape_matrix
from movingmass_ros.params import RigConfig


class LoadKalmanFilter:
    """Streaming filter of chi = [q, qdot, z, delta] from the deflection sensors.

    Args:
        cfg: configuration (sensors, model size, noise levels).
        max_blind_ticks: samples in a row without a valid sensor after which the estimate is invalid.
    """

    def __init__(self, cfg: RigConfig, max_blind_ticks: int | None = None) -> None:
        n = cfg.controller.n_modes
        est = cfg.estimator
        self.n = n
        self.N = 2 * n + 1
        self.C = np.zeros((len(cfg.sensors.positions_m), self.N + n))
        self.C[:, :n] = mode_shape_matrix(cfg.sensors.positions_m, cfg.beam.length_m, n)
        self.R = est.kalman_sensor_noise_m**2
        self.Qn = np.zeros((self.N + n, self.N + n))
        self.Qn[n:2 * n, n:2 * n] = est.kalman_velocity_noise_m_s**2 * np.eye(n)
        self.Qn[self.N:, self.N:] = est.kalman_force_noise_n**2 * np.eye(n)
        self.max_blind = est.max_bridged_ticks if max_blind_ticks is None else max_blind_ticks
        self.max_deflection = est.max_deflection_m
        self._all = tuple(range(self.C.shape[0]))
        self._chi: Array = np.zeros((1, self.N + n))          # the state, a row of (a stack of) estimates
        self._P: Array = np.zeros((1, self.N + n, self.N + n))
        self.reset()

    def bind(self, chi: Array, P: Array) -> None:
        """Keep the state in ``chi`` (1, N + n) and ``P`` (1, N + n, N + n), views of a row of arrays that other
        filters share (``core.preview_stack`` steps them together); the state so far is copied there."""
        chi[...], P[...] = self._chi, self._P
        self._chi, self._P = chi, P

    def reset(self) -> None:
        """At rest, with the initial uncertainty of a beam that may be moving a little."""
        self._chi[...] = 0.0
        self._P[0] = np.diag(np.concatenate([np.full(self.n, 1e-6), np.full(self.n, 1e-4), [1e-6],
                                             np.full(self.n, 1.0)]))
        self.blind = 0
        self.started = False

    @property
    def chi(self) -> Array:
        """The state estimate [q, qdot, z, delta] (a view: it changes as the filter runs)."""
        chi: Array = self._chi[0]
        return chi

    @property
    def P(self) -> Array:
        """The covariance of :attr:`chi` (a view)."""
        P: Array = self._P[0]
        return P

    @property
    def x(self) -> Array:
        """The state estimate [q, qdot, z]."""
        return self.chi[:self.N]

    @property
    def delta(self) -> Array:
        """The modal forces beyond the believed load, N."""
        return self.chi[self.N:]

    def explain(self, force: Array) -> None:
        """The model now includes this modal force (N: a load's mass corrected) that it lacked: delta,
        which absorbed it, no longer carries it. Only as much as delta holds along it is taken out
        (delta's random walk follows a change over several ticks)."""
        norm = float(force @ force)
        if norm > 0.0:
            held = float(force @ self.delta) / norm          # delta along the force, in units of the force
            self.chi[self.N:] -= force * min(max(held, 0.0), 1.0)

    def predict(self, maps: DelayedMaps, u_prev: float, u: float, tick: int = 0) -> None:
        """Over tick ``tick`` of ``maps`` (the first by default), the shaker getting u_prev then u (V, as applied)."""
        F, inputs = maps.with_forces
        predict_rows(self._chi, self._P, F[tick:tick + 1], inputs[tick:tick + 1], np.array([[u_prev, u]]), self.Qn)

    def measured(self) -> None:
        """The state was updated with a sample (here, or in a stack with :func:`update_rows`)."""
        self.blind = 0
        self.started = True

    def update(self, w: Array, valid: Flags) -> ModalEstimate:
        """The sample of this tick: deflections (m) and their validity -> the estimate."""
        w = np.asarray(w, dtype=float)
        with np.errstate(invalid='ignore'):
            ok = np.asarray(valid, dtype=bool) & np.isfinite(w) & (np.abs(w) <= self.max_deflection)
        every = bool(ok.all())
        used = self._all if every else tuple(int(i) for i in np.nonzero(ok)[0])
        if used:
            C, y = (self.C, w) if every else (self.C[ok], w[ok])
            update_rows(self._chi, self._P, C, y[None], self.R)
            self.measured()
        else:
            self.blind += 1
        n = self.n
        valid_state = self.started and self.blind <= self.max_blind
        status = '' if every else (
            f'sensors {[i for i in range(ok.size) if not ok[i]]} invalid: filtered on {len(used)}')
        if not valid_state:
            status = 'no valid sensor: the filter has no measurement'
        return ModalEstimate(self.chi[:n].copy(), self.chi[n:2 * n].copy(), valid_state, used, status)


def predict_rows(chi: Array, P: Array, F: Array, inputs: Array, u: Array, Qn: Array) -> None:
    """One tick of B filters, in place: chi (B, D) and P (B, D, D) through the transitions F (B, D, D), the input
    matrices (B, D, 3) of [u_{k-1}, u_k, 1] (``DelayedMaps.with_forces``) with each filter's voltages u (B, 2)
    (V, as applied), the process noise Qn (D, D)."""
    drive = np.matmul(inputs[:, :, :2], u[:, :, None])[:, :, 0] + inputs[:, :, 2]
    chi[...] = np.matmul(F, chi[:, :, None])[:, :, 0] + drive
    P[...] = F @ P @ F.transpose(0, 2, 1) + Qn


def update_rows(chi: Array, P: Array, C: Array, y: Array, r: float) -> None:
    """The samples y (B, S) of B filters that see them through the same output matrix C (S, D), each sample's
    noise variance r (m^2), in place (the Joseph form: P stays symmetric positive semi-definite)."""
    CP = C @ P
    gain = np.linalg.solve(CP @ C.T + r * _identity(C.shape[0]), CP).transpose(0, 2, 1)
    chi += np.matmul(gain, (y - chi @ C.T)[:, :, None])[:, :, 0]
    IKC = _identity(C.shape[1]) - gain @ C
    P[...] = IKC @ P @ IKC.transpose(0, 2, 1) + r * gain @ gain.transpose(0, 2, 1)


@functools.cache
def _identity(size: int) -> Array:
    """The identity of ``size`` (read-only): made once for each size, not at every tick."""
    eye = np.eye(size)
    eye.flags.writeable = False
    return eye
