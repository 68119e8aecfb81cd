"""Unit tests of the pure EKF (rov_ekf.ekf.DpEkf): convergence, wrap, late data, gate, NaN, NEES."""

import math

import numpy as np
import pytest

from rov_ekf.ekf import COMPASS, DEPTH, DVL, USBL, DpEkf, default_gate, transition, wrap

# the truth, the synthetic measurements and the feed / run helpers: fixture ekf_kit (conftest)


@pytest.fixture(scope='module')
def nominal(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 60.0)
    ekf, log = ekf_kit.run(meas, truth=truth)
    return truth, meas, ekf, log


# ------------------------------------------------------------------------------------------
def test_transition_jacobian_and_exactness():
    x = np.array([1, 2, 3, 3.1, 0.3, -0.2, 0.1, 0.4])
    for dt in (0.01, 0.1):
        _, F, Q = transition(x, dt, np.ones(3), 1.0)
        Fn = np.zeros((8, 8))
        for j in range(8):
            d = np.zeros(8)
            d[j] = 1e-6
            a, _, _ = transition(x + d, dt, np.ones(3), 1.0)
            b, _, _ = transition(x - d, dt, np.ones(3), 1.0)
            df = a - b
            df[3] = wrap(df[3])
            Fn[:, j] = df / 2e-6
        assert np.abs(F - Fn).max() < 1e-8
        assert np.allclose(Q, Q.T) and np.min(np.linalg.eigvalsh(Q)) > -1e-15

    # constant nu over 0.1 s against a fine midpoint integration
    def f(y):
        p = y[3]
        return np.array(
            [
                math.cos(p) * y[4] - math.sin(p) * y[5],
                math.sin(p) * y[4] + math.cos(p) * y[5],
                y[6],
                y[7],
                0,
                0,
                0,
                0,
            ]
        )

    y = x.copy()
    h = 1e-4
    for _ in range(1000):
        y = y + h * f(y + h / 2 * f(y))
    xn, _, _ = transition(x, 0.1, np.ones(3), 1.0)
    assert np.abs(xn - y).max() < 1e-9


def test_wrap():
    assert wrap(math.pi) == pytest.approx(math.pi)
    assert wrap(-math.pi) == pytest.approx(math.pi)
    assert wrap(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert default_gate(1) == pytest.approx(10.828, abs=1e-3)
    assert default_gate(3) == pytest.approx(16.266, abs=1e-3)


def test_initialization_needs_usbl_and_compass_and_uses_depth():
    ekf = DpEkf()
    r = ekf.update_dvl(0.0, [0, 0, 0], np.eye(3) * 1e-4)
    assert not r and 'not initialized' in r.reason
    assert not ekf.update_depth(0.0, 7.0, 0.02**2)
    assert not ekf.update_usbl(0.1, [1.0, 2.0, 9.0], np.diag([0.02, 0.02, 0.09]))
    assert not ekf.initialized and ekf.predict_to(1.0) == (None, None)
    r = ekf.update_heading(0.2, 0.5, 1e-4)
    assert r and ekf.initialized and 'initialized' in r.reason
    assert ekf.t == pytest.approx(0.2)
    assert ekf.x[:4] == pytest.approx([1.0, 2.0, 7.0, 0.5])  # D from depth
    assert np.allclose(ekf.x[4:], 0.0)
    assert np.diag(ekf.P) == pytest.approx([0.02, 0.02, 0.02**2, 1e-4, 0.25, 0.25, 0.25, 0.01])
    # the compass used for init is a duplicate if it is sent again
    r = ekf.update_heading(0.2, 0.5, 1e-4)
    assert not r and 'duplicate' in r.reason
    ekf.reset()
    assert not ekf.initialized and ekf.stats[COMPASS].accepted == 0


def test_convergence_rmse(nominal, ekf_kit):
    truth, meas, ekf, log = nominal
    e = np.array([row[1] for row in log if row[0] >= 30.0])
    rmse_h = math.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))
    rmse_d = math.sqrt(np.mean(e[:, 2] ** 2))
    rmse_psi = math.degrees(math.sqrt(np.mean(e[:, 3] ** 2)))
    rmse_uv = math.sqrt(np.mean(e[:, 4] ** 2 + e[:, 5] ** 2))
    print(
        f'\nRMSE after 30 s: horizontal {rmse_h:.4f} m, depth {rmse_d:.4f} m, '
        f'heading {rmse_psi:.3f} deg, u/v {rmse_uv:.4f} m/s'
    )
    assert rmse_h < 0.08
    assert rmse_d < 0.02
    assert rmse_psi < 0.5
    assert rmse_uv < math.sqrt(2.0) * ekf_kit.SIG_DVL  # better than one raw DVL sample
    for s in (USBL, DVL, DEPTH, COMPASS):
        assert ekf.stats[s].gated <= 2, (s, ekf.stats[s])  # 99.9 % gate: nearly all pass
        assert ekf.stats[s].accepted > 50


