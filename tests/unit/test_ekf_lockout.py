"""Gate lock-out recovery: a filter that was driven off cannot stay locked out by its own gate."""
import numpy as np

from rov_ekf.ekf import GATE_LOCKOUT_COUNT, USBL, DpEkf


def _init(ekf):
    R = np.diag([0.15 ** 2, 0.15 ** 2, 0.3 ** 2])
    assert ekf.update_heading(0.0, 0.0, np.radians(0.5) ** 2) is not None
    ekf.update_usbl(0.0, np.array([0.0, 0.0, 5.0]), R)
    ekf.update_depth(0.0, 5.0, 0.02 ** 2)
    assert ekf.initialized
    for k in range(1, 20):                      # settle at rest
        t = float(k)
        ekf.update_dvl(t - 0.5, np.zeros(3), np.eye(3) * 1e-4)
        ekf.update_usbl(t, np.array([0.0, 0.0, 5.0]), R)
        ekf.update_heading(t, 0.0, np.radians(0.5) ** 2)
        ekf.update_depth(t, 5.0, 0.02 ** 2)
    return R


def test_consecutive_gated_fixes_end_in_a_recovery():
    ekf = DpEkf()
    R = _init(ekf)
    n = GATE_LOCKOUT_COUNT[USBL]
    results = []
    for k in range(n + 3):                      # the vehicle really is 3 m north now
        t = 20.0 + k
        ekf.update_dvl(t - 0.5, np.zeros(3), np.eye(3) * 1e-4)
        results.append(ekf.update_usbl(t, np.array([3.0, 0.0, 5.0]), R))
    assert [r.ok for r in results[:n]] == [False] * n
    assert all('gate' in r.reason for r in results[:n])
    assert results[n].ok                          # the recovery fuses it
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 1 and c['gated'] == n
    x, _ = ekf.predict_to(20.0 + n + 2)
    assert abs(x[0] - 3.0) < 0.3


def test_isolated_outliers_do_not_trigger_recovery():
    ekf = DpEkf()
    R = _init(ekf)
    for k in range(30):                           # every other fix is a 5 m outlier
        t = 20.0 + k
        z = np.array([5.0, 0.0, 5.0]) if k % 2 else np.array([0.0, 0.0, 5.0])
        ekf.update_usbl(t, z, R)
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 0 and c['gated'] == 15
    x, _ = ekf.predict_to(50.0)
    assert abs(x[0]) < 0.1
