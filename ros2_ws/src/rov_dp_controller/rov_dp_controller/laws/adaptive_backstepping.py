"""Robust adaptive backstepping DP law, Ohrem et al. (2022), Theorem 1.

    tau = -K2 e2_bar - e1 + Phi^T Psi_hat                                        (eq. 15)
    Psi_hat_dot = -Gamma Phi e2_bar                                              (eq. 16)
    Phi^T Psi = M nu_v_dot + D_l nu + D_n(nu) nu + g - J^T(psi) tau_c            (eq. 28)

with e1, nu_v, e2_bar from laws.base.backstepping_signals (eqs. 11, 13, 14, 17). The
derivations and the choice of the gains that are not the paper's: docs/theory.md, sections 1-6.

* ``discretization``: ``'implicit'`` (default) integrates eq. 16 over the sample with the
  velocity error's response solved implicitly (a 4x4 solve) and applies the new estimate at once,
  because forward Euler (``'euler'``, kept for comparison) destabilizes the lightly damped
  adaptation loop at 50-100 Hz.
* ``projection``: the smooth projection of rov_dp_controller.projection on the update (box
  ``psi_lo`` / ``psi_hi``, layer ``psi_eps``); it keeps Theorem 1's V_dot bound.
* ``anti_windup``: a DOF whose command was not delivered (:meth:`set_achieved`) does not adapt
  further into the undelivered direction (conditional integration per DOF of e2_bar).
* ``composite_gain`` kappa > 0: the composite update of Slotine & Li (1989), adding the
  filtered prediction error of the model to eq. 16 (implicit step); 0 = the paper's law.
* ``disturbance_model='extended'``: Theta = [tau_dN, b_X, b_Y] (``EXT_LABELS``), a constant yaw
  moment and body-fixed surge / sway force, adapted through the constant regressor ``PHI_EXT``
  (eqs. 15', 16'); Theorem 1 carries over with V4 = V3 + 1/2 Theta_tilde^T Gamma_x^-1
  Theta_tilde. Composite adaptation is skipped with it (its regressor lacks Theta).
  ``'paper'``: the 15 parameters, every computation the paper's, bit for bit.

The default step (implicit, with projection and anti-windup, either model) is one kernel
compiled by numba, ``_implicit_step`` (rov_msgs_py.jit; plain Python without numba), in the
order eqs. 11, 13, 14, 17, 28, 16 / 16', 15 / 15'. The numpy form (``_compute_numpy``) is its
reference (tests/unit/test_ab_kernel.py, 1e-12) and computes the Euler variant; the composite
step is numpy only.

Pure module: numpy, rov_msgs_py (contract, kinematics, jit) only.
"""

import math

import numpy as np

from rov_dp_controller.laws.base import (
    BacksteppingSignals,
    DpLaw,
    backstepping_signals,
    diag4,
)
from rov_dp_controller.projection import clamp_to_layer, project
from rov_msgs_py.contract import N_PSI
from rov_msgs_py.jit import njit
from rov_msgs_py.jit import wrap_angle as jit_wrap
from rov_msgs_py.kinematics import rot_z

#: indices (0-based) of the disturbance parameters g_z, tau_cN, tau_cE in Psi
DISTURBANCE_INDICES = (12, 13, 14)

#: default physical bounds of Psi (eq. 28 order): masses and damping positive, bounded current
PSI_LO_DEFAULT = [
    2.0,
    2.0,
    2.0,
    0.2,
    1.0,
    1.0,
    1.0,
    0.1,
    1.0,
    1.0,
    1.0,
    0.1,
    -500.0,
    -300.0,
    -300.0,
]
PSI_HI_DEFAULT = [
    2000.0,
    2000.0,
    3000.0,
    200.0,
    3000.0,
    3000.0,
    3000.0,
    300.0,
    5000.0,
    5000.0,
    5000.0,
    500.0,
    500.0,
    300.0,
    300.0,
]
PSI_EPS_DEFAULT = [1.0, 1.0, 1.0, 0.1, 0.5, 0.5, 0.5, 0.05, 0.5, 0.5, 0.5, 0.05, 5.0, 5.0, 5.0]
DISCRETIZATIONS = ('implicit', 'euler')
#: disturbance models: the paper's 15 parameters, or those plus Theta (module docstring)
DISTURBANCE_MODELS = ('paper', 'extended')
#: the extended disturbance parameters Theta: yaw moment (N m), body-fixed surge / sway force (N)
EXT_LABELS = ('tau_dN', 'b_X', 'b_Y')
N_EXT = len(EXT_LABELS)
#: Phi_x (3 x 4), constant: Phi_x^T Theta = -[b_X, b_Y, 0, tau_dN]
PHI_EXT = np.zeros((N_EXT, 4))
PHI_EXT[0, 3] = PHI_EXT[1, 0] = PHI_EXT[2, 1] = -1.0
GAMMA_EXT_DEFAULT = [0.1, 10.0, 10.0]
EXT_BOUND_DEFAULT = [30.0, 200.0, 200.0]
EXT_EPS_DEFAULT = [0.5, 5.0, 5.0]


