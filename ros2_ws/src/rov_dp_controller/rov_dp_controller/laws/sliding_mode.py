"""Adaptive sliding-mode DP law (the review's state of the art for ROV DP).

Formulation: Slotine & Li (1991), Applied Nonlinear Control, Ch. 7.1-7.2 (sliding surface with a
boundary layer) with the adaptive switching gain of Huang, Kuo & Chang (2008), "Adaptive
sliding-mode control for nonlinear systems with uncertain parameters", IEEE Trans. SMC-B 38(2),
and the chattering-free ROV form of Soylu, Buckham & Podhorodeski (2008), "A chattering-free
sliding-mode controller for underwater vehicles with fault-tolerant infinity-norm thrust
allocation", Ocean Engineering 35, 1647-1659. In the shared notation (e1, nu_v, e2_bar of
laws.base, so the surface is s = e2_bar = nu - nu_d + K1 e1, BODY)::

    tau   = Phi^T(nu, nu_v_dot, psi) Psi_0 - K2 s - K_hat sat(s / phi)
    K_hat_dot = gamma_k |s|      if |s| > phi (outside the boundary layer), else -sigma K_hat
    0 <= K_hat <= k_max

Psi_0 is a fixed nominal model (psi_hat_initial; zeros = no model); the switching gain grows until
the surface is reached, so a bounded disturbance needs no bound in advance (docs/theory.md,
section 7). Pure module: numpy only.
"""

import numpy as np

from rov_dp_controller.laws.adaptive_backstepping import FixedModelFeedforward
from rov_dp_controller.laws.base import DpLaw, backstepping_signals, diag4


class SlidingModeLaw(FixedModelFeedforward, DpLaw):
    name = 'sliding-mode'

    def __init__(
        self,
        K1=(0.5, 0.5, 0.5, 1.0),
        K2=(30.0, 30.0, 30.0, 5.0),
        smc_boundary=(0.05, 0.05, 0.05, 0.05),
        smc_gain_rate=(2000.0, 2000.0, 2000.0, 200.0),
        smc_gain_max=(300.0, 300.0, 300.0, 50.0),
        smc_leak=0.0,
        psi_hat_initial=None,
    ):
        self.K1 = diag4(K1, 'K1')
        self.K2 = diag4(K2, 'K2')
        self.phi = np.asarray(smc_boundary, dtype=float).reshape(4)
        self.gamma_k = np.asarray(smc_gain_rate, dtype=float).reshape(4)
        self.k_max = np.asarray(smc_gain_max, dtype=float).reshape(4)
        self.sigma = float(smc_leak)
        self._set_psi_0(psi_hat_initial)
        self.K_hat = np.zeros(4)
        self.last = None

    def configure(self, params: dict):
        for k in ('K1', 'K2'):
            if k in params:
                setattr(self, k, diag4(params[k], k))
        for k, attr in (
            ('smc_boundary', 'phi'),
            ('smc_gain_rate', 'gamma_k'),
            ('smc_gain_max', 'k_max'),
        ):
            if k in params:
                setattr(self, attr, np.asarray(params[k], dtype=float).reshape(4))
        self._configure_psi_0(params)

    def reset(self):
        self.K_hat = np.zeros(4)
        self.last = None

    def compute(self, eta, nu, ref, dt: float) -> np.ndarray:
        sig = backstepping_signals(eta, nu, ref, self.K1)
        s = sig.e2_bar
        sat = np.clip(s / np.maximum(self.phi, 1e-9), -1.0, 1.0)
        tau = -self.K2 @ s - self.K_hat * sat
        tau = tau + self._feedforward(nu, sig.nu_v_dot, eta[3])
        if dt > 0.0:
            outside = np.abs(s) > self.phi
            kd = np.where(outside, self.gamma_k * np.abs(s), -self.sigma * self.K_hat)
            self.K_hat = np.clip(self.K_hat + dt * kd, 0.0, self.k_max)
        self.last = sig
        return tau