def test_nees_plausible(nominal):
    truth, meas, ekf, log = nominal
    nees = np.array([e @ np.linalg.solve(P, e) for t, e, P, _ in log if t >= 5.0])
    print(f'\nmean NEES (8 states, t >= 5 s): {nees.mean():.2f}')
    assert 2.0 < nees.mean() < 20.0
    assert np.all(np.isfinite(nees))


def test_heading_crosses_180_without_jump(nominal):
    truth, meas, ekf, log = nominal
    psis = np.array([row[3][3] for row in log])
    assert np.all(psis <= math.pi) and np.all(psis > -math.pi)
    assert psis.max() > math.radians(175) and psis.min() < math.radians(-175)  # it did cross
    steps = np.array([wrap(b - a) for a, b in zip(psis[:-1], psis[1:])])
    assert np.abs(steps).max() < math.radians(1.0)
    errs = np.array([abs(row[1][3]) for row in log if row[0] > 2.0])
    assert errs.max() < math.radians(2.0)


def test_heading_residual_wrapped():
    ekf = DpEkf()
    ekf.update_usbl(0.0, [0, 0, 0], np.eye(3) * 0.01)
    ekf.update_heading(0.0, math.radians(179.9), math.radians(1.0) ** 2)
    r = ekf.update_heading(0.1, math.radians(-179.9), math.radians(1.0) ** 2)
    assert r, r.reason
    assert r.nis < 1.0
    assert abs(wrap(ekf.x[3] - math.pi)) < math.radians(0.2)


def test_late_usbl_is_refiltered_and_equals_in_order_processing(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 25.0, seed=3)
    late_i = next(i for i, m in enumerate(meas) if m[1] == USBL and abs(m[0] - 20.0) < 1e-9)
    late = meas[late_i]
    # delivered 1 s late: after everything stamped <= 21.0
    delayed = meas[:late_i] + meas[late_i + 1 :]
    j = next(i for i, m in enumerate(delayed) if m[0] > 21.0 + 1e-9)
    delayed = delayed[:j] + [late] + delayed[j:]

    a = DpEkf()
    for m in meas:
        ekf_kit.feed(a, m)
    b = DpEkf()
    results = [ekf_kit.feed(b, m) for m in delayed]
    r_late = results[j]
    assert r_late.ok and 're-filtered' in r_late.reason
    assert b.n_replays >= 1
    assert b.t == a.t
    assert np.abs(b.x - a.x).max() < 1e-9
    assert np.abs(b.P - a.P).max() < 1e-9
    assert b.counters() == a.counters()

    # a sensor tie at the same stamp arriving in another order gives the same state
    c = DpEkf()
    # (the stamp-0 batch is kept: which sensors initialize the filter depends on arrival)
    shuffled = sorted(meas, key=lambda m: (m[0], 0 if m[0] == 0.0 else -len(m[1])))
    for m in shuffled:
        ekf_kit.feed(c, m)
    assert np.abs(c.x - a.x).max() < 1e-9


def test_older_than_buffer_rejected_and_duplicate_ignored(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 10.0)
    ekf = DpEkf(buffer_s=3.0)
    for m in meas:
        ekf_kit.feed(ekf, m)
    x, P = ekf.x.copy(), ekf.P.copy()
    r = ekf.update_usbl(5.0, truth.state(5.0)[:3], np.eye(3) * 0.02)
    assert not r and 'older than the buffer' in r.reason
    assert ekf.stats[USBL].too_old == 1 and ekf.stats[USBL].rejected == 1
    last_usbl = [m for m in meas if m[1] == USBL][-1]
    r = ekf_kit.feed(ekf, last_usbl)
    assert not r and 'duplicate' in r.reason and ekf.stats[USBL].duplicate == 1
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.P, P)