def phi_matrix(nu, nu_v_dot, psi: float) -> np.ndarray:
    """Phi (15 x 4) of Appendix B / eq. 28 (columns u, v, w, r)."""
    nu = np.asarray(nu, dtype=float)
    nu_v_dot = np.asarray(nu_v_dot, dtype=float)
    Phi = np.zeros((N_PSI, 4))
    Phi[0:4, :] = np.diag(nu_v_dot)  # m11..m44
    Phi[4:8, :] = np.diag(nu)  # X_u..N_r
    Phi[8:12, :] = np.diag(np.abs(nu) * nu)  # X_|u|u..N_|r|r
    Phi[12, 2] = 1.0  # g_z
    # rows tau_cN, tau_cE of -J^T(psi) tau_c, u and v columns: -R_z(psi) on the N-E block
    Phi[13:15, 0:2] = -rot_z(psi)[:2, :2]
    return Phi


def default_gamma() -> np.ndarray:
    """Field-trial Gamma (Appendix B): 50 I except Gamma[4,4] = Gamma[8,8] = Gamma[12,12] = 0.5."""
    g = np.full(N_PSI, 50.0)
    g[[3, 7, 11]] = 0.5
    return g


def anti_windup_mask(e2_bar, tau_cmd, tau_ach, tol_abs=2.0, tol_rel=0.02) -> np.ndarray:
    """Per DOF: True where adaptation must stop, i.e. the command was not delivered
    (|cmd - ach| > tol_abs + tol_rel |cmd|) and e2_bar < 0 drives Phi^T Psi_hat further toward
    the undelivered excess (sign(cmd - ach)); -Gamma Phi e2 raises the command in DOF j when
    e2_j < 0."""
    e2 = np.asarray(e2_bar, dtype=float)
    d = np.asarray(tau_cmd, dtype=float) - np.asarray(tau_ach, dtype=float)
    short = np.abs(d) > tol_abs + tol_rel * np.abs(np.asarray(tau_cmd, dtype=float))
    return short & (e2 * d < 0.0)


@njit
def _project_step(theta, td, lo, hi, eps, dt):
    """theta + dt Proj(td) clamped to [lo - eps, hi + eps] (rov_dp_controller.projection:
    project then clamp_to_layer), in place."""
    for i in range(theta.shape[0]):
        v = td[i]
        e = max(eps[i], 1e-12)
        if v > 0.0 and math.isfinite(hi[i]):
            s_ = min(max((theta[i] - hi[i]) / e, 0.0), 1.0)
            v = v * (1.0 - s_)
        elif v < 0.0 and math.isfinite(lo[i]):
            s_ = min(max((lo[i] - theta[i]) / e, 0.0), 1.0)
            v = v * (1.0 - s_)
        x = theta[i] + dt * v
        theta[i] = min(max(x, lo[i] - eps[i]), hi[i] + eps[i])


