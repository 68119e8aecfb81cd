"""The EKF's lean fuse gives what the numpy forms give, bit for bit (rov_ekf.ekf: the selection
innovation, the symmetrization, the NIS through solve's gufunc), and the late-USBL replay is
measured on its own (rov_bringup.twin_check.replay_cost)."""

import math

import numpy as np
import pytest

from rov_ekf import ekf as ekf_mod
from rov_ekf.layout import SENSORS


def _spd(rng, n):
    a = rng.standard_normal((n, n)) * rng.uniform(1e-4, 1e3)
    return a @ a.T + np.eye(n) * 1e-9


def test_selection_matrices_are_found():
    f = ekf_mod.DpEkf(extra_states='dvl_bias')
    kinds = {s: f._H(s, tuple(range(f._Hs[s].shape[0])))[4] is not None for s in SENSORS}
    # the DVL measures u + b_u: not a selection; the others pick states
    assert kinds == {'usbl': True, 'dvl': False, 'depth': True, 'compass': True}


def test_select_innovation_equals_matrix_form():
    rng = np.random.default_rng(7)
    f = ekf_mod.DpEkf(extra_states='dvl_bias')
    for s in ('usbl', 'depth', 'compass'):
        H, HT, _, _, sel = f._H(s, tuple(range(f._Hs[s].shape[0])))
        m = H.shape[0]
        for _ in range(500):
            P, x = _spd(rng, 10), rng.standard_normal(10) * 50.0
            z, R = rng.standard_normal(m) * 50.0, _spd(rng, m)
            y, S = ekf_mod._select_innovation(z, x, P, R, sel[0])
            assert np.array_equal(y, z - H @ x)
            assert np.array_equal(S, H @ P @ HT + R)


def test_symmetrize_equals_numpy():
    rng = np.random.default_rng(8)
    for _ in range(500):
        P = rng.standard_normal((10, 10)) * rng.uniform(1e-6, 1e6)
        assert np.array_equal(ekf_mod._symmetrize(P), 0.5 * (P + P.T))


def test_nis_equals_solve_and_singular_is_inf():
    rng = np.random.default_rng(9)
    for _ in range(500):
        S, y = _spd(rng, 3), rng.standard_normal(3)
        assert ekf_mod._nis(S, y) == float(y @ np.linalg.solve(S, y))
    assert ekf_mod._nis(np.zeros((3, 3)), np.ones(3)) == math.inf


@pytest.mark.parametrize('late', [False, True])
def test_fuse_counts_as_before(late):
    """A replayed entry is uncounted and counted again: the counters of an in-order and a
    late arrival of the same measurements agree."""
    f = ekf_mod.DpEkf()
    f.update_usbl(0.0, np.array([1.0, 2.0, 5.0]), np.eye(3) * 0.04)
    f.update_heading(0.0, 0.1, 1e-4)
    f.update_dvl(0.2, np.array([0.1, 0.0, 0.0]), np.eye(3) * 1e-4)
    fixes = [(0.5, np.array([1.02, 2.0, 5.0])), (0.4, np.array([1.01, 2.0, 5.0]))]
    for t, p in fixes if late else sorted(fixes, key=lambda q: q[0]):
        f.update_usbl(t, p, np.eye(3) * 0.04)
    f.update_depth(0.6, 5.0, 1e-4)
    c = f.counters()
    assert c['usbl']['accepted'] == 3 and c['depth']['accepted'] == 1
    assert f.n_replays == (1 if late else 0)


def test_replay_cost_measures_the_replays():
    from rov_bringup import twin_check

    r = twin_check.replay_cost(duration_s=12.0)
    assert r['n'] >= 5  # a late USBL fix about once a second
    assert 0.0 < r['median_us'] <= r['max_us']
    assert r['entries_median'] >= 1
