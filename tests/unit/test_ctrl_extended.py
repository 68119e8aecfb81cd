"""Unit tests of the extended disturbance model (laws/adaptive_backstepping.py, beyond the paper)
and of the braking engage reference (reference_model.py)."""

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest

from rov_dp_controller.laws import AdaptiveBacksteppingLaw, make_law
from rov_dp_controller.laws.adaptive_backstepping import PHI_EXT
from rov_dp_controller.reference_model import ReferenceModel
from rov_msgs_py.kinematics import J, wrap_angle
from rov_msgs_py.vehicle import load_vehicle

VEH = load_vehicle()
ROOT = subprocess.run(
    ['git', 'rev-parse', '--show-toplevel'], capture_output=True, text=True, check=True
).stdout.strip()
LAW_PATH = 'ros2_ws/src/rov_dp_controller/rov_dp_controller/laws/adaptive_backstepping.py'
#: the last commit before the extended model: the paper mode must reproduce its law bit for bit
BEFORE = '76a632e'
FIELD = dict(K1=[0.5, 0.5, 0.5, 10.0], K2=[30.0, 30.0, 30.0, 0.5])


def simulate(law, T=200.0, h=0.01, moment=2.0, body_force=(20.0, -15.0), tau_c=(50.0, 50.0)):
    """The paper's 4-DOF model (eqs. 1-2, Appendix A) with, beyond it, a constant yaw moment and
    a constant body-fixed surge / sway force; the law holds [0, 0, 5, 30 deg] from rest."""
    eta = np.array([0.0, 0.0, 5.0, math.radians(30.0)])
    nu = np.zeros(4)
    ref = (eta.copy(), np.zeros(4), np.zeros(4))
    tc = np.array([tau_c[0], tau_c[1], 0.0, 0.0])
    d = np.array([body_force[0], body_force[1], 0.0, moment])
    for k in range(int(T / h)):
        tau = law.compute(eta, nu, ref, 0.0 if k == 0 else h)
        nu_dot = (
            tau + J(eta[3]).T @ tc + d - VEH.D_l * nu - VEH.D_n * np.abs(nu) * nu - VEH.g
        ) / VEH.M
        eta = eta + h * (J(eta[3]) @ nu)
        nu = nu + h * nu_dot
    err = eta - ref[0]
    err[3] = wrap_angle(err[3])
    return err


def test_extended_rejects_yaw_moment_and_body_force_where_the_paper_law_leaves_an_offset():
    paper = simulate(make_law('adaptive-backstepping', dict(FIELD, disturbance_model='paper')))
    ext_law = make_law('adaptive-backstepping', dict(FIELD, disturbance_model='extended'))
    ext = simulate(ext_law)
    # the paper law: the 2 N m moment against the yaw stiffness K2 K1 + 1 = 6 N m / rad
    assert abs(math.degrees(paper[3])) > 5.0, paper
    assert abs(math.degrees(ext[3])) < 0.5, ext
    assert np.hypot(ext[0], ext[1]) < 0.02
    # the yaw moment is learned; the body force and the NED current share one estimate at a
    # fixed heading: their sum (in BODY) is what the law has to match
    th = ext_law.extended_estimates
    assert th[0] == pytest.approx(2.0, rel=0.1)
    psi = math.radians(30.0)
    tc_hat = ext_law.estimates[13:15]
    total_body = J(psi).T[:2, :2] @ tc_hat + th[1:3]
    total_true = J(psi).T[:2, :2] @ np.array([50.0, 50.0]) + np.array([20.0, -15.0])
    np.testing.assert_allclose(total_body, total_true, atol=3.0)


def test_extended_without_the_extra_disturbances_changes_nothing_at_steady_state():
    ext = simulate(
        make_law('adaptive-backstepping', dict(FIELD, disturbance_model='extended')),
        moment=0.0,
        body_force=(0.0, 0.0),
    )
    assert abs(math.degrees(ext[3])) < 0.2 and np.hypot(ext[0], ext[1]) < 0.02


def test_phi_ext_is_the_negative_disturbance():
    th = np.array([3.0, 10.0, -7.0])
    np.testing.assert_array_equal(PHI_EXT.T @ th, [-10.0, 7.0, 0.0, -3.0])