@njit
def _implicit_step(
    eta, nu, eta_d, eta_d_dot, eta_d_ddot, K1, K2, G, psi_hat, lo, hi, eps, proj,
    aw_on, tau_cmd, tau_ach, gx, theta_hat, ext_lo, ext_hi, ext_eps, ext, dt, sig, Phi, aw, tau,
):  # fmt: skip
    """One step of the default law (module docstring): signals into sig (7 x 4: e1, e1_dot,
    nu_d, nu_d_dot, nu_v, nu_v_dot, e2_bar), Phi (15 x 4), the anti-windup mask into aw, the
    new estimates into psi_hat / theta_hat (dt > 0), the wrench of eq. 15 / 15' into tau."""
    psi, r = eta[3], nu[3]
    c, s = math.cos(psi), math.sin(psi)
    # eq. 11: e1 = J^T(psi) (eta - eta_d), heading wrapped; nu_d = J^T eta_d_dot
    d0, d1, d2, d3 = eta[0] - eta_d[0], eta[1] - eta_d[1], eta[2] - eta_d[2], eta[3] - eta_d[3]
    d3 = jit_wrap(d3)
    e1 = sig[0]
    e1[0], e1[1], e1[2], e1[3] = c * d0 + s * d1, -s * d0 + c * d1, d2, d3
    nud = sig[2]
    a0, a1 = eta_d_dot[0], eta_d_dot[1]
    nud[0], nud[1], nud[2], nud[3] = c * a0 + s * a1, -s * a0 + c * a1, eta_d_dot[2], eta_d_dot[3]
    # nu_d_dot = J^T eta_d_ddot - S(r) nu_d
    nudd = sig[3]
    b0, b1 = eta_d_ddot[0], eta_d_ddot[1]
    nudd[0] = (c * b0 + s * b1) - (-r * nud[1])
    nudd[1] = (-s * b0 + c * b1) - (r * nud[0])
    nudd[2], nudd[3] = eta_d_ddot[2] - 0.0, eta_d_ddot[3] - 0.0
    # eq. 17: e1_dot = (nu - nu_d) - S(r) e1
    e1d = sig[1]
    e1d[0] = (nu[0] - nud[0]) - (-r * e1[1])
    e1d[1] = (nu[1] - nud[1]) - (r * e1[0])
    e1d[2] = (nu[2] - nud[2]) - 0.0
    e1d[3] = (nu[3] - nud[3]) - 0.0
    # eq. 13: nu_v = nu_d - K1 e1 and its derivative; eq. 14: e2_bar = nu - nu_v
    nuv, nuvd, e2b = sig[4], sig[5], sig[6]
    for i in range(4):
        k_e1 = 0.0
        k_e1d = 0.0
        for j in range(4):
            k_e1 += K1[i, j] * e1[j]
            k_e1d += K1[i, j] * e1d[j]
        nuv[i] = nud[i] - k_e1
        nuvd[i] = nudd[i] - k_e1d
        e2b[i] = nu[i] - nuv[i]
    # eq. 28: Phi (15 x 4)
    Phi[:, :] = 0.0
    for i in range(4):
        Phi[i, i] = nuvd[i]
        Phi[4 + i, i] = nu[i]
        Phi[8 + i, i] = abs(nu[i]) * nu[i]
    Phi[12, 2] = 1.0
    Phi[13, 0], Phi[13, 1], Phi[14, 0], Phi[14, 1] = -c, s, -s, -c
    n = psi_hat.shape[0]
    if dt > 0.0:
        # anti-windup (anti_windup_mask): no adaptation in a DOF whose command was cut
        e2 = np.empty(4)
        for i in range(4):
            e2[i] = e2b[i]
            aw[i] = False
            if aw_on:
                d = tau_cmd[i] - tau_ach[i]
                if abs(d) > 2.0 + 0.02 * abs(tau_cmd[i]) and e2b[i] * d < 0.0:
                    aw[i] = True
                    e2[i] = 0.0
        # GPhi = Gamma Phi (15 x 4), PGP = Phi^T Gamma Phi (+ Phi_x^T Gamma_x Phi_x)
        GPhi = np.zeros((n, 4))
        for i in range(n):
            for k in range(n):
                g = G[i, k]
                if g != 0.0:
                    for j in range(4):
                        GPhi[i, j] += g * Phi[k, j]
        A = np.zeros((4, 4))
        for i in range(4):
            for j in range(4):
                acc = 0.0
                for k in range(n):
                    acc += Phi[k, i] * GPhi[k, j]
                A[i, j] = acc
        if ext:  # Phi_x^T Gamma_x Phi_x: gx[0] at (r, r), gx[1] at (u, u), gx[2] at (v, v)
            A[3, 3] += gx[0]
            A[0, 0] += gx[1]
            A[1, 1] += gx[2]
        # (I + dt^2 / 2 M_hat^-1 PGP) e2_m = e2, M_hat = max(psi_hat[0:4], psi_lo[0:4], 1)
        for i in range(4):
            m = max(psi_hat[i], max(lo[i], 1.0))
            for j in range(4):
                A[i, j] = (1.0 if i == j else 0.0) + 0.5 * dt * dt * A[i, j] / m
        e2m = np.linalg.solve(A, e2)
        # eq. 16: Psi_hat_dot = -Gamma Phi e2_m (through the projection when enabled)
        pd = np.empty(n)
        for i in range(n):
            acc = 0.0
            for j in range(4):
                acc += GPhi[i, j] * e2m[j]
            pd[i] = -acc
        if proj:
            _project_step(psi_hat, pd, lo, hi, eps, dt)
        else:
            for i in range(n):
                psi_hat[i] = psi_hat[i] + dt * pd[i]
        if ext:  # eq. 16': Theta_hat_dot = -Gamma_x Phi_x e2_m = Gamma_x [e2_r, e2_u, e2_v]
            xd = np.empty(3)
            xd[0], xd[1], xd[2] = gx[0] * e2m[3], gx[1] * e2m[0], gx[2] * e2m[1]
            if proj:
                _project_step(theta_hat, xd, ext_lo, ext_hi, ext_eps, dt)
            else:
                for i in range(3):
                    theta_hat[i] = theta_hat[i] + dt * xd[i]
    # eq. 15 (15'): tau = -K2 e2_bar - e1 + Phi^T Psi_hat (+ Phi_x^T Theta_hat), new estimates
    for i in range(4):
        k2e = 0.0
        for j in range(4):
            k2e += K2[i, j] * e2b[j]
        ff = 0.0
        for k in range(n):
            ff += Phi[k, i] * psi_hat[k]
        tau[i] = (-k2e - e1[i]) + ff
    if ext:
        tau[3] -= theta_hat[0]
        tau[0] -= theta_hat[1]
        tau[1] -= theta_hat[2]


