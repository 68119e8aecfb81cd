"""The compiled step of the adaptive backstepping law (laws.adaptive_backstepping._implicit_step)
computes what its numpy form computes: the signals of eqs. 11-17, Phi (eq. 28), the implicit
update of eq. 16 / 16' through the projection and the anti-windup, and the wrench of eq. 15 /
15'."""

import copy

import numpy as np
import pytest

from rov_dp_controller.laws.adaptive_backstepping import AdaptiveBacksteppingLaw, default_gamma

CASES = [
    dict(disturbance_model='paper'),
    dict(disturbance_model='extended'),
    dict(disturbance_model='paper', projection=False),
    dict(disturbance_model='extended', projection=False, anti_windup=False),
    dict(disturbance_model='paper', gamma=np.full(15, 1.0e3), K1=[2, 2, 2, 5], K2=[50, 50, 50, 3]),
]


def _inputs(rng):
    eta = np.array([rng.normal(), rng.normal(), 5 + rng.normal(), rng.uniform(-3.1, 3.1)])
    nu = rng.normal(size=4) * [0.3, 0.3, 0.1, 0.2]
    ref = (
        eta + rng.normal(size=4) * [0.5, 0.5, 0.2, 3.0],  # heading errors beyond pi: the wrap
        rng.normal(size=4) * 0.2,
        rng.normal(size=4) * 0.05,
    )
    return eta, nu, ref


@pytest.mark.parametrize('kw', CASES)
def test_kernel_matches_the_numpy_form(kw):
    rng = np.random.default_rng(7)
    a = AdaptiveBacksteppingLaw(psi_hat_initial=np.linspace(-50, 200, 15), **kw)
    b = copy.deepcopy(a)
    for k in range(300):
        eta, nu, ref = _inputs(rng)
        dt = 0.0 if k % 50 == 0 else 0.02
        if k % 3 == 0:  # an achieved wrench short of the command in some DOFs: anti-windup
            cmd = rng.normal(size=4) * 80
            ach = cmd * rng.choice([1.0, 0.3], size=4)
            a.set_achieved(cmd, ach)
            b.set_achieved(cmd, ach)
        ta = a._compute_kernel(eta, nu, ref, dt)
        tb = b._compute_numpy(eta, nu, ref, dt)
        np.testing.assert_allclose(ta, tb, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(a.Psi_hat, b.Psi_hat, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(a.Theta_hat, b.Theta_hat, rtol=1e-12, atol=1e-10)
        assert a.aw_active.tolist() == b.aw_active.tolist()
        for f in ('e1', 'e1_dot', 'nu_d', 'nu_d_dot', 'nu_v', 'nu_v_dot', 'e2_bar'):
            np.testing.assert_allclose(getattr(a.last, f), getattr(b.last, f), atol=1e-12)
        np.testing.assert_allclose(a.last_Phi, b.last_Phi, atol=1e-12)
    assert np.any(a.Psi_hat != np.linspace(-50, 200, 15))  # it adapted


def test_compute_uses_the_kernel_for_the_implicit_step():
    law = AdaptiveBacksteppingLaw(gamma=default_gamma())
    calls = []
    law._compute_kernel = lambda *a: calls.append(a) or np.zeros(4)
    law.compute(np.zeros(4), np.zeros(4), (np.zeros(4),) * 3, 0.02)
    assert len(calls) == 1
    law = AdaptiveBacksteppingLaw(discretization='euler')
    law._compute_kernel = lambda *a: pytest.fail('euler is the numpy form')
    law.compute(np.zeros(4), np.zeros(4), (np.zeros(4),) * 3, 0.02)


@pytest.mark.parametrize('kw', CASES)
def test_frozen_adaptation_holds_the_estimates_in_both_forms(kw):
    """adaptation_frozen (the controller's freeze_adaptation_velocity_sigma, DVL lost): the
    estimates stay, the wrench is eq. 15 with them, in the kernel and in the numpy form; after
    the freeze the law adapts again."""
    rng = np.random.default_rng(7)
    law = AdaptiveBacksteppingLaw(**kw)
    for _ in range(20):  # adapt away from the initial estimates first
        law.compute(*_inputs(rng), 0.02)
    twin = copy.deepcopy(law)
    psi0, th0 = law.Psi_hat.copy(), law.Theta_hat.copy()
    law.adaptation_frozen = twin.adaptation_frozen = True
    for _ in range(20):
        x = _inputs(rng)
        tau = law.compute(*x, 0.02)
        tau_np = twin._compute_numpy(*x, 0.02)
        assert np.allclose(tau, tau_np, rtol=1e-9, atol=1e-9)
    assert np.array_equal(law.Psi_hat, psi0) and np.array_equal(law.Theta_hat, th0)
    assert np.array_equal(twin.Psi_hat, psi0) and np.array_equal(twin.Theta_hat, th0)
    law.adaptation_frozen = False
    law.compute(*_inputs(rng), 0.02)
    assert not np.array_equal(law.Psi_hat, psi0)
