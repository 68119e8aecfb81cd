"""Unit tests of the adaptive backstepping law (Ohrem et al. 2022, Theorem 1) on real numpy."""

import math

import numpy as np
import pytest

from rov_dp_controller.laws import (
    AdaptiveBacksteppingLaw,
    DisturbanceAdaptiveLaw,
    IntegralBacksteppingLaw,
    make_law,
    phi_matrix,
)
from rov_dp_controller.laws.base import backstepping_signals
from rov_dp_controller.reference_model import ReferenceModel
from rov_msgs_py.kinematics import J
from rov_msgs_py.vehicle import load_vehicle

VEH = load_vehicle()
TAU_C = np.array([50.0, 50.0, 0.0, 0.0])


def model_rhs(nu_dot, nu, psi, tau_c=TAU_C):
    """M nu_dot + D_l nu + D_n(nu) nu + g - J^T tau_c (eq. 28 right-hand side)."""
    return VEH.M * nu_dot + VEH.D_l * nu + VEH.D_n * np.abs(nu) * nu + VEH.g - J(psi).T @ tau_c


def test_phi_times_true_psi_equals_model():
    rng = np.random.default_rng(1)
    psi_true = VEH.psi_true((50.0, 50.0))
    for _ in range(50):
        nu = rng.normal(size=4)
        nu_v_dot = rng.normal(size=4)
        psi = rng.uniform(-math.pi, math.pi)
        Phi = phi_matrix(nu, nu_v_dot, psi)
        assert Phi.shape == (15, 4)
        np.testing.assert_allclose(Phi.T @ psi_true, model_rhs(nu_v_dot, nu, psi), atol=1e-9)


def test_hand_computed_tau():
    # state: at N=1 m, psi = 0, at rest; reference at origin, at rest; Psi_hat = 0
    K1 = [0.5, 0.5, 0.5, 10.0]
    K2 = [30.0, 30.0, 30.0, 0.5]
    law = AdaptiveBacksteppingLaw(K1=K1, K2=K2, psi_hat_initial=np.zeros(15))
    ref = (np.zeros(4), np.zeros(4), np.zeros(4))
    tau = law.compute([1.0, 0.0, 0.0, 0.0], np.zeros(4), ref, 0.0)
    # e1 = [1,0,0,0]; nu_v = -K1 e1 = [-0.5,0,0,0]; e2_bar = nu - nu_v = [0.5,0,0,0]
    # tau = -K2 e2_bar - e1 = [-15 - 1, 0, 0, 0]
    np.testing.assert_allclose(tau, [-16.0, 0.0, 0.0, 0.0], atol=1e-12)

    # heading 90 deg, at E = 2 m, reference at origin heading 80 deg; r = 0.1, u = 0.2
    eta = [0.0, 2.0, 0.0, math.radians(90)]
    nu = [0.2, 0.0, 0.0, 0.1]
    ref = (np.array([0.0, 0.0, 0.0, math.radians(80)]), np.zeros(4), np.zeros(4))
    law = AdaptiveBacksteppingLaw(K1=K1, K2=K2, psi_hat_initial=np.zeros(15))
    tau = law.compute(eta, nu, ref, 0.0)
    e1 = np.array([2.0, 0.0, 0.0, math.radians(10)])  # R^T(90deg) [0, 2, 0] = [2, 0, 0]
    nu_v = -np.array(K1) * e1
    e2 = np.array(nu) - nu_v
    np.testing.assert_allclose(tau, -np.array(K2) * e2 - e1, atol=1e-12)


def test_heading_error_wrapped():
    sig = backstepping_signals(
        [0, 0, 0, math.radians(179)],
        np.zeros(4),
        (np.array([0, 0, 0, math.radians(-179)]), np.zeros(4), np.zeros(4)),
        np.eye(4),
    )
    assert sig.e1[3] == pytest.approx(math.radians(-2))


