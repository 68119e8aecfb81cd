"""Unit tests of the controller family, the implicit discretization of eq. 16, the projection and
the anti-windup against hand-computed values."""

import math

import numpy as np
import pytest

from rov_dp_controller.laws import (
    AdaptiveBacksteppingLaw,
    PdBiasLaw,
    SlidingModeLaw,
    law_names,
    make_law,
)
from rov_dp_controller.laws.adaptive_backstepping import anti_windup_mask, phi_matrix
from rov_dp_controller.projection import project

REST = (np.zeros(4), np.zeros(4), np.zeros(4))


def test_pd_bias_hand_computed():
    law = PdBiasLaw()
    eta = [1.0, 0.0, 2.0, math.radians(90.0)]
    nu = [0.1, 0.0, 0.0, 0.0]
    tau = law.compute(
        eta, nu, (np.array([0.0, 0.0, 0.0, math.radians(90.0)]), np.zeros(4), np.zeros(4)), 0.5
    )
    # Kp e = [30, 0, 80, 0] (NED); J^T(90 deg) [30, 0] = [0, -30]; -Kd nu = [-0.02, 0, 0, 0]
    np.testing.assert_allclose(tau, [-0.02, 30.0, -80.0, 0.0], atol=1e-12)
    # bias observer: b += dt Kp e / 100
    np.testing.assert_allclose(law.b_hat, [0.15, 0.0, 0.4, 0.0], atol=1e-12)
    tau2 = law.compute(
        eta,
        [0, 0, 0, 0],
        (np.array([1.0, 0, 2.0, math.radians(90)]), np.zeros(4), np.zeros(4)),
        0.0,
    )
    # e = 0: tau = -J^T b_hat = [-(0*0.15), 0.15, -0.4, 0] (R^T(90) [0.15, 0] = [0, -0.15])
    np.testing.assert_allclose(tau2, [0.0, 0.15, -0.4, 0.0], atol=1e-12)


def test_sliding_mode_hand_computed():
    law = SlidingModeLaw(
        K1=[0.5] * 4,
        K2=[30.0] * 4,
        smc_boundary=[0.1] * 4,
        smc_gain_rate=[100.0] * 4,
        smc_gain_max=[300.0] * 4,
    )
    tau = law.compute([1.0, 0, 0, 0], np.zeros(4), REST, 0.1)
    # s = e2_bar = [0.5, 0, 0, 0]; K_hat = 0 at first: tau = -30 * 0.5 = -15 (no -e1 term)
    np.testing.assert_allclose(tau, [-15.0, 0, 0, 0], atol=1e-12)
    # |s| = 0.5 > phi: K_hat += 0.1 * 100 * 0.5 = 5 in surge only
    np.testing.assert_allclose(law.K_hat, [5.0, 0, 0, 0], atol=1e-12)
    tau = law.compute([1.0, 0, 0, 0], np.zeros(4), REST, 0.0)
    np.testing.assert_allclose(tau, [-15.0 - 5.0, 0, 0, 0], atol=1e-12)
    tau = law.compute([0.1, 0, 0, 0], [-0.01, 0, 0, 0], REST, 0.0)
    # s = -0.01 + 0.05 = 0.04 inside the layer: sat = 0.4
    np.testing.assert_allclose(tau[0], -30 * 0.04 - 5.0 * 0.4, atol=1e-12)


def test_implicit_step_hand_computed_and_euler_limit():
    gamma = np.full(15, 50.0)
    nu = np.array([0.3, 0.0, 0.0, 0.0])
    eta = np.array([0.2, 0.0, 0.0, 0.0])
    for disc in ('implicit', 'euler'):
        law = AdaptiveBacksteppingLaw(
            K1=[0.5] * 4,
            K2=[30.0] * 4,
            gamma=gamma,
            psi_hat_initial=np.r_[[100.0] * 4, np.zeros(11)],
            discretization=disc,
            projection=False,
        )
        dt = 0.02
        law.compute(eta, nu, REST, dt)
        sig = law.last
        Phi = phi_matrix(nu, sig.nu_v_dot, 0.0)
        e2 = sig.e2_bar
        if disc == 'euler':
            expect = law.Psi_hat_0 - dt * np.diag(gamma) @ Phi @ e2
        else:
            # surge only: e2_m = e2 / (1 + dt^2/2 * phi^T Gamma phi / m_hat)
            ph = Phi[:, 0]
            den = 1.0 + 0.5 * dt * dt * 50.0 * ph @ ph / 100.0
            expect = law.Psi_hat_0 - dt * np.diag(gamma) @ Phi @ (e2 / np.r_[den, 1, 1, 1])
        np.testing.assert_allclose(law.Psi_hat, expect, rtol=1e-12, atol=1e-12)
    # the implicit tau uses the NEW estimate (no sample of delay)
    np.testing.assert_allclose(
        law.compute(eta, nu, REST, 0.0), -30 * e2 - sig.e1 + Phi.T @ law.Psi_hat, atol=1e-9
    )