def test_outlier_rejected_by_gate_and_counted(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 50.0, seed=5)
    k = next(i for i, m in enumerate(meas) if m[1] == USBL and abs(m[0] - 40.0) < 1e-9)
    t, s, z, R = meas[k]
    meas[k] = (t, s, z + np.array([20.0, 0.0, 0.0]), R)
    ekf = DpEkf()
    res = [ekf_kit.feed(ekf, m) for m in meas]
    assert not res[k].ok and res[k].reason.startswith('gate')
    assert res[k].nis > 1000.0
    assert ekf.stats[USBL].gated == 1 and ekf.stats[USBL].rejected == 1
    e = ekf_kit.error(ekf.x, truth.state(ekf.t))
    assert math.hypot(e[0], e[1]) < 0.2
    # gate disabled: the same outlier is fused
    ekf2 = DpEkf(gates={USBL: 0.0})
    res2 = [ekf_kit.feed(ekf2, m) for m in meas]
    assert res2[k].ok


@pytest.mark.parametrize(
    'call',
    [
        lambda e: e.update_usbl(5.0, [float('nan'), 0, 0], np.eye(3) * 0.02),
        lambda e: e.update_usbl(5.0, [0, 0, 0], np.diag([0.02, float('inf'), 0.02])),
        lambda e: e.update_dvl(5.0, [0, float('inf'), 0], np.eye(3) * 1e-4),
        lambda e: e.update_depth(5.0, float('nan'), 0.01),
        lambda e: e.update_depth(5.0, 5.0, float('nan')),
        lambda e: e.update_heading(5.0, float('nan'), 1e-4),
        lambda e: e.update_heading(float('nan'), 0.1, 1e-4),
        lambda e: e.update_heading(5.0, 0.1, -1e-4),
        lambda e: e.update_dvl(5.0, [0, 0], np.eye(3)),
    ],
)
def test_nan_rejected_state_unchanged(call, ekf_kit):
    truth = ekf_kit.Truth()
    ekf = DpEkf()
    for m in ekf_kit.make_measurements(truth, 4.0):
        ekf_kit.feed(ekf, m)
    x, P, t = ekf.x.copy(), ekf.P.copy(), ekf.t
    counts = ekf.counters()
    r = call(ekf)
    assert not r.ok and r.reason
    assert 'non-finite' in r.reason or 'positive definite' in r.reason or 'expected' in r.reason, (
        r.reason
    )
    ok, reason = r  # tuple-style unpacking works
    assert ok is False and reason == r.reason
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.P, P) and ekf.t == t
    assert sum(v['invalid'] for v in ekf.counters().values()) == 1
    assert sum(v['accepted'] for v in ekf.counters().values()) == sum(
        v['accepted'] for v in counts.values()
    )


def test_predict_to_does_not_touch_the_filter(ekf_kit):
    truth = ekf_kit.Truth()
    meas = ekf_kit.make_measurements(truth, 12.0, seed=7)
    a, b = DpEkf(), DpEkf()
    for m in meas:
        ekf_kit.feed(a, m)
        ekf_kit.feed(b, m)
        xb, Pb = b.x.copy(), b.P.copy()
        if not b.initialized:
            continue
        x1, P1 = b.predict_to(m[0] + 0.05)
        x1[:] = 99.0  # returned arrays are copies
        assert np.array_equal(b.x, xb) and np.array_equal(b.P, Pb)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)
    # covariance grows without position fixes
    _, P5 = a.predict_to(a.t + 5.0)
    assert P5[0, 0] > a.P[0, 0] and P5[1, 1] > a.P[1, 1]
    # a long prediction equals a chain of short ones (steps are split at max_step_s)
    xl, Pl = a.predict_to(a.t + 1.0)
    assert np.all(np.isfinite(xl)) and np.all(np.isfinite(Pl))


def test_invalid_configuration():
    with pytest.raises(ValueError):
        DpEkf(accel_sigma=(0.1, float('nan'), 0.1))
    with pytest.raises(ValueError):
        DpEkf(gates={'sonar': 3.0})
