"""Simply supported Euler-Bernoulli beam with a shaker, under moving masses (paper eq. 1-7, 16).

Modal coordinates q (m) on the mode shapes psi_i(x) = sin(i pi x / L) (dimensionless), so the
deflection is w(x, t) = psi(x)^T q(t), positive up. The state is x = [q, qdot, z] with z the
shaker's electrodynamic state (f = gamma z). A mass m moving at speed v, in permanent contact,
adds (paper eq. 3, with the derivatives the text extraction lost):

    dM = m psi psi^T,   dD = 2 m v psi psi'^T,   dK = m v^2 psi psi''^T,   all at x = v (t - t_entry)

from its vertical acceleration d^2/dt^2 w(vt, t) = psi^T qddot + 2 v psi'^T qdot + v^2 psi''^T q,
and the gravity load -m g psi(vt). Outside 0 <= x <= L a load contributes nothing (eq. 7); since
psi(0) = psi(L) = 0, the matrices are continuous at entry and exit.

References:
    Stancioiu et al., Active vibration control of a small-scale flexible structure subject to
    moving-loads and experimental validation (shared/reference/paper.txt), eq. (1)-(7), (16).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from movingmass_ros.core.arrays import Array
from movingmass_ros.params import BeamParams, RigConfig, ShakerParams

_QUADRATURE_POINTS = 256  # Gauss-Legendre points for the modal integrals: exact to machine precision for
                          # products of modes up to i + j < 256


@dataclass(frozen=True)
class Load:
    """A mass moving across the beam at constant speed.

    Attributes:
        mass_kg: mass m.
        speed_m_s: speed v (> 0, left to right).
        entry_s: time the load reaches x = 0.
    """

    mass_kg: float
    speed_m_s: float
    entry_s: float = 0.0

    def position(self, t_s: Array | float) -> Array:
        """Position v (t - t_entry) in m (may lie off the beam)."""
        return self.speed_m_s * (np.asarray(t_s, dtype=float) - self.entry_s)

    def exit_s(self, length_m: float) -> float:
        """Time the load leaves at x = L: t_entry + t_f."""
        return self.entry_s + length_m / self.speed_m_s


@functools.cache
def _gauss_legendre() -> tuple[Array, Array]:
    """The nodes and weights of ``_QUADRATURE_POINTS``-point Gauss-Legendre on [-1, 1] (5 ms to compute: once)."""
    nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_POINTS)
    nodes.flags.writeable = weights.flags.writeable = False
    return nodes, weights


class BeamModel:
    """Modal model of the beam and shaker with ``n_modes`` modes.

    Args:
        beam: beam parameters (L, rho A, EI, zeta, g).
        shaker: shaker parameters (x_a, k_a, c_a, gamma, alpha, beta, powered).
        n_modes: number of modes n; the state has 2 n + 1 entries.
    """

    def __init__(self, beam: BeamParams, shaker: ShakerParams, n_modes: int) -> None:
        self.beam = beam
        self.shaker = shaker
        self.n = int(n_modes)
        self.length = beam.length_m
        self.wavenumbers = np.arange(1, self.n + 1) * np.pi / self.length  # i pi / L, 1/m
        # Modal integrals by quadrature (K = EI int psi'' psi''^T dx): the analytic values
        # rho A L / 2 and EI (i pi / L)^4 L / 2 are what the tests check them against.
        nodes, weights = _gauss_legendre()
        x = 0.5 * self.length * (nodes + 1.0)
        w = 0.5 * self.length * weights
        psi, ddpsi = self.psi(x), self.ddpsi(x)
        self.M = beam.mass_per_length_kg_m * (psi.T * w) @ psi
        self.K = beam.flexural_rigidity_n_m2 * (ddpsi.T * w) @ ddpsi
        omega = np.sqrt(np.diag(self.K) / np.diag(self.M))
        self.D = np.diag(2.0 * beam.damping_ratio * omega * np.diag(self.M))  # modal damping, ratio zeta
        psi_a = self.psi(shaker.position_m)
        k_a = shaker.stiffness_n_m if shaker.powered else shaker.passive_stiffness_n_m
        self.K_a = k_a * np.outer(psi_a, psi_a)
        self.D_a = shaker.damping_n_s_m * np.outer(psi_a, psi_a)
        self.psi_a = psi_a
        self.gamma = shaker.force_constant if shaker.powered else 0.0  # an unpowered shaker makes no force
        self.alpha = shaker.pole_rad_s
        self.beta = shaker.input_gain
        self.n_states = 2 * self.n + 1

    @classmethod
    def controller_model(cls, cfg: RigConfig) -> BeamModel:
        """The model the controller is designed on (``controller.n_modes`` modes)."""
        return cls(cfg.beam, cfg.shaker, cfg.controller.n_modes)

    @classmethod
    def truth_model(cls, cfg: RigConfig) -> BeamModel:
        """The simulated plant (``simulation.n_modes`` modes)."""
        return cls(cfg.beam, cfg.shaker, cfg.simulation.n_modes)

    # ---- mode shapes ------------------------------------------------------------------------

    def psi(self, x: Array | float) -> Array:
        """Mode shapes psi_i(x) = sin(i pi x / L); shape (n,) for a scalar x, (len(x), n) otherwise."""
        result: Array = np.sin(np.multiply.outer(x, self.wavenumbers))
        return result

    def dpsi(self, x: Array | float) -> Array:
        """First derivatives psi_i'(x), 1/m."""
        result: Array = self.wavenumbers * np.cos(np.multiply.outer(x, self.wavenumbers))
        return result

    def ddpsi(self, x: Array | float) -> Array:
        """Second derivatives psi_i''(x), 1/m^2."""
        result: Array = -self.wavenumbers**2 * np.sin(np.multiply.outer(x, self.wavenumbers))
        return result

    def output_matrix(self, positions_m: Sequence[float] | Array) -> Array:
        """C with w(x_s) = C x: the rows [psi(x_s)^T, 0, 0]; shape (len(positions), 2 n + 1)."""
        C = np.zeros((len(positions_m), self.n_states))
        C[:, : self.n] = self.psi(np.asarray(positions_m, dtype=float))
        return C

    def natural_frequencies(self, with_shaker: bool = True) -> Array:
        """Undamped natural frequencies (rad/s) of the unloaded beam, with or without the shaker spring."""
        K = self.K + self.K_a if with_shaker else self.K
        result: Array = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(self.M, K)).real))
        return result

    # ---- state space ------------------------------------------------------------------------

    @property
    def B(self) -> Array:
        """Input vector of the voltage u (paper eq. 6): [0, 0, beta]."""
        B = np.zeros(self.n_states)
        B[-1] = self.beta
        return B

    def load_matrices(self, loads: Sequence[Load], t_s: Array) -> tuple[Array, Array, Array, Array]:
        """Mass, damping and stiffness with the loads, and the gravity force, at times t.

        Returns:
            ``(Mt, Dt, Kt, f)`` of shapes (T, n, n) x 3 and (T, n): Mt = M + sum dM,
            Dt = D + D_a + sum dD, Kt = K + K_a + sum dK, f = -sum m g psi(x_j).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        Mt = np.broadcast_to(self.M, (t.size, self.n, self.n)).copy()
        Dt = np.broadcast_to(self.D + self.D_a, (t.size, self.n, self.n)).copy()
        Kt = np.broadcast_to(self.K + self.K_a, (t.size, self.n, self.n)).copy()
        f = np.zeros((t.size, self.n))
        g = self.beam.gravity_m_s2
        for load in loads:
            x = load.position(t)
            on = (x >= 0.0) & (x <= self.length)
            if not on.any():
                continue
            m, v = load.mass_kg, load.speed_m_s
            psi = self.psi(x) * on[:, None]  # zero off the beam
            Mt += m * psi[:, :, None] * psi[:, None, :]
            Dt += 2.0 * m * v * psi[:, :, None] * self.dpsi(x)[:, None, :]
            Kt += m * v**2 * psi[:, :, None] * self.ddpsi(x)[:, None, :]
            f -= m * g * psi
        return Mt, Dt, Kt, f

    def state_matrices(self, loads: Sequence[Load], t_s: Array) -> tuple[Array, Array]:
        """A(t) (paper eq. 6; eq. 16 without loads) and the gravity forcing b(t) of dx/dt = A x + B u + b.

        Returns:
            ``(A, b)`` of shapes (T, 2n+1, 2n+1) and (T, 2n+1).
        """
        Mt, Dt, Kt, f = self.load_matrices(loads, t_s)
        n, N = self.n, self.n_states
        T = Mt.shape[0]
        rhs = np.concatenate([Kt, Dt, np.broadcast_to(self.psi_a[None, :, None], (T, n, 1)), f[:, :, None]], axis=2)
        sol = np.linalg.solve(Mt, rhs)  # Mt^-1 [K, D, psi_a, f]
        A = np.zeros((T, N, N))
        A[:, :n, n:2 * n] = np.eye(n)
        A[:, n:2 * n, :n] = -sol[:, :, :n]
        A[:, n:2 * n, n:2 * n] = -sol[:, :, n:2 * n]
        A[:, n:2 * n, 2 * n] = self.gamma * sol[:, :, 2 * n]
        A[:, 2 * n, 2 * n] = -self.alpha
        b = np.zeros((T, N))
        b[:, n:2 * n] = sol[:, :, 2 * n + 1]
        return A, b

    def momentum_form(self, loads: Sequence[Load], t_s: Array) -> tuple[Array, Array]:
        """A(t) in the coordinates y = [q, p, z] with the modal momentum p = (M + dM) qdot.

        From d/dt (Mt qdot) = dMt/dt qdot + Mt qddot and eq. 1 (without gravity):

            dq/dt = Mt^-1 p,   dp/dt = -Kt q + (dMt/dt - Dt) Mt^-1 p + gamma psi(x_a) z,

        with dMt/dt = m v (psi' psi^T + psi psi'^T). Here the shaker enters through the constant vector
        gamma psi(x_a): all time variation sits in the beam's own block, where it commutes with the
        stiff actuator pole. The Riccati sweep (``core.tvlqr``) is far more accurate in these
        coordinates. x = T y^-1 with T = blkdiag(I, Mt, 1) maps back.

        Returns:
            ``(A_y, Mt)`` of shapes (T, 2n+1, 2n+1) and (T, n, n).
        """
        Mt, Dt, Kt, _ = self.load_matrices(loads, t_s)
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        Mdot = np.zeros_like(Mt)
        for load in loads:
            x = load.position(t)
            on = ((x >= 0.0) & (x <= self.length))[:, None]
            psi, dpsi = self.psi(x) * on, self.dpsi(x) * on
            outer = dpsi[:, :, None] * psi[:, None, :]
            Mdot += load.mass_kg * load.speed_m_s * (outer + np.swapaxes(outer, 1, 2))
        n, N = self.n, self.n_states
        Minv = np.linalg.inv(Mt)
        A = np.zeros((t.size, N, N))
        A[:, :n, n:2 * n] = Minv
        A[:, n:2 * n, :n] = -Kt
        A[:, n:2 * n, n:2 * n] = (Mdot - Dt) @ Minv
        A[:, n:2 * n, 2 * n] = self.gamma * self.psi_a
        A[:, 2 * n, 2 * n] = -self.alpha
        return A, Mt

    def unloaded_A(self) -> Array:
        """A of the beam without loads (paper eq. 16, with the shaker's k_a and c_a)."""
        result: Array = self.state_matrices((), np.zeros(1))[0][0]
        return result


def event_times(loads: Sequence[Load], length_m: float) -> Array:
    """Sorted entry and exit times of the loads: where A(t) has a kink."""
    times = [t for load in loads for t in (load.entry_s, load.exit_s(length_m))]
    return np.array(sorted(times))
