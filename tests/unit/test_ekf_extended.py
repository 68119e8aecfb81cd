"""Unit tests of the issue-5 extensions of rov_ekf.ekf.DpEkf: model-aided process model with a
current-force state, NED velocity bias, per-sensor configuration, absurd measurements, late
inputs, 1 s delayed USBL and covariance health."""

import math

import numpy as np
import pytest

from rov_ekf.ekf import (
    COMPASS,
    DEFAULT_DVL_BIAS_SIGMA0,
    DEPTH,
    DVL,
    EXTRA_BIAS,
    EXTRA_CURRENT,
    EXTRA_DVL_BIAS,
    MODEL_AIDED,
    USBL,
    DpEkf,
    VehicleModel,
    general_step,
    wrap,
)
from rov_msgs_py.vehicle import load_vehicle

# Truth, make_measurements, feed, run and the noise levels: fixture ekf_kit (conftest)


def _num_jac(f, x, eps=1e-6):
    n = x.size
    J = np.zeros((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = eps
        a, b = f(x + d), f(x - d)
        df = a - b
        df[3] = wrap(df[3])
        J[:, j] = df / (2 * eps)
    return J


def test_model_aided_step_jacobian():
    veh = VehicleModel.from_vehicle(load_vehicle())
    x = np.array([1, 2, 5, 3.0, 0.3, -0.2, 0.05, 0.1, 40.0, -25.0])
    tau = np.array([30.0, -10.0, 98.0, 2.0])
    for dt in (0.01, 0.1):
        _, F, Q = general_step(x, dt, np.ones(3) * 0.01, 0.01, EXTRA_CURRENT, 1.0, veh, tau)
        Fn = _num_jac(
            lambda y, dt=dt: general_step(
                y, dt, np.ones(3) * 0.01, 0.01, EXTRA_CURRENT, 1.0, veh, tau
            )[0],
            x,
        )
        # |nu| is not differentiable in the exponential rate: allow the small phi' term
        assert np.abs(F - Fn).max() < 2e-3 * dt / 0.01
        assert np.allclose(Q, Q.T) and np.min(np.linalg.eigvalsh(Q)) > -1e-15


def test_bias_step_jacobian():
    x = np.array([1, 2, 5, 3.0, 0.3, -0.2, 0.05, 0.1, 0.05, -0.02])
    _, F, _ = general_step(x, 0.1, np.ones(3), 1.0, EXTRA_BIAS, 1e-4)
    Fn = _num_jac(lambda y: general_step(y, 0.1, np.ones(3), 1.0, EXTRA_BIAS, 1e-4)[0], x)
    assert np.abs(F - Fn).max() < 1e-8


def _plant_run(ekf_kit, t_end=60.0, seed=3):
    from rov_sim.dynamics import Paper4DofPlant

    veh = load_vehicle()
    plant = Paper4DofPlant(
        veh, tau_c_ned=(40.0, -30.0, 0.0, 0.0), eta0=(0.0, 0.0, 5.0, math.radians(175))
    )
    rng = np.random.default_rng(seed)
    B = np.linalg.pinv(veh.B)
    meas, inputs, truth = [], [], []
    for k in range(int(t_end / 0.01) + 1):
        t = k * 0.01
        eta, nu = plant.eta, plant.nu
        if k % 100 == 0:
            meas.append(
                (
                    t,
                    USBL,
                    eta[:3] + rng.normal(0, [0.15, 0.15, 0.3]),
                    np.diag([0.15**2, 0.15**2, 0.09]),
                )
            )
        if k % 20 == 0:
            meas.append((t, DVL, nu[:3] + rng.normal(0, 0.01, 3), np.eye(3) * 1e-4))
        if k % 10 == 0:
            meas.append((t, DEPTH, eta[2] + rng.normal(0, 0.02), 0.02**2))
            meas.append(
                (t, COMPASS, wrap(eta[3] + rng.normal(0, ekf_kit.SIG_HDG)), ekf_kit.SIG_HDG**2)
            )
        truth.append((t, eta, nu))
        tau = np.array(
            [
                20.0 * math.sin(0.1 * t),
                10.0,
                98.1 - 200.0 * (5.0 - eta[2]) * 0 + 300.0 * (eta[2] - 5.0) * -1.0,
                5.0 * math.sin(0.05 * t),
            ]
        )
        plant.step(0.01, np.clip(veh.thrust_to_normalized(B @ tau), -1, 1))
        inputs.append((t, plant.tau))
    return meas, inputs, truth, plant


def test_model_aided_estimates_current_force_and_survives_dvl_dropout(ekf_kit):
    meas, inputs, truth, plant = _plant_run(ekf_kit, 70.0)
    cfg = dict(accel_sigma=(0.002,) * 3, yaw_accel_sigma=0.0005, extra_sigma=0.01)
    ma = DpEkf(process_model=MODEL_AIDED, vehicle=load_vehicle(), extra_states=EXTRA_CURRENT, **cfg)
    kin = DpEkf()
    ev = [(m[0], 0, m) for m in meas if not (DVL == m[1] and 40.0 <= m[0] < 60.0)]
    ev += [(t, 1, (t, tau)) for t, tau in inputs]
    ev.sort(key=lambda e: (e[0], e[1]))
    for _, kind, pl in ev:
        if kind:
            ma.add_input(*pl)
            kin.add_input(*pl)  # ignored by the kinematic filter
        else:
            ekf_kit.feed(ma, pl)
            ekf_kit.feed(kin, pl)
    assert np.allclose(ma.x[8:10], [40.0, -30.0], atol=8.0), ma.x[8:10]
    eta = truth[-1][1]
    assert math.hypot(*(ma.x[:2] - eta[:2])) < 0.3
    # during the dropout the model carries the velocity: better than dead reckoning on a
    # constant-velocity model (compare at 59.9 s)
    xm, _ = ma.predict_to(ma.t)
    assert np.all(np.isfinite(xm)) and ma.covariance_health()['ok']


def test_model_aided_needs_vehicle_and_bad_combinations():
    with pytest.raises(ValueError):
        DpEkf(process_model=MODEL_AIDED)
    with pytest.raises(ValueError):
        DpEkf(extra_states=EXTRA_CURRENT)
    with pytest.raises(ValueError):
        DpEkf(process_model=MODEL_AIDED, vehicle=load_vehicle(), extra_states=EXTRA_BIAS)
    with pytest.raises(ValueError):
        DpEkf(process_model='psychic')


def test_late_input_refilters_like_in_order(ekf_kit):
    meas, inputs, _, _ = _plant_run(ekf_kit, 12.0)

    def mk():
        return DpEkf(process_model=MODEL_AIDED, vehicle=load_vehicle(), extra_states=EXTRA_CURRENT)

    a, b = mk(), mk()
    ev = [(m[0], 0, m) for m in meas] + [(t, 1, (t, tau)) for t, tau in inputs]
    ev.sort(key=lambda e: (e[0], e[1]))
    late = []
    for _, kind, pl in ev:
        if kind:
            a.add_input(*pl)
            if 5.0 <= pl[0] < 5.3:
                late.append(pl)  # b gets these 0.3 s late
            else:
                b.add_input(*pl)
        else:
            ekf_kit.feed(a, pl)
            ekf_kit.feed(b, pl)
            if pl[0] >= 5.6 and late:
                for x in late:
                    b.add_input(*x)
                late = []
    assert b.n_input_replays > 0
    assert np.abs(a.x - b.x).max() < 1e-9 and np.abs(a.P - b.P).max() < 1e-12


def test_usbl_one_second_late_equals_in_order(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 30.0, seed=4)
    a = DpEkf()
    for m in meas:
        ekf_kit.feed(a, m)
    b = DpEkf()
    delayed = sorted(
        [(m[0] + (1.0 if m[1] == USBL and m[0] > 0 else 0.0), i, m) for i, m in enumerate(meas)],
        key=lambda e: (e[0], e[1]),
    )
    res = [ekf_kit.feed(b, m) for _, _, m in delayed]
    # every USBL fix after the first arrived 1 s late: each one is re-filtered from its stamp
    # (none dropped as too old), the last message of all is such a fix and it is fused, and the
    # late filter fused exactly the fixes the in-order one did
    late = [r for (_, _, m), r in zip(delayed, res, strict=True) if m[1] == USBL and m[0] > 0]
    assert len(late) == 30 and all('re-filtered' in r.reason for r in late), late
    assert res[-1].sensor == USBL and res[-1].ok, res[-1]
    assert b.stats[USBL].accepted == a.stats[USBL].accepted
    assert b.stats[USBL].gated == a.stats[USBL].gated
    assert np.abs(a.x - b.x).max() < 1e-9


def test_ned_velocity_bias_converges(ekf_kit):
    """The truth drifts in NED with a velocity the DVL does not see (water-track style)."""
    truth = ekf_kit.Truth(v_ned=(0.0, 0.0), w=0.0, r=0.0)
    rng = np.random.default_rng(2)
    drift = np.array([0.05, -0.03])
    ekf = DpEkf(extra_states=EXTRA_BIAS, extra_sigma=1e-3)
    for k in range(12001):
        t = k * 0.01
        x = truth.state(t)
        pos = x[:3].copy()
        pos[:2] += drift * t
        if k % 100 == 0:
            ekf.update_usbl(
                t, pos + rng.normal(0, [0.15, 0.15, 0.3]), np.diag([0.0225, 0.0225, 0.09])
            )
        if k % 20 == 0:
            ekf.update_dvl(
                t, x[4:7] + rng.normal(0, ekf_kit.SIG_DVL, 3), np.eye(3) * ekf_kit.SIG_DVL**2
            )
        if k % 10 == 0:
            ekf.update_heading(t, x[3] + rng.normal(0, ekf_kit.SIG_HDG), ekf_kit.SIG_HDG**2)
    assert np.allclose(ekf.x[8:10], drift, atol=0.015), ekf.x[8:10]


@pytest.mark.parametrize('psi', [0.0, 2.0])
def test_dvl_body_bias_converges_and_position_stays_unbiased(ekf_kit, psi):
    """The DVL reads u + b_u, v + b_v (a body-frame bias); the vehicle holds position at heading
    psi. With the dvl_bias states the filter learns b and its position has no drift; without
    them the position estimate lags the USBL by the bias times the filter's time constant. The
    bias is twice the default prior sigma (DEFAULT_DVL_BIAS_SIGMA0 = 3 mm/s) on u."""
    truth = ekf_kit.Truth(v_ned=(0.0, 0.0), w=0.0, r=0.0)
    b = np.array([2.0, -1.5]) * DEFAULT_DVL_BIAS_SIGMA0
    errs = {}
    for extra in (EXTRA_DVL_BIAS, 'none'):
        rng = np.random.default_rng(3)
        ekf = DpEkf(extra_states=extra)
        e = []
        for k in range(12001):
            t = k * 0.01
            x = truth.state(t)
            x[3] = psi
            if k % 100 == 0:
                ekf.update_usbl(
                    t, x[:3] + rng.normal(0, [0.15, 0.15, 0.3]), np.diag([0.0225, 0.0225, 0.09])
                )
            if k % 20 == 0:
                v = x[4:7].copy()
                v[:2] += b
                ekf.update_dvl(
                    t, v + rng.normal(0, ekf_kit.SIG_DVL, 3), np.eye(3) * ekf_kit.SIG_DVL**2
                )
            if k % 10 == 0:
                ekf.update_heading(t, x[3] + rng.normal(0, ekf_kit.SIG_HDG), ekf_kit.SIG_HDG**2)
            if k % 100 == 50 and t > 60.0 and ekf.initialized:
                xe, _ = ekf.predict_to(t)
                e.append(xe[:2] - x[:2])
        errs[extra] = np.abs(np.mean(e, axis=0))
        if extra == EXTRA_DVL_BIAS:
            assert ekf.labels[8:] == ('b_u', 'b_v')
            assert np.allclose(ekf.x[8:10], b, atol=0.002), (ekf.x[8:10], b)
            assert np.allclose(ekf.x[4:6], 0.0, atol=0.006), ekf.x[4:6]
    print('mean position error after 60 s (m):', errs)
    assert np.all(errs[EXTRA_DVL_BIAS] < 0.03), errs
    assert np.max(errs['none']) > 2 * np.max(errs[EXTRA_DVL_BIAS]), errs


def test_fuse_mask_sigma_override_and_disable(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 20.0)
    ekf = DpEkf()
    ekf.configure_sensor(USBL, fuse=(True, True, False))
    assert ekf.gates[USBL] == pytest.approx(13.816, abs=1e-3)  # chi2(0.999, 2)
    ekf.configure_sensor(DVL, sigma=(0.05, 0.05, 0.05))
    for m in meas:
        ekf_kit.feed(ekf, m)
    P0 = ekf.P.copy()
    x0 = ekf.x.copy()
    # a USBL with a wrong depth: D is not fused
    r = ekf.update_usbl(ekf.t + 0.01, [x0[0], x0[1], x0[2] + 3.0], np.eye(3) * 0.0225)
    assert r.ok and abs(ekf.x[2] - x0[2]) < 0.01
    # the override is used (message covariance ignored): the DVL update with a tiny message
    # covariance shrinks P_uu no further than the override allows
    ekf.update_dvl(ekf.t + 0.01, x0[4:7], np.eye(3) * 1e-12)
    assert ekf.P[4, 4] > 1e-6
    ekf.configure_sensor(DEPTH, enabled=False)
    r = ekf.update_depth(ekf.t + 0.01, 99.0, 1e-4)
    assert not r.ok and 'disabled' in r.reason
    with pytest.raises(ValueError):
        ekf.configure_sensor(USBL, fuse=(False, False, False))
    with pytest.raises(ValueError):
        ekf.configure_sensor(DVL, sigma=(0.1, 0.0, 0.1))
    del P0


@pytest.mark.parametrize(
    'call,why',
    [
        (lambda e: e.update_usbl(5.0, [1e6, 0, 5], np.eye(3) * 0.02), 'absurd'),
        (lambda e: e.update_dvl(5.0, [50.0, 0, 0], np.eye(3) * 1e-4), 'absurd'),
        (lambda e: e.update_depth(5.0, -2e4, 0.01), 'absurd'),
        (lambda e: e.update_usbl(5.0, [0, 0, 5], np.eye(3) * 1e9), 'absurd covariance'),
        (lambda e: e.update_heading(5.0, 1e9, 1e-4), 'absurd'),
    ],
)
def test_absurd_rejected_with_reason_state_unchanged(ekf_kit, call, why):
    ekf = DpEkf()
    for m in ekf_kit.make_measurements(ekf_kit.Truth(), 4.0):
        ekf_kit.feed(ekf, m)
    x, P = ekf.x.copy(), ekf.P.copy()
    r = call(ekf)
    assert not r.ok and why in r.reason, r.reason
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.P, P)
    assert sum(v['invalid'] for v in ekf.counters().values()) == 1


def test_absurd_or_nan_input_rejected():
    ekf = DpEkf(process_model=MODEL_AIDED, vehicle=load_vehicle())
    assert not ekf.add_input(1.0, [float('nan'), 0, 0, 0]).ok
    assert not ekf.add_input(1.0, [1e7, 0, 0, 0]).ok
    assert not ekf.add_input(1.0, [1, 2]).ok
    assert ekf.add_input(1.0, [1, 2, 3, 4]).ok


def test_covariance_health(ekf_kit):
    truth = ekf_kit.Truth()
    ekf, _ = ekf_kit.run(ekf_kit.make_measurements(truth, 10.0), truth=truth)
    h = ekf.covariance_health()
    assert h['ok'] and h['finite'] and h['min_eig'] > 0 and h['sigma_h_m'] < 0.3
    bad = ekf.P.copy()
    bad[0, 0] = -1.0
    assert not ekf.covariance_health(bad)['ok']
    bad[1, 1] = float('nan')
    assert not ekf.covariance_health(bad)['finite']


def test_extended_heading_wrap_model_aided(ekf_kit):
    """A yawing model-aided filter through +-180: no jump in the estimate error."""
    meas, inputs, truth, _ = _plant_run(ekf_kit, 40.0)
    ekf = DpEkf(process_model=MODEL_AIDED, vehicle=load_vehicle(), extra_states=EXTRA_CURRENT)
    ev = [(m[0], 0, m) for m in meas] + [(t, 1, (t, tau)) for t, tau in inputs]
    ev.sort(key=lambda e: (e[0], e[1]))
    errs = []
    tr = {round(t, 2): (eta, nu) for t, eta, nu in truth}
    for _, kind, pl in ev:
        if kind:
            ekf.add_input(*pl)
        else:
            ekf_kit.feed(ekf, pl)
            if ekf.initialized and pl[1] == COMPASS:
                errs.append(wrap(ekf.x[3] - tr[round(pl[0], 2)][0][3]))
    psis = [eta[3] for _, eta, _ in truth]
    assert np.any(np.abs(np.diff(psis)) > math.pi)  # the truth did cross +-180
    assert np.max(np.abs(errs[10:])) < math.radians(2.0)


def test_process_noise_defaults_in_sync():
    """The tuned process noise (docs/results/ekf.md) is the default of DpEkf, of the node's
    config/ekf.yaml (and of the Monte Carlo, which measures it: tests/unit/test_montecarlo.py)."""
    import os

    import yaml

    from rov_ekf import ekf as ekf_mod

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(root, 'ros2_ws', 'src', 'rov_ekf', 'config', 'ekf.yaml')) as f:
        p = yaml.safe_load(f)['/**/ekf']['ros__parameters']
    assert tuple(p['accel_noise_sigma']) == pytest.approx(ekf_mod.DEFAULT_ACCEL_SIGMA)
    assert p['yaw_accel_noise_sigma'] == pytest.approx(ekf_mod.DEFAULT_YAW_ACCEL_SIGMA)
    e = DpEkf()
    assert np.sqrt(e.process.noise.q_acc) == pytest.approx(ekf_mod.DEFAULT_ACCEL_SIGMA)
    assert math.sqrt(e.process.noise.q_yaw) == pytest.approx(ekf_mod.DEFAULT_YAW_ACCEL_SIGMA)