def _old_law_class():
    src = subprocess.run(
        ['git', 'show', f'{BEFORE}:{LAW_PATH}'], cwd=ROOT, capture_output=True, text=True
    )
    if src.returncode != 0:
        pytest.skip(f'commit {BEFORE} not in this checkout')
    spec = importlib.util.spec_from_loader('old_adaptive_backstepping', loader=None)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    exec(compile(src.stdout, 'old_adaptive_backstepping.py', 'exec'), mod.__dict__)
    return mod.AdaptiveBacksteppingLaw


@pytest.mark.parametrize('disc', ['implicit', 'euler'])
@pytest.mark.parametrize('composite', [0.0, 5.0])
def test_paper_mode_is_bit_identical_to_the_law_before_the_extension(disc, composite):
    Old = _old_law_class()
    kw = dict(FIELD, discretization=disc, composite_gain=composite)
    old, new = Old(**kw), AdaptiveBacksteppingLaw(disturbance_model='paper', **kw)
    rng = np.random.default_rng(7)
    for k in range(400):
        eta = rng.normal(size=4) * [1, 1, 1, 1]
        nu = rng.normal(size=4) * 0.3
        ref = tuple(rng.normal(size=4) * 0.2 for _ in range(3))
        tau_cmd = rng.normal(size=4) * 50
        for law in (old, new):
            law.set_achieved(tau_cmd, tau_cmd * 0.9 if k % 3 else tau_cmd)
        dt = 0.0 if k == 0 else 0.02
        a, b = old.compute(eta, nu, ref, dt), new.compute(eta, nu, ref, dt)
        assert np.array_equal(a, b), (k, a, b)
    assert np.array_equal(old.estimates, new.estimates)
    assert not np.any(new.extended_estimates)


def test_extended_validation():
    with pytest.raises(ValueError):
        AdaptiveBacksteppingLaw(disturbance_model='bogus')
    with pytest.raises(ValueError):
        AdaptiveBacksteppingLaw(gamma_ext=[-1.0, 1.0, 1.0])
    with pytest.raises(ValueError):
        AdaptiveBacksteppingLaw(ext_bound=[0.0, 1.0, 1.0])
    law = AdaptiveBacksteppingLaw()
    law.configure({'disturbance_model': 'extended', 'gamma_ext': [1.0, 2.0, 3.0]})
    assert law.extended and np.allclose(np.diag(law.Gamma_x), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        law.configure({'disturbance_model': 'nope'})


def test_extended_projection_keeps_theta_in_its_box():
    law = make_law(
        'adaptive-backstepping', dict(FIELD, disturbance_model='extended', ext_bound=[1.0, 5, 5])
    )
    simulate(law, T=60.0, moment=20.0)
    assert abs(law.extended_estimates[0]) <= 1.0 + law.ext_eps[0] + 1e-9


def test_braking_reference_is_continuous_and_stops_at_the_latched_point():
    rm = ReferenceModel((0.2, 0.2, 0.2, 0.5), (1.0,) * 4)
    eta0 = np.array([1.0, 2.0, 5.0, 0.3])
    v0 = np.array([0.2, -0.1, -0.3, 0.02])
    stop = rm.start_braking(eta0, v0, 2.0)
    np.testing.assert_allclose(stop, eta0 + 2.0 * v0)
    d0, v, a = rm.output()
    np.testing.assert_allclose(v, v0)
    np.testing.assert_allclose(a, -v0 / 2.0)
    prev = rm.output()
    for _ in range(3000):  # 60 s at 50 Hz: braking (10 s), then eq. 43 to the stop point
        out = rm.step(stop, 0.02)
        # no jump in position or velocity between samples (the hand-over included)
        assert np.all(np.abs(out[0] - prev[0]) < 0.02 * 0.35)
        assert np.all(np.abs(out[1] - prev[1]) < 0.02 * 0.2)
        prev = out
    assert not rm.braking
    np.testing.assert_allclose(rm.eta_d, stop, atol=2e-3)


def test_end_braking_hands_over_at_once():
    rm = ReferenceModel()
    rm.start_braking(np.zeros(4), np.array([0.1, 0, 0, 0]), 2.0)
    rm.step(np.zeros(4), 0.02)
    assert rm.braking
    rm.end_braking()
    assert not rm.braking
    rm.reset(np.zeros(4))
    assert not rm.braking
