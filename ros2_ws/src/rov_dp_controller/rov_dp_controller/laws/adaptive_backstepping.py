"""Robust adaptive backstepping DP law, Ohrem et al. (2022), Theorem 1.

    tau = -K2 e2_bar - e1 + Phi^T Psi_hat                                        (eq. 15)
    Psi_hat_dot = -Gamma Phi e2_bar                                              (eq. 16)
    Phi^T Psi = M nu_v_dot + D_l nu + D_n(nu) nu + g - J^T(psi) tau_c            (eq. 28)

with e1, nu_v, e2_bar from laws.base.backstepping_signals (eqs. 11, 13, 14, 17).

Discretization of eq. 16: forward Euler over the step dt in :meth:`_integrate` (tau at t_k uses
Psi_hat(t_k); the update to t_{k+1} uses Phi(t_k), e2_bar(t_k)). Subclasses may override
``_integrate`` (e.g. with a projection operator or a higher-order rule).

Pure module: numpy only.
"""
import math

import numpy as np

from rov_dp_controller.laws.base import N_PSI, DpLaw, backstepping_signals, diag4

#: indices (0-based) of the disturbance parameters g_z, tau_cN, tau_cE in Psi
DISTURBANCE_INDICES = (12, 13, 14)


def phi_matrix(nu, nu_v_dot, psi: float) -> np.ndarray:
    """Phi (15 x 4) of Appendix B / eq. 28 (columns u, v, w, r)."""
    nu = np.asarray(nu, dtype=float)
    nu_v_dot = np.asarray(nu_v_dot, dtype=float)
    Phi = np.zeros((N_PSI, 4))
    Phi[0:4, :] = np.diag(nu_v_dot)                   # m11..m44
    Phi[4:8, :] = np.diag(nu)                         # X_u..N_r
    Phi[8:12, :] = np.diag(np.abs(nu) * nu)           # X_|u|u..N_|r|r
    Phi[12, 2] = 1.0                                  # g_z
    c, s = math.cos(psi), math.sin(psi)
    Phi[13, 0], Phi[13, 1] = -c, s                    # tau_cN: -J^T tau_c, u and v columns
    Phi[14, 0], Phi[14, 1] = -s, -c                   # tau_cE
    return Phi


def default_gamma() -> np.ndarray:
    """Field-trial Gamma (Appendix B): 50 I except Gamma[4,4] = Gamma[8,8] = Gamma[12,12] = 0.5."""
    g = np.full(N_PSI, 50.0)
    g[[3, 7, 11]] = 0.5
    return g


class AdaptiveBacksteppingLaw(DpLaw):
    """Theorem 1. Gains: K1, K2 (4 diagonal or 4x4), gamma (15 diagonal or 15x15),
    psi_hat_initial (15). Defaults: the paper's field-trial gains."""

    name = 'adaptive-backstepping'

    def __init__(self, K1=(0.5, 0.5, 0.5, 10.0), K2=(30.0, 30.0, 30.0, 0.5), gamma=None,
                 psi_hat_initial=None):
        self.K1 = diag4(K1, 'K1')
        self.K2 = diag4(K2, 'K2')
        self.Gamma = self._gamma_matrix(default_gamma() if gamma is None else gamma)
        self.Psi_hat_0 = (np.zeros(N_PSI) if psi_hat_initial is None
                          else np.asarray(psi_hat_initial, dtype=float).reshape(N_PSI).copy())
        self.Psi_hat = self.Psi_hat_0.copy()
        self.last = None          # BacksteppingSignals of the last compute (diagnostics)
        self.last_Phi = None

    def _gamma_matrix(self, gamma) -> np.ndarray:
        g = np.asarray(gamma, dtype=float)
        G = np.diag(g) if g.shape == (N_PSI,) else g.reshape(N_PSI, N_PSI)
        if np.any(np.diag(G) < 0):
            raise ValueError('Gamma must be positive semi-definite')
        return G

    def configure(self, params: dict):
        if 'K1' in params:
            self.K1 = diag4(params['K1'], 'K1')
        if 'K2' in params:
            self.K2 = diag4(params['K2'], 'K2')
        if 'gamma' in params:
            self.Gamma = self._gamma_matrix(params['gamma'])
        if 'psi_hat_initial' in params:
            self.Psi_hat_0 = np.asarray(params['psi_hat_initial'], dtype=float).reshape(N_PSI)

    def reset(self):
        self.Psi_hat = self.Psi_hat_0.copy()
        self.last = None

    @property
    def estimates(self) -> np.ndarray:
        return self.Psi_hat.copy()

    def compute(self, eta, nu, ref, dt: float) -> np.ndarray:
        sig = backstepping_signals(eta, nu, ref, self.K1)
        Phi = phi_matrix(nu, sig.nu_v_dot, float(eta[3]))
        tau = -self.K2 @ sig.e2_bar - sig.e1 + Phi.T @ self.Psi_hat      # eq. 15
        Psi_hat_dot = -self.Gamma @ Phi @ sig.e2_bar                      # eq. 16
        if dt > 0.0:
            self._integrate(Psi_hat_dot, dt)
        self.last, self.last_Phi = sig, Phi
        return tau

    def _integrate(self, Psi_hat_dot: np.ndarray, dt: float):
        """Forward Euler step of eq. 16 (replaceable)."""
        self.Psi_hat = self.Psi_hat + dt * Psi_hat_dot


class DisturbanceAdaptiveLaw(AdaptiveBacksteppingLaw):
    """Sec. 4.3.1: eqs. 15-16 with Gamma zero except the g_z, tau_cN, tau_cE entries.

    The model parameters then stay at psi_hat_initial, which should hold the nominal model
    (M, D_l, D_n): with zero model estimates the missing M nu_v_dot feedforward can make the
    loop unstable (heave, Sec. 4.1 gains)."""

    name = 'disturbance-adaptive'

    def _gamma_matrix(self, gamma) -> np.ndarray:
        G = super()._gamma_matrix(gamma)
        mask = np.zeros(N_PSI)
        mask[list(DISTURBANCE_INDICES)] = 1.0
        return G * np.outer(mask, mask)
