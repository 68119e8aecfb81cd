"""The Argus Mini's existing nonlinear PD with a slow bias estimate, Ohrem et al. (2022) eq. 45
(after Loria, Fossen & Panteley 2000):

    tau_PD = -J^T(psi) Kp e - Kd nu - J^T(psi) b_hat                                (eq. 45)

e = eta - eta_d (NED, heading wrapped; eta_d = the shared reference model output), nu the BODY
velocity. The vehicle's EKF bias estimate is replaced by a slow bias observer in the controller,
b_hat_dot = (Kp e) / T_b (NED, T_b 100 s of Appendix B): the NED force the PD needs in steady
state (docs/theory.md, section 7). Pure module: numpy and rov_msgs_py only.
"""

import numpy as np

from rov_dp_controller.laws.base import DpLaw, diag4
from rov_msgs_py.contract import N_PSI
from rov_msgs_py.kinematics import J
from rov_msgs_py.kinematics import wrap_angle as wrap


class PdBiasLaw(DpLaw):
    name = 'pd-bias'

    def __init__(
        self,
        Kp=(30.0, 30.0, 40.0, 10.0),
        Kd=(0.2, 0.2, 0.1, 0.2),
        bias_time_constant=(100.0, 100.0, 100.0, 100.0),
    ):
        self.Kp = diag4(Kp, 'Kp')
        self.Kd = diag4(Kd, 'Kd')
        self.T_b = np.asarray(bias_time_constant, dtype=float).reshape(4)
        if np.any(self.T_b <= 0):
            raise ValueError('bias time constants must be positive')
        self.b_hat = np.zeros(4)
        self.last_e = None

    def configure(self, params: dict):
        for k in ('Kp', 'Kd'):
            if k in params:
                setattr(self, k, diag4(params[k], k))
        if 'bias_time_constant' in params:
            self.T_b = np.asarray(params['bias_time_constant'], dtype=float).reshape(4)

    def reset(self):
        self.b_hat = np.zeros(4)

    @property
    def estimates(self) -> np.ndarray:
        """b_hat in the current slots of Psi (tau_cN, tau_cE) and g_z (the heave bias)."""
        out = np.zeros(N_PSI)
        out[12], out[13], out[14] = self.b_hat[2], self.b_hat[0], self.b_hat[1]
        return out

    def compute(self, eta, nu, ref, dt: float) -> np.ndarray:
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        e = eta - np.asarray(ref[0], dtype=float)
        e[3] = wrap(e[3])
        JT = J(float(eta[3])).T
        tau = -JT @ (self.Kp @ e) - self.Kd @ nu - JT @ self.b_hat  # eq. 45
        if dt > 0.0:
            self.b_hat = self.b_hat + dt * (self.Kp @ e) / self.T_b
        self.last_e = e
        return tau