def test_projection_hand_values():
    lo, hi, eps = np.array([0.0]), np.array([10.0]), np.array([1.0])
    assert project([5.0], [-3.0], lo, hi, eps)[0] == -3.0  # interior
    assert project([-0.5], [-3.0], lo, hi, eps)[0] == pytest.approx(-1.5)  # half in the layer
    assert project([-1.0], [-3.0], lo, hi, eps)[0] == 0.0  # at the edge: stop
    assert project([-1.0], [2.0], lo, hi, eps)[0] == 2.0  # inward: free
    assert project([10.25], [4.0], lo, hi, eps)[0] == pytest.approx(3.0)
    assert project([5.0], [1.0], [-np.inf], [np.inf], eps)[0] == 1.0


def test_projection_keeps_mass_positive():
    law = AdaptiveBacksteppingLaw(K1=[0.5] * 4, K2=[30.0] * 4, gamma=np.full(15, 1e4))
    ref = (np.zeros(4), np.zeros(4), np.array([5.0, 0, 0, 0]))  # reference accelerating
    for _ in range(500):
        law.compute([0.0, 0, 0, 0], [0.5, 0, 0, 0], ref, 0.02)  # drives m11 negative
        assert np.all(law.Psi_hat[0:12] >= law.psi_lo[0:12] - law.psi_eps[0:12] - 1e-9)
    law2 = AdaptiveBacksteppingLaw(
        K1=[0.5] * 4, K2=[30.0] * 4, gamma=np.full(15, 1e4), projection=False
    )
    law2.compute([0.0, 0, 0, 0], [0.5, 0, 0, 0], ref, 0.02)
    assert law2.Psi_hat[0] < 0.0


def test_anti_windup_mask_and_effect():
    # X commanded 300, delivered 200; e2 < 0 would raise X further -> blocked; e2 > 0 allowed
    m = anti_windup_mask(
        [-0.1, -0.1, 0.1, 0.0], [300.0, 10.0, 300.0, 0.0], [200.0, 10.0, 200.0, 0.0]
    )
    assert m.tolist() == [True, False, False, False]
    law = AdaptiveBacksteppingLaw(
        K1=[0.5] * 4, K2=[30.0] * 4, gamma=np.full(15, 50.0), projection=False
    )
    p0 = law.Psi_hat.copy()
    law.set_achieved([-400.0, 0, 0, 0], [-200.0, 0, 0, 0])
    law.compute([1.0, 0, 0, 0], np.zeros(4), REST, 0.02)  # e2 = +0.5 wants more negative X
    np.testing.assert_allclose(law.Psi_hat, p0)
    assert law.aw_active.tolist() == [True, False, False, False]


def test_every_law_selectable_and_finite():
    for name in law_names():
        law = make_law(name, {})
        tau = law.compute(
            [1.0, -1.0, 5.5, 0.3],
            [0.1, 0.0, 0.0, 0.01],
            (np.array([0, 0, 5.0, 0]), np.zeros(4), np.zeros(4)),
            0.02,
        )
        assert tau.shape == (4,) and np.all(np.isfinite(tau)), name
        assert law.estimates.shape == (15,)


def test_box_change_clamps_the_estimates_prior_left_to_the_first_step():
    """A change of the projection box clamps adapted estimates into it at once; the prior
    before the first step (zero masses below psi_lo) is left as it was."""
    from rov_dp_controller.laws import GAIN_KEYS, RESET_KEYS

    assert set(RESET_KEYS) <= set(GAIN_KEYS)
    law = AdaptiveBacksteppingLaw(disturbance_model='extended')
    law.configure({'psi_hi': np.asarray(law.psi_hi) * 0.5})
    assert np.array_equal(law.Psi_hat, law.Psi_hat_0)  # no step yet: the prior stays
    law.last = object()  # as after a step
    law.Psi_hat = np.asarray(law.psi_hi) * 0.9
    law.Theta_hat = np.array([25.0, -180.0, 0.0])
    law.configure({'psi_hi': np.asarray(law.psi_hi) * 0.5, 'ext_bound': [10.0, 100.0, 100.0]})
    assert np.all(law.Psi_hat <= law.psi_hi) and np.all(law.Psi_hat >= law.psi_lo)
    assert np.array_equal(law.Theta_hat, [10.0, -100.0, 0.0])
    law.Psi_hat = np.asarray(law.psi_lo) - 10.0
    law.configure({'projection': True})
    assert np.array_equal(law.Psi_hat, law.psi_lo)
    law.configure({'projection': False, 'psi_lo': np.asarray(law.psi_lo) + 1.0})
    np.testing.assert_allclose(law.Psi_hat, np.asarray(law.psi_lo) - 1.0)  # no clamp