def test_true_psi_zero_error_gives_feedforward():
    rng = np.random.default_rng(2)
    psi_true = VEH.psi_true((50.0, 50.0))
    for _ in range(10):
        psi = rng.uniform(-3, 3)
        r = rng.normal() * 0.3
        eta_d = np.array([1.0, 2.0, 3.0, psi])
        eta_d_dot = rng.normal(size=4)
        eta_d_dot[3] = r
        eta_d_ddot = rng.normal(size=4)
        nu = J(psi).T @ eta_d_dot  # moving exactly with the reference
        law = AdaptiveBacksteppingLaw(
            K1=[5, 5, 5, 1], K2=[30] * 4, gamma=np.full(15, 50.0), psi_hat_initial=psi_true
        )
        tau = law.compute(eta_d, nu, (eta_d, eta_d_dot, eta_d_ddot), 0.01)
        sig = law.last
        np.testing.assert_allclose(sig.e1, 0, atol=1e-12)
        np.testing.assert_allclose(sig.e2_bar, 0, atol=1e-12)
        nu_dot = (
            J(psi).T @ eta_d_ddot
            - np.array([[0, -r, 0, 0], [r, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]) @ nu
        )
        np.testing.assert_allclose(tau, model_rhs(nu_dot, nu, psi), atol=1e-9)
        np.testing.assert_allclose(law.estimates, psi_true, atol=1e-12)  # Psi_hat_dot = 0


def test_make_law_and_disturbance_gamma():
    law = make_law(
        'disturbance-adaptive',
        {'K1': [5, 5, 5, 1], 'K2': [30] * 4, 'gamma': [50.0] * 15, 'unused': 1},
    )
    assert isinstance(law, DisturbanceAdaptiveLaw)
    d = np.diag(law.Gamma)
    np.testing.assert_array_equal(d[:12], 0.0)
    np.testing.assert_array_equal(d[12:], 50.0)
    assert isinstance(make_law('integral-backstepping', {}), IntegralBacksteppingLaw)
    with pytest.raises(ValueError):
        make_law('nope', {})


def simulate(law, eta0, eta_r_fn, T, omega=(0.2, 0.2, 0.2, 0.5), dt=0.01, sub=10):
    """Paper plant (eqs. 1-2, Appendix A) with current, Euler at dt/sub, controller at dt."""
    ref = ReferenceModel(omega, (1, 1, 1, 1))
    eta = np.array(eta0, dtype=float)
    nu = np.zeros(4)
    ref.reset(eta)
    h = dt / sub
    n = int(round(T / dt))
    log = []
    for k in range(n):
        t = k * dt
        r = ref.step(eta_r_fn(t), dt if k else 0.0)
        tau = law.compute(eta, nu, r, dt)
        for _ in range(sub):
            nu_dot = (
                tau + J(eta[3]).T @ TAU_C - VEH.D_l * nu - VEH.D_n * np.abs(nu) * nu - VEH.g
            ) / VEH.M
            eta = eta + h * (J(eta[3]) @ nu)
            nu = nu + h * nu_dot
        log.append((t, eta.copy(), r[0].copy()))
    return eta, nu, log


@pytest.mark.parametrize(
    'name', ['adaptive-backstepping', 'disturbance-adaptive', 'integral-backstepping']
)
def test_closed_loop_converges(name):
    params = {'K1': [5, 5, 5, 1], 'K2': [30] * 4, 'gamma': [50.0] * 15, 'K_I': [50, 50, 20, 50]}
    if name == 'disturbance-adaptive':
        # Sec. 4.3.1: the model parameters are not adapted, so they are the (known) nominal
        # model; only g_z and the current start at zero and adapt. With zero model estimates
        # the heave loop (no M nu_v_dot feedforward) is not stable for these gains.
        p0 = VEH.psi_true((0.0, 0.0))
        p0[12] = 0.0
        params['psi_hat_initial'] = p0
    law = make_law(name, params)
    target = np.array([5.0, 5.0, 10.0, math.pi / 2])
    eta, nu, log = simulate(
        law, [0, 0, 5, 0], lambda t: target if t >= 5 else np.array([0, 0, 5, 0]), T=90.0
    )
    err = eta - target
    assert np.all(np.abs(err[:3]) < 0.05), err
    assert abs(err[3]) < math.radians(1.0)
    assert np.all(np.abs(nu) < 0.02)
    if name != 'integral-backstepping':
        # the disturbance estimates approach g_z and the current force
        est = law.estimates
        assert est[12] == pytest.approx(98.1, rel=0.2)
        assert est[13] == pytest.approx(50.0, rel=0.2)
        assert est[14] == pytest.approx(50.0, rel=0.2)


def test_routh_hurwitz_ki_limit_hand_computed_and_at_the_stability_boundary():
    from rov_dp_controller.laws.integral_backstepping import routh_hurwitz_ki_limit

    m, d = [144.0, 162.0, 450.0, 18.2], [250.0, 200.0, 175.0, 15.0]
    K1, K2 = [0.5, 0.5, 0.5, 10.0], [30.0, 30.0, 30.0, 0.5]
    lim = routh_hurwitz_ki_limit(m, d, K1, K2)
    # North by hand: (250 + 30)(0.5 * 30 + 1) / 144 = 4480 / 144; yaw: 15.5 * 6 / 18.2
    assert lim[0] == pytest.approx(4480.0 / 144.0)
    assert lim[3] == pytest.approx(93.0 / 18.2)
    for i in range(4):  # the cubic's roots cross the imaginary axis there
        for f, stable in ((0.9, True), (1.1, False)):
            roots = np.roots([m[i], d[i] + K2[i], K1[i] * K2[i] + 1.0, f * lim[i]])
            assert (np.max(roots.real) < 0.0) == stable, (i, f, roots)
    # Sec. 4.3.2's K_I = diag(50, 50, 20, 50) is beyond the limit with the field gains
    assert np.all(np.array([50.0, 50.0, 20.0, 50.0]) > lim)