def warm_up():
    """Compile (or load from numba's cache) the law's kernel now, on a throwaway law: a node
    calls this while it starts, so that the first control step on the running graph does not
    stall for the JIT."""
    law = AdaptiveBacksteppingLaw(disturbance_model='extended')
    law.set_achieved(np.zeros(4), np.zeros(4))
    z = np.zeros(4)
    law.compute(np.array([0.0, 0.0, 1.0, 0.0]), z, (z, z, z), 0.02)


_F8 = np.dtype(np.float64)


def _f8(a):
    """np.asarray(a, dtype=float64), without the call for a float64 array."""
    return a if type(a) is np.ndarray and a.dtype == _F8 else np.asarray(a, dtype=np.float64)


def _fresh(a):
    """np.array(a, dtype=float64): a new float64 array."""
    return a.copy() if type(a) is np.ndarray and a.dtype == _F8 else np.array(a, dtype=np.float64)


class FixedModelFeedforward:
    """A fixed nominal-model feedforward Phi^T Psi_0 (eq. 28 with Psi_0 = psi_hat_initial, no
    adaptation), shared by the non-adaptive laws; zeros (the default) = no model."""

    Psi_0 = np.zeros(N_PSI)

    def _set_psi_0(self, psi_hat_initial):
        self.Psi_0 = (
            np.zeros(N_PSI)
            if psi_hat_initial is None
            else np.asarray(psi_hat_initial, dtype=float).reshape(N_PSI).copy()
        )

    def _configure_psi_0(self, params: dict):
        if 'psi_hat_initial' in params:
            self._set_psi_0(params['psi_hat_initial'])

    @property
    def estimates(self) -> np.ndarray:
        return self.Psi_0.copy()

    def _feedforward(self, nu, nu_v_dot, psi: float) -> np.ndarray:
        if not np.any(self.Psi_0):
            return np.zeros(4)
        return phi_matrix(nu, nu_v_dot, float(psi)).T @ self.Psi_0


