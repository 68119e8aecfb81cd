"""Gate lock-out recovery: a filter that was driven off cannot stay locked out by its own gate.

The USBL's recovery needs the lock-out to last the recovery window with consistent fixes (the
spoof / multipath / outage cases: test_ekf_usbl_lockout.py)."""

import numpy as np

from rov_ekf.ekf import DEFAULT_USBL_RECOVERY, DVL, EXTRA_DVL_BIAS, GATE_LOCKOUT_COUNT, USBL, DpEkf

#: USBL fixes (1 Hz) gated before the recovery fuses one: the recovery window
N_USBL = int(DEFAULT_USBL_RECOVERY['window_s'])


def _init(ekf):
    R = np.diag([0.15**2, 0.15**2, 0.3**2])
    # a compass heading alone does not initialize the filter: it is kept for the first fix
    r = ekf.update_heading(0.0, 0.0, np.radians(0.5) ** 2)
    assert not r.ok and 'waiting for usbl' in r.reason and not ekf.initialized, r
    ekf.update_usbl(0.0, np.array([0.0, 0.0, 5.0]), R)
    ekf.update_depth(0.0, 5.0, 0.02**2)
    assert ekf.initialized
    for k in range(1, 20):  # settle at rest
        t = float(k)
        ekf.update_dvl(t - 0.5, np.zeros(3), np.eye(3) * 1e-4)
        ekf.update_usbl(t, np.array([0.0, 0.0, 5.0]), R)
        ekf.update_heading(t, 0.0, np.radians(0.5) ** 2)
        ekf.update_depth(t, 5.0, 0.02**2)
    return R


def test_consecutive_gated_fixes_end_in_a_recovery():
    ekf = DpEkf()
    R = _init(ekf)
    n = N_USBL
    results = []
    for k in range(n + 3):  # the vehicle really is 3 m north now
        t = 20.0 + k
        ekf.update_dvl(t - 0.5, np.zeros(3), np.eye(3) * 1e-4)
        results.append(ekf.update_usbl(t, np.array([3.0, 0.0, 5.0]), R))
    assert [r.ok for r in results[:n]] == [False] * n
    assert all('gate' in r.reason for r in results[:n])
    assert results[n].ok  # the recovery fuses it
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 1 and c['gated'] == n
    x, _ = ekf.predict_to(20.0 + n + 2)
    assert abs(x[0] - 3.0) < 0.3


def test_isolated_outliers_do_not_trigger_recovery():
    ekf = DpEkf()
    R = _init(ekf)
    for k in range(30):  # every other fix is a 5 m outlier
        t = 20.0 + k
        z = np.array([5.0, 0.0, 5.0]) if k % 2 else np.array([0.0, 0.0, 5.0])
        ekf.update_usbl(t, z, R)
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 0 and c['gated'] == 15
    x, _ = ekf.predict_to(50.0)
    assert abs(x[0]) < 0.1


def test_recovery_with_late_fixes_counts_past_the_buffer():
    """The live USBL arrives ~0.5 s late, so every fix is re-filtered from the buffer; the run of
    gated fixes must be counted across entries already pruned from the 3 s buffer (a 1 s fix
    period leaves fewer than the recovery's fixes in it). Before that, a filter whose position
    had been driven off (a saturating current step) rejected the USBL for good."""
    ekf = DpEkf(buffer_s=1.5)
    R = _init(ekf)
    n = N_USBL
    results = []
    for k in range(n + 3):  # the vehicle really is 3 m north now
        t = 20.0 + k
        for j in range(1, 6):  # DVL at 5 Hz up to t + 0.4, then the late fix
            ekf.update_dvl(t - 0.6 + 0.2 * j, np.zeros(3), np.eye(3) * 1e-4)
        results.append(ekf.update_usbl(t, np.array([3.0, 0.0, 5.0]), R))
    assert [r.ok for r in results[:n]] == [False] * n, [r.reason for r in results]
    assert results[n].ok, results[n].reason
    assert ekf.counters()[USBL]['lockout_recoveries'] == 1
    x, _ = ekf.predict_to(20.0 + n + 2)
    assert abs(x[0] - 3.0) < 0.3


def test_dvl_recovery_does_not_move_the_bias_states():
    """A sudden velocity change that locks the DVL out is a velocity error: the recovery widens
    the velocity, not the DVL bias states (which would absorb the change and take minutes of
    their slow random walk to unlearn it)."""
    ekf = DpEkf(extra_states=EXTRA_DVL_BIAS)
    R = _init(ekf)
    n = GATE_LOCKOUT_COUNT[DVL]
    v = np.array([0.4, 0.0, 0.0])  # pushed north at 0.4 m/s from t = 20
    res = []
    for k in range(1, 51):  # 10 s of DVL at 5 Hz, USBL at 1 Hz
        t = 20.0 + 0.2 * k
        res.append(ekf.update_dvl(t, v, np.eye(3) * 1e-4))
        if k % 5 == 0:
            ekf.update_usbl(t, np.array([0.4 * (t - 20.0), 0.0, 5.0]), R)
    assert not all(r.ok for r in res[:n])  # the step was gated first ...
    assert ekf.counters()[DVL]['lockout_recoveries'] >= 1  # ... then recovered
    x, _ = ekf.predict_to(30.0)
    assert abs(x[4] - 0.4) < 0.02, x[4]
    assert np.all(np.abs(x[8:10]) < 0.01), x[8:10]


