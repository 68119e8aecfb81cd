"""Backstepping with integral augmentation, Ohrem et al. (2022), Sec. 4.3.2:

    tau_I = -K2 e2_bar - e1 - K_I int_0^t e1 dtau                              (eq. 44)

e1, e2_bar as in Theorem 1 (eqs. 11, 13, 14). Optionally a FIXED model feedforward
Phi^T Psi_0 (psi_hat_initial, default zeros = exactly eq. 44; no adaptation).
The integral is advanced by forward Euler in :meth:`_integrate`.

Pure module: numpy only.
"""

import numpy as np

from rov_dp_controller.laws.adaptive_backstepping import FixedModelFeedforward
from rov_dp_controller.laws.base import DpLaw, backstepping_signals, diag4


def routh_hurwitz_ki_limit(m, d, K1, K2) -> np.ndarray:
    """Per-DOF upper bound on K_I for eq. 44 in station keeping, without model feedforward:
    K_I < (d + K2)(K1 K2 + 1) / m, with mass m and linear damping d per DOF (Routh-Hurwitz on
    the linearized error dynamics: docs/theory.md, section 7)."""
    m, d, K1, K2 = (np.asarray(x, dtype=float).reshape(4) for x in (m, d, K1, K2))
    return (d + K2) * (K1 * K2 + 1.0) / m


class IntegralBacksteppingLaw(FixedModelFeedforward, DpLaw):
    name = 'integral-backstepping'

    def __init__(
        self,
        K1=(5.0, 5.0, 5.0, 1.0),
        K2=(30.0, 30.0, 30.0, 30.0),
        K_I=(50.0, 50.0, 20.0, 50.0),
        psi_hat_initial=None,
    ):
        self.K1 = diag4(K1, 'K1')
        self.K2 = diag4(K2, 'K2')
        self.K_I = diag4(K_I, 'K_I')
        self._set_psi_0(psi_hat_initial)
        self.z = np.zeros(4)  # int e1
        self.last = None

    def configure(self, params: dict):
        for key in ('K1', 'K2', 'K_I'):
            if key in params:
                setattr(self, key, diag4(params[key], key))
        self._configure_psi_0(params)

    def reset(self):
        self.z = np.zeros(4)
        self.last = None

    def compute(self, eta, nu, ref, dt: float) -> np.ndarray:
        sig = backstepping_signals(eta, nu, ref, self.K1)
        tau = -self.K2 @ sig.e2_bar - sig.e1 - self.K_I @ self.z  # eq. 44
        tau = tau + self._feedforward(nu, sig.nu_v_dot, eta[3])
        if dt > 0.0:
            self._integrate(sig.e1, dt)
        self.last = sig
        return tau

    def _integrate(self, e1: np.ndarray, dt: float):
        self.z = self.z + dt * e1