class AdaptiveBacksteppingLaw(DpLaw):
    """Theorem 1. Gains: K1, K2 (4 diagonal or 4x4), gamma (15 diagonal or 15x15),
    psi_hat_initial (15). Defaults: the paper's field-trial gains."""

    name = 'adaptive-backstepping'

    def __init__(
        self,
        K1=(0.5, 0.5, 0.5, 10.0),
        K2=(30.0, 30.0, 30.0, 0.5),
        gamma=None,
        psi_hat_initial=None,
        discretization='implicit',
        projection=True,
        psi_lo=None,
        psi_hi=None,
        psi_eps=None,
        anti_windup=True,
        composite_gain=0.0,
        composite_filter_s=0.5,
        disturbance_model='paper',
        gamma_ext=None,
        ext_bound=None,
        ext_eps=None,
    ):
        self.K1 = diag4(K1, 'K1')
        self.K2 = diag4(K2, 'K2')
        self.Gamma = self._gamma_matrix(default_gamma() if gamma is None else gamma)
        #: True: the estimates are held (eq. 16 not integrated), e.g. while the velocity
        #: estimate is dead-reckoned without the DVL (controller_node freeze_adaptation_*)
        self.adaptation_frozen = False
        # None, or a 0 / 1 weight per Psi entry: the entries with 0 hold this step (the
        # supervisor's flying modes hold the model entries M, D_l, D_n while the reference moves)
        self.adaptation_mask = None
        self.Psi_hat_0 = (
            np.zeros(N_PSI)
            if psi_hat_initial is None
            else np.asarray(psi_hat_initial, dtype=float).reshape(N_PSI).copy()
        )
        self.discretization = discretization
        if discretization not in DISCRETIZATIONS:
            raise ValueError(f'discretization must be one of {DISCRETIZATIONS}')
        self.projection = bool(projection)
        self.psi_lo = np.asarray(PSI_LO_DEFAULT if psi_lo is None else psi_lo, dtype=float)
        self.psi_hi = np.asarray(PSI_HI_DEFAULT if psi_hi is None else psi_hi, dtype=float)
        self.psi_eps = np.asarray(PSI_EPS_DEFAULT if psi_eps is None else psi_eps, dtype=float)
        self.anti_windup = bool(anti_windup)
        self.composite_gain = float(composite_gain)
        self.composite_filter_s = float(composite_filter_s)
        self.disturbance_model = disturbance_model
        self.Gamma_x = self._gamma_ext(GAMMA_EXT_DEFAULT if gamma_ext is None else gamma_ext)
        self.ext_bound = self._ext_vec(EXT_BOUND_DEFAULT if ext_bound is None else ext_bound)
        self.ext_eps = self._ext_vec(EXT_EPS_DEFAULT if ext_eps is None else ext_eps)
        self._check_composite()
        self._achieved = None  # (tau commanded, tau achieved) of the previous step
        self.reset()
        self.aw_active = np.zeros(4, dtype=bool)
        self._aw_buf = np.zeros(4, dtype=np.bool_)
        self._gx_cache = self._ext_lo_cache = None  # (_gx_diag, _ext_lo)
        self._zeros4 = np.zeros(4)
        self.last = None  # BacksteppingSignals of the last compute (diagnostics)
        self.last_Phi = None

    def _gamma_matrix(self, gamma) -> np.ndarray:
        g = np.asarray(gamma, dtype=float)
        G = np.diag(g) if g.shape == (N_PSI,) else g.reshape(N_PSI, N_PSI)
        if np.any(np.diag(G) < 0):
            raise ValueError('Gamma must be positive semi-definite')
        return G

    @staticmethod
    def _gamma_ext(gamma) -> np.ndarray:
        g = np.asarray(gamma, dtype=float).reshape(N_EXT)
        if np.any(g < 0) or not np.all(np.isfinite(g)):
            raise ValueError('gamma_ext must be 3 finite values >= 0')
        return np.diag(g)

    @staticmethod
    def _ext_vec(x) -> np.ndarray:
        v = np.asarray(x, dtype=float).reshape(N_EXT)
        if np.any(v <= 0) or not np.all(np.isfinite(v)):
            raise ValueError('ext_bound and ext_eps must be 3 positive finite values')
        return v

    @property
    def extended(self) -> bool:
        return self.disturbance_model == 'extended'

    def configure(self, params: dict):
        if 'disturbance_model' in params:
            if params['disturbance_model'] not in DISTURBANCE_MODELS:
                raise ValueError(f'disturbance_model must be one of {DISTURBANCE_MODELS}')
            self.disturbance_model = params['disturbance_model']
        if 'gamma_ext' in params:
            self.Gamma_x = self._gamma_ext(params['gamma_ext'])
        for k in ('ext_bound', 'ext_eps'):
            if k in params:
                setattr(self, k, self._ext_vec(params[k]))
        if 'K1' in params:
            self.K1 = diag4(params['K1'], 'K1')
        if 'K2' in params:
            self.K2 = diag4(params['K2'], 'K2')
        if 'gamma' in params:
            self.Gamma = self._gamma_matrix(params['gamma'])
        if 'psi_hat_initial' in params:
            self.Psi_hat_0 = np.asarray(params['psi_hat_initial'], dtype=float).reshape(N_PSI)
        for k in ('psi_lo', 'psi_hi', 'psi_eps'):
            if k in params:
                setattr(self, k, np.asarray(params[k], dtype=float).reshape(N_PSI))
        for k in ('projection', 'anti_windup'):
            if k in params:
                setattr(self, k, bool(params[k]))
        for k in ('composite_gain', 'composite_filter_s'):
            if k in params:
                setattr(self, k, float(params[k]))
        self._check_composite()
        if 'discretization' in params:
            if params['discretization'] not in DISCRETIZATIONS:
                raise ValueError(f'discretization must be one of {DISCRETIZATIONS}')
            self.discretization = params['discretization']
        box = ('psi_lo', 'psi_hi', 'projection', 'ext_bound')
        if self.projection and any(k in params for k in box):
            self.clamp_estimates()

    def clamp_estimates(self):
        """Estimates into the projection box: Psi_hat into [psi_lo, psi_hi], Theta_hat into
        [-ext_bound, ext_bound] (after a change of the box or of ``projection``: the projection
        keeps an estimate that starts inside the box within its boundary layer, Lemma E.1; one
        left outside by a narrower box would otherwise only creep back at the adaptation rate).
        The prior itself (Psi_hat = psi_hat_initial before the first step, e.g. zero masses
        below psi_lo) is left to the first step (docs/theory.md, section 3)."""
        if self.last is None:
            return  # no step since the reset: the estimates are the prior
        self.Psi_hat = np.minimum(np.maximum(self.Psi_hat, self.psi_lo), self.psi_hi)
        self.Theta_hat = np.clip(self.Theta_hat, -self.ext_bound, self.ext_bound)

    def _check_composite(self):
        if self.disturbance_model not in DISTURBANCE_MODELS:
            raise ValueError(f'disturbance_model must be one of {DISTURBANCE_MODELS}')
        if not (self.composite_gain >= 0.0 and math.isfinite(self.composite_gain)):
            raise ValueError('composite_gain must be >= 0')
        if not (self.composite_filter_s >= 0.0 and math.isfinite(self.composite_filter_s)):
            raise ValueError('composite_filter_s must be >= 0')

    def reset(self):
        self.Psi_hat = self.Psi_hat_0.copy()
        self.Theta_hat = np.zeros(N_EXT)
        self._achieved = None
        self.last = None
        self._comp_prev = None  # (nu, psi) of the previous step
        self._Wf = np.zeros((N_PSI, 4))
        self._tau_f = np.zeros(4)
        self.prediction_error = None

    @property
    def estimates(self) -> np.ndarray:
        return self.Psi_hat.copy()

    @property
    def extended_estimates(self) -> np.ndarray:
        """Theta_hat = [tau_dN, b_X, b_Y] of the extended model (zeros in paper mode)."""
        return self.Theta_hat.copy()

    def set_achieved(self, tau_cmd, tau_ach):
        """The previous command and what the allocator delivered of it (anti-windup input)."""
        if tau_cmd is None or tau_ach is None:
            self._achieved = None
        else:
            self._achieved = (np.asarray(tau_cmd, dtype=float), np.asarray(tau_ach, dtype=float))

    def _e2_for_adaptation(self, e2):
        self.aw_active = np.zeros(4, dtype=bool)
        if self.anti_windup and self._achieved is not None:
            self.aw_active = anti_windup_mask(e2, *self._achieved)
            if np.any(self.aw_active):
                e2 = np.where(self.aw_active, 0.0, e2)
        return e2

    def _composite_step(self, nu, psi: float, dt: float):
        """The prediction-error term of the composite update (see the module docstring)."""
        prev, self._comp_prev = self._comp_prev, (np.array(nu, dtype=float), float(psi))
        if prev is None or self._achieved is None or dt <= 0.0:
            return
        nu0, psi0 = prev
        nu1 = self._comp_prev[0]
        W = 0.5 * (phi_matrix(nu0, np.zeros(4), psi0) + phi_matrix(nu1, np.zeros(4), psi))
        W[0:4, :] = np.diag((nu1 - nu0) / dt)
        tau = self._achieved[1]
        a = math.exp(-dt / self.composite_filter_s) if self.composite_filter_s > 0.0 else 0.0
        self._Wf = a * self._Wf + (1.0 - a) * W
        self._tau_f = a * self._tau_f + (1.0 - a) * tau
        Wf, G = self._Wf, self.Gamma
        WGW = Wf.T @ G @ Wf
        m2 = 1.0 + float(np.trace(WGW))
        eps = Wf.T @ self.Psi_hat - self._tau_f
        self.prediction_error = eps
        k = self.composite_gain
        eps_m = np.linalg.solve(np.eye(4) + dt * k * WGW / m2, eps)
        self._integrate(-k * (G @ (Wf @ eps_m)) / m2, dt)

    def compute(self, eta, nu, ref, dt: float) -> np.ndarray:
        if self.composite_gain > 0.0 and not self.extended:  # (its update held when frozen)
            self._composite_step(nu, float(eta[3]), dt)
        if self.discretization == 'implicit':
            return self._compute_kernel(eta, nu, ref, dt)
        return self._compute_numpy(eta, nu, ref, dt)

    def _gx_diag(self) -> np.ndarray:
        """diag(Gamma_x) for the kernel (which only reads it), cached per Gamma_x array."""
        c = self._gx_cache
        if c is None or c[0] is not self.Gamma_x:
            c = self._gx_cache = (self.Gamma_x, np.diag(self.Gamma_x).copy())
        return c[1]

    def _ext_lo(self) -> np.ndarray:
        """-ext_bound for the kernel (which only reads it), cached per ext_bound array."""
        c = self._ext_lo_cache
        if c is None or c[0] is not self.ext_bound:
            c = self._ext_lo_cache = (self.ext_bound, -self.ext_bound)
        return c[1]

    def _compute_kernel(self, eta, nu, ref, dt: float) -> np.ndarray:
        """The implicit step through ``_implicit_step`` (module docstring)."""
        f8 = np.float64
        eta_d, eta_d_dot, eta_d_ddot = ref
        sig, Phi, aw, tau = np.empty((7, 4)), np.empty((N_PSI, 4)), self._aw_buf, np.empty(4)
        aw_on = self.anti_windup and self._achieved is not None
        cmd, ach = self._achieved if aw_on else (self._zeros4, self._zeros4)
        if self.adaptation_frozen:  # no update of the estimates this step (eq. 16 held)
            G, Gx = np.zeros_like(self.Gamma), np.zeros(self.Gamma_x.shape[0])
        elif self.adaptation_mask is not None:  # the masked entries held (eq. 16 for the rest)
            m = np.asarray(self.adaptation_mask, dtype=f8)
            G, Gx = self.Gamma * np.outer(m, m), np.zeros(self.Gamma_x.shape[0])
        else:
            G, Gx = self.Gamma, self._gx_diag()
        self.Psi_hat = _fresh(self.Psi_hat)  # a fresh array: callers keep old ones
        self.Theta_hat = _fresh(self.Theta_hat)
        _implicit_step(
            _f8(eta), _f8(nu), _f8(eta_d), _f8(eta_d_dot), _f8(eta_d_ddot),
            self.K1, self.K2, G, self.Psi_hat, self.psi_lo, self.psi_hi,
            self.psi_eps, self.projection, aw_on, cmd, ach, Gx,
            self.Theta_hat, self._ext_lo(), self.ext_bound, self.ext_eps, self.extended,
            float(dt), sig, Phi, aw, tau,
        )  # fmt: skip
        if dt > 0.0:
            self.aw_active = aw.copy()
        self.last, self.last_Phi = BacksteppingSignals(*sig), Phi
        return tau

    def _compute_numpy(self, eta, nu, ref, dt: float) -> np.ndarray:
        """The numpy form of the law (the Euler variant; the reference of the kernel)."""
        sig = backstepping_signals(eta, nu, ref, self.K1)
        Phi = phi_matrix(nu, sig.nu_v_dot, float(eta[3]))
        if self.extended:
            tau = self._compute_extended(sig, Phi, dt)
        elif self.discretization == 'euler':
            tau = -self.K2 @ sig.e2_bar - sig.e1 + Phi.T @ self.Psi_hat  # eq. 15
            if dt > 0.0:
                e2 = self._e2_for_adaptation(sig.e2_bar)
                self._integrate(-self.Gamma @ Phi @ e2, dt)  # eq. 16
        else:
            if dt > 0.0:
                e2 = self._e2_for_adaptation(sig.e2_bar)
                m_hat = np.maximum(self.Psi_hat[0:4], np.maximum(self.psi_lo[0:4], 1.0))
                A = np.eye(4) + 0.5 * dt * dt * (Phi.T @ self.Gamma @ Phi) / m_hat[:, None]
                e2_m = np.linalg.solve(A, e2)
                self._integrate(-self.Gamma @ Phi @ e2_m, dt)  # eq. 16
            tau = -self.K2 @ sig.e2_bar - sig.e1 + Phi.T @ self.Psi_hat  # eq. 15
        self.last, self.last_Phi = sig, Phi
        return tau

    def _compute_extended(self, sig, Phi, dt: float) -> np.ndarray:
        """Eqs. 15' and 16' (module docstring), the same discretizations as the paper mode."""
        Phx, Gx = PHI_EXT, self.Gamma_x
        if self.discretization == 'euler':
            tau = -self.K2 @ sig.e2_bar - sig.e1 + Phi.T @ self.Psi_hat + Phx.T @ self.Theta_hat
            if dt > 0.0:
                e2 = self._e2_for_adaptation(sig.e2_bar)
                self._integrate(-self.Gamma @ Phi @ e2, dt)
                self._integrate_ext(-Gx @ Phx @ e2, dt)
            return tau
        if dt > 0.0:
            e2 = self._e2_for_adaptation(sig.e2_bar)
            m_hat = np.maximum(self.Psi_hat[0:4], np.maximum(self.psi_lo[0:4], 1.0))
            PGP = Phi.T @ self.Gamma @ Phi + Phx.T @ Gx @ Phx
            A = np.eye(4) + 0.5 * dt * dt * PGP / m_hat[:, None]
            e2_m = np.linalg.solve(A, e2)
            self._integrate(-self.Gamma @ Phi @ e2_m, dt)  # eq. 16'
            self._integrate_ext(-Gx @ Phx @ e2_m, dt)
        return -self.K2 @ sig.e2_bar - sig.e1 + Phi.T @ self.Psi_hat + Phx.T @ self.Theta_hat

    def _integrate_ext(self, Theta_hat_dot: np.ndarray, dt: float):
        """One step of the Theta update of eq. 16', through the projection when enabled."""
        if self.adaptation_frozen:
            return
        if self.projection:
            lo, hi = -self.ext_bound, self.ext_bound
            Theta_hat_dot = project(self.Theta_hat, Theta_hat_dot, lo, hi, self.ext_eps)
            self.Theta_hat = clamp_to_layer(
                self.Theta_hat + dt * Theta_hat_dot, lo, hi, self.ext_eps
            )
        else:
            self.Theta_hat = self.Theta_hat + dt * Theta_hat_dot

    def _integrate(self, Psi_hat_dot: np.ndarray, dt: float):
        """One step of eq. 16, through the projection when enabled."""
        if self.adaptation_frozen:
            return
        if self.projection:
            Psi_hat_dot = project(self.Psi_hat, Psi_hat_dot, self.psi_lo, self.psi_hi, self.psi_eps)
            self.Psi_hat = clamp_to_layer(
                self.Psi_hat + dt * Psi_hat_dot, self.psi_lo, self.psi_hi, self.psi_eps
            )
            # an estimate that starts outside (Psi_hat = 0 below a mass bound) is moved to
            # the layer edge lo - eps at the first step and may then only move inward
        else:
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