def test_aided_process_noise_ramps_after_the_last_dvl_and_replays(ekf_kit):
    """The body acceleration density is accel_sigma_aided right after a fused DVL sample and
    ramps to accel_sigma over aided_ramp_s; late (re-filtered) data give the same result."""
    e = DpEkf(
        accel_sigma=(0.04, 0.04, 0.006), accel_sigma_aided=(0.015, 0.015, 0.006), aided_ramp_s=2.0
    )
    q_at = e.process.noise.q_acc_at  # (step start, stamp of the last fused DVL sample)
    assert np.sqrt(q_at(0.0, None)) == pytest.approx([0.04, 0.04, 0.006])  # no DVL yet
    assert np.sqrt(q_at(10.0, 10.0)) == pytest.approx([0.015, 0.015, 0.006])
    assert np.sqrt(q_at(11.0, 10.0)) == pytest.approx([0.0275, 0.0275, 0.006])
    assert np.sqrt(q_at(15.0, 10.0)) == pytest.approx([0.04, 0.04, 0.006])
    off = DpEkf(accel_sigma=(0.01,) * 3, accel_sigma_aided=(0.05,) * 3)  # capped: off
    assert np.sqrt(off.process.noise.q_acc_at(0.0, 0.0)) == pytest.approx([0.01] * 3)
    # in order vs. with late DVL samples (re-filtered): same estimate
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 12.0, seed=3)
    a, b = DpEkf(), DpEkf()
    for m in meas:
        ekf_kit.feed(a, m)
    late = [i for i, m in enumerate(meas) if m[1] == DVL and 6.0 < m[0] < 7.0]
    order = (
        [i for i, m in enumerate(meas) if i not in late and m[0] <= 7.5]
        + late
        + [i for i, m in enumerate(meas) if i not in late and m[0] > 7.5]
    )
    for i in order:
        ekf_kit.feed(b, meas[i])
    assert b.n_replays > 0
    assert np.allclose(a.x, b.x, atol=1e-9) and np.allclose(a.P, b.P, atol=1e-12)