def test_dvl_recovery_widens_the_position_so_the_usbl_is_not_locked_out_in_turn():
    """While the DVL was locked out (a velocity step, the saturation scenario's current step) the
    position integrated the wrong velocity: its recovery widens the position by that integral
    too, so the (right) USBL fixes are fused at once instead of waiting for the USBL
    lock-out's recovery window."""
    ekf = DpEkf(extra_states=EXTRA_DVL_BIAS)
    R = _init(ekf)
    v = np.array([0.8, 0.0, 0.0])  # pushed north at 0.8 m/s from t = 20
    for k in range(1, 51):  # 10 s of DVL at 5 Hz, USBL at 1 Hz
        t = 20.0 + 0.2 * k
        ekf.update_dvl(t, v, np.eye(3) * 1e-4)
        if k % 5 == 0:
            ekf.update_usbl(t, np.array([0.8 * (t - 20.0), 0.0, 5.0]), R)
    assert ekf.counters()[DVL]['lockout_recoveries'] >= 1
    c = ekf.counters()[USBL]
    assert c['gated'] <= 2 and c['lockout_recoveries'] == 0, c  # the 2 s of the DVL's lock-out
    assert not ekf.position_alarm()['active']
    x, _ = ekf.predict_to(30.0)
    assert abs(x[0] - 8.0) < 0.2, x[0]


def test_a_stuck_depth_sensor_is_rejected_until_it_changes():
    from rov_ekf.ekf import DEPTH, STUCK_SAMPLES

    ekf = DpEkf()
    R = _init(ekf)  # 20 identical depth readings: not yet stuck
    assert ekf.stuck() == []
    n = STUCK_SAMPLES[DEPTH]
    res = []
    for k in range(n):
        t = 20.0 + 0.1 * (k + 1)
        if k % 10 == 0:
            ekf.update_usbl(t, np.array([0.0, 0.0, 5.0]), R)
        res.append(ekf.update_depth(t, 5.0, 0.02**2))
    stuck = [r for r in res if 'stuck' in r.reason]
    assert stuck and not any(r.ok for r in stuck) and ekf.stuck() == [DEPTH]
    assert ekf.stats[DEPTH].stuck == len(stuck)
    assert ekf.update_depth(30.0, 5.01, 0.02**2).ok  # a new value: fused again
    assert ekf.stuck() == []


def _velocity_step(ekf, R, v, n=25, outlier_every=None):
    """DVL at 5 Hz of a vehicle pushed to velocity v from t = 20 (USBL at 1 Hz along), or, with
    outlier_every, at rest with every outlier_every-th DVL sample a 0.5 m/s ghost."""
    res = []
    for k in range(1, n + 1):
        t = 20.0 + 0.2 * k
        if outlier_every:
            z = np.array([0.5, 0.0, 0.0]) if k % outlier_every == 0 else np.zeros(3)
            pos = 0.0
        else:
            z, pos = v, v[0] * (t - 20.0)
        res.append(ekf.update_dvl(t, z, np.eye(3) * 1e-4))
        if k % 5 == 0:
            ekf.update_usbl(t, np.array([pos, 0.0, 5.0]), R)
    return res


def test_dvl_pair_rule_ends_a_lockout_at_the_second_sample():
    """DP off or a current step: every DVL sample disagrees with the kinematic prediction, but
    consecutive samples agree with each other: the second one is fused by the recovery, not the
    tenth (scripts/dvl_gate.py)."""
    ekf = DpEkf()
    R = _init(ekf)
    res = _velocity_step(ekf, R, np.array([0.4, 0.0, 0.0]))
    assert not res[0].ok and res[1].ok, [r.reason for r in res[:3]]
    c = ekf.counters()[DVL]
    assert c['pair_recoveries'] >= 1 and c['gated'] <= 2, c
    x, _ = ekf.predict_to(25.0)
    assert abs(x[4] - 0.4) < 0.02


def test_dvl_pair_rule_off_is_the_count_rule():
    ekf = DpEkf()
    ekf.dvl_pair_recovery = False
    R = _init(ekf)
    res = _velocity_step(ekf, R, np.array([0.4, 0.0, 0.0]))
    n = GATE_LOCKOUT_COUNT[DVL]
    assert [r.ok for r in res[:n]] == [False] * n and res[n].ok
    assert ekf.counters()[DVL]['pair_recoveries'] == 0


def test_dvl_pair_rule_leaves_isolated_outliers_gated():
    """A wild sample between good ones never agrees with its neighbour: it stays gated."""
    ekf = DpEkf()
    R = _init(ekf)
    res = _velocity_step(ekf, R, None, n=30, outlier_every=3)
    ghosts = res[2::3]
    assert ghosts and not any(r.ok for r in ghosts)
    c = ekf.counters()[DVL]
    assert c['pair_recoveries'] == 0 and c['lockout_recoveries'] == 0
    x, _ = ekf.predict_to(26.0)
    assert abs(x[4]) < 0.02
