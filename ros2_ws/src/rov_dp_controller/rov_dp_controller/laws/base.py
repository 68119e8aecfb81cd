"""Common interface of the DP control laws and the backstepping error signals of Theorem 1.

Conventions: eta = [N, E, D, psi] (NED), nu = [u, v, w, r] (BODY), tau = [X, Y, Z, N] (BODY);
ref = (eta_d, eta_d_dot, eta_d_ddot) from the reference model, in NED.

J(psi) (paper eq. 1) and the heading wrap come from rov_msgs_py.kinematics, the size of Psi
from the contract. Pure module: numpy and rov_msgs_py only.
"""

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from rov_msgs_py.contract import N_PSI
from rov_msgs_py.kinematics import J
from rov_msgs_py.kinematics import wrap_angle as wrap


def S(r: float) -> np.ndarray:
    """S(r) of eq. 9 on the N-E block, padded to 4x4 (zero row/column for D and psi)."""
    return np.array(
        [[0.0, -r, 0.0, 0.0], [r, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]
    )


@dataclass
class BacksteppingSignals:
    e1: np.ndarray
    e1_dot: np.ndarray
    nu_d: np.ndarray
    nu_d_dot: np.ndarray
    nu_v: np.ndarray
    nu_v_dot: np.ndarray
    e2_bar: np.ndarray


def backstepping_signals(eta, nu, ref, K1) -> BacksteppingSignals:
    """The error signals of Sec. 3.2 (eqs. 11, 13, 14, 17) for the gains K1 (4x4)."""
    eta = np.asarray(eta, dtype=float)
    nu = np.asarray(nu, dtype=float)
    eta_d, eta_d_dot, eta_d_ddot = (np.asarray(x, dtype=float) for x in ref)
    psi, r = float(eta[3]), float(nu[3])
    JT = J(psi).T
    Sr = S(r)
    d_eta = eta - eta_d
    d_eta[3] = wrap(d_eta[3])
    e1 = JT @ d_eta  # eq. 11 (heading wrapped)
    nu_d = JT @ eta_d_dot  # reference velocity in BODY
    nu_d_dot = JT @ eta_d_ddot - Sr @ (JT @ eta_d_dot)
    e1_dot = (nu - nu_d) - Sr @ e1  # eq. 17
    nu_v = nu_d - K1 @ e1  # eq. 13
    nu_v_dot = nu_d_dot - K1 @ e1_dot  # eq. 13, differentiated
    e2_bar = nu - nu_v  # eq. 14
    return BacksteppingSignals(e1, e1_dot, nu_d, nu_d_dot, nu_v, nu_v_dot, e2_bar)


def diag4(x, name='gain') -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape == (4,):
        return np.diag(a)
    if a.shape == (4, 4):
        return a
    raise ValueError(f'{name} must be 4 diagonal values or a 4x4 matrix')


class DpLaw(ABC):
    """A DP control law: compute(eta, nu, ref, dt) -> tau; internal states advance by dt.

    dt = 0 evaluates the law without integrating (first step after engage / restart)."""

    name = 'base'

    @abstractmethod
    def compute(self, eta, nu, ref, dt: float) -> np.ndarray: ...

    @abstractmethod
    def reset(self):
        """Reset the internal states (estimates, integrators) to their initial values."""

    def configure(self, params: dict):  # noqa: B027 (an optional hook: the default keeps all)
        """Update gains at run time without resetting the states (keys the law knows)."""

    @property
    def estimates(self) -> np.ndarray:
        """The 15 adaptive parameters (eq. 28 order), or the model feedforward the law uses."""
        return np.zeros(N_PSI)
