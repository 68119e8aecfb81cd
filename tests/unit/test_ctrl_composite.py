"""Composite adaptation (laws/adaptive_backstepping.py, composite_gain > 0): the prediction-error
term against hand-computed values, a correct estimate is a fixed point, and convergence under PE."""

import math

import numpy as np
import pytest

from rov_bringup.mission import APPENDIX_A_PSI
from rov_dp_controller.laws import make_law
from rov_dp_controller.laws.adaptive_backstepping import phi_matrix

TRUE = np.array(APPENDIX_A_PSI)
HOLD = (np.array([0.0, 0.0, 5.0, 0.0]), np.zeros(4), np.zeros(4))


def law(**kw):
    p = dict(
        K1=[0.5] * 4,
        K2=[30.0] * 4,
        gamma=[10.0] * 15,
        projection=False,
        anti_windup=False,
        composite_gain=2.0,
        composite_filter_s=0.0,
    )
    p.update(kw)
    return make_law('adaptive-backstepping', p)


def test_default_is_the_papers_gradient_law():
    a = make_law('adaptive-backstepping', {})
    assert a.composite_gain == 0.0
    with pytest.raises(ValueError):
        law(composite_gain=-1.0)


def test_one_composite_step_by_hand():
    dt = 0.02
    L = law(gamma=[10.0] * 15, K2=[0.0] * 4, K1=[0.0] * 4)
    eta = np.array([0.0, 0.0, 5.0, 0.3])
    nu0 = np.array([0.1, -0.05, 0.02, 0.01])
    nu1 = np.array([0.12, -0.04, 0.01, 0.015])
    tau_prev = np.array([20.0, -10.0, 90.0, 1.0])
    # first call only stores nu0 (no interval yet); eta_d = eta so e1 = 0, and with K1 = K2 = 0
    # and nu_d = 0, e2_bar = nu: the gradient part is -Gamma Phi nu dt
    L.compute(eta, nu0, (eta, np.zeros(4), np.zeros(4)), 0.0)
    L.set_achieved(tau_prev, tau_prev)
    psi0 = L.estimates.copy()
    # hand computation of the composite step (filter off: W_f = W)
    W = 0.5 * (phi_matrix(nu0, np.zeros(4), 0.3) + phi_matrix(nu1, np.zeros(4), 0.3))
    for i in range(4):
        W[i, :] = 0.0
        W[i, i] = (nu1[i] - nu0[i]) / dt
    G = 10.0 * np.eye(15)
    m2 = 1.0 + np.trace(W.T @ G @ W)
    eps = W.T @ psi0 - tau_prev
    eps_m = np.linalg.solve(np.eye(4) + dt * 2.0 * W.T @ G @ W / m2, eps)
    psi_c = psi0 - dt * 2.0 * G @ W @ eps_m / m2
    # then the implicit gradient step of eq. 16 on top (same as composite_gain 0 from psi_c)
    ref = (eta, np.zeros(4), np.zeros(4))
    L.compute(eta, nu1, ref, dt)
    L0 = law(
        composite_gain=0.0, gamma=[10.0] * 15, K2=[0.0] * 4, K1=[0.0] * 4, psi_hat_initial=psi_c
    )
    L0.compute(eta, nu1, ref, dt)
    np.testing.assert_allclose(L.estimates, L0.estimates, rtol=1e-12, atol=1e-12)
    assert not np.allclose(L.estimates, psi0)


def _plant_4dof(psi, nu, tau, dt, sub=20):
    """The paper's 4-DOF model with Psi = TRUE (no Coriolis), tau held over dt."""
    M, Dl, Dn = psi[0:4], psi[4:8], psi[8:12]
    h = dt / sub
    for _ in range(sub):
        g = np.array([0.0, 0.0, psi[12], 0.0])
        nu = nu + h * (tau - Dl * nu - Dn * np.abs(nu) * nu - g) / M
    return nu


@pytest.mark.parametrize('filt', [0.0, 0.5])
def test_correct_estimate_is_a_fixed_point(filt):
    # heading 0 and no current: the true model explains every interval, eps ~ 0
    dt = 0.02
    psi = TRUE.copy()
    psi[13:] = 0.0
    L = law(psi_hat_initial=psi, gamma=[0.0] * 15, composite_gain=5.0, composite_filter_s=filt)
    nu = np.zeros(4)
    tau_prev = np.zeros(4)
    for k in range(300):
        tau = np.array(
            [
                30 * math.sin(0.5 * k * dt),
                20 * math.cos(0.3 * k * dt),
                98.1 + 10 * math.sin(0.7 * k * dt),
                2 * math.sin(k * dt),
            ]
        )
        if k:
            L.set_achieved(tau_prev, tau_prev)
        L.compute(np.array([0.0, 0.0, 5.0, 0.0]), nu, HOLD, dt if k else 0.0)
        nu = _plant_4dof(psi, nu, tau, dt)
        tau_prev = tau
    # Gamma = 0 so nothing may move; and with a Gamma the prediction error is tiny
    np.testing.assert_allclose(L.estimates, psi)
    assert np.max(np.abs(L.prediction_error)) < 0.5  # N, interval-mean quadrature


def test_composite_learns_from_excitation_alone():
    # open-loop excitation and no tracking error (eta_d = eta, nu_d = nu: e2_bar = 0, so the
    # gradient part is idle): the composite term alone shrinks the prediction error and moves
    # the estimates from 50 % off toward the truth
    dt = 0.02
    psi = TRUE.copy()
    psi[13:] = 0.0
    start = psi * 0.5
    start[12:] = 0.0
    L = law(
        psi_hat_initial=start,
        gamma=[1000.0] * 15,
        composite_gain=5.0,
        composite_filter_s=0.5,
        K1=[0.0] * 4,
        K2=[0.0] * 4,
    )
    nu = np.zeros(4)
    tau_prev = np.zeros(4)
    eps = []
    eta = np.array([0.0, 0.0, 5.0, 0.0])
    for k in range(int(200 / dt)):
        t = k * dt
        tau = np.array(
            [
                60 * math.sin(0.5 * t) + 30 * math.sin(1.7 * t),
                40 * math.cos(0.3 * t) + 20 * math.sin(2.1 * t),
                98.1 + 30 * math.sin(0.7 * t),
                3 * math.sin(t) + 2 * math.sin(2.3 * t),
            ]
        )
        if k:
            L.set_achieved(tau_prev, tau_prev)
        L.compute(eta, nu, (eta, nu.copy(), np.zeros(4)), dt if k else 0.0)
        if L.prediction_error is not None:
            eps.append(np.abs(L.prediction_error))
        nu = _plant_4dof(psi, nu, tau, dt)
        tau_prev = tau
    eps = np.array(eps)
    assert np.mean(eps[-1000:]) < 0.5 * np.mean(eps[:100])  # last 20 s vs the first 2 s
    err0 = np.abs(start[:13] - psi[:13]) / psi[:13]
    err = np.abs(L.estimates[:13] - psi[:13]) / psi[:13]
    assert np.mean(err) < 0.75 * np.mean(err0), err
