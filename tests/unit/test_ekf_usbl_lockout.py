"""USBL lock-out (issue "Faults survived, nothing lost"): the EKF never follows a persistent
position jump that the DVL-propagated motion contradicts; it raises the alarm and dead-reckons.

Each case runs the pure filter (the node's default 10 states) on the ekf_kit truth (a drifting,
turning vehicle) with the live timing: the USBL at 1 Hz delivered 0.5 s late (re-filtered from
its stamp), the DVL with the field prior bias of 3 mm/s, and the estimate read at 10 Hz through
predict_to (what the node publishes).
"""

import math

import numpy as np

from rov_ekf.ekf import DEFAULT_USBL_RECOVERY, EXTRA_DVL_BIAS, USBL, DpEkf

LATENCY = 0.5
DVL_BIAS = np.array([0.003, -0.002, 0.0])
W = DEFAULT_USBL_RECOVERY['window_s']


def _stream(ekf_kit, truth, t_end, usbl=None, extra=(), seed=1):
    """Arrival-ordered (arrival, t, sensor, z, R). usbl(t, z) -> z or None (dropped) edits the
    genuine fixes; extra: more (arrival, t, sensor, z, R) (a second publisher)."""
    out = []
    for t, s, z, R in ekf_kit.make_measurements(truth, t_end, seed=seed):
        if s == USBL:
            z = z if usbl is None else usbl(t, z)
            if z is None:
                continue
            out.append((t + LATENCY, t, s, z, R))
        elif s == 'dvl':
            out.append((t, t, s, z + DVL_BIAS, R))
        else:
            out.append((t, t, s, z, R))
    out += list(extra)
    out.sort(key=lambda m: m[0])
    return out


def _run(ekf_kit, truth, stream, ekf=None, t_end=None, hook=None):
    """Feed in arrival order; at every 0.1 s log (t, horizontal error, x, P, alarm)."""
    ekf = ekf or DpEkf(extra_states=EXTRA_DVL_BIAS)
    t_end = t_end if t_end is not None else stream[-1][0]
    log, i = [], 0
    for k in range(int(round(t_end * 10)) + 1):
        t = 0.1 * k
        while i < len(stream) and stream[i][0] <= t + 1e-9:
            a, ts, s, z, R = stream[i]
            if hook is not None:
                hook(ekf, stream[i])
            ekf_kit.feed(ekf, (ts, s, z, R))
            i += 1
        if ekf.initialized:
            x, P = ekf.predict_to(t)
            e = x[:2] - truth.state(t)[:2]
            log.append((t, float(np.hypot(*e)), x, P, ekf.position_alarm()))
    return ekf, log


def _window(log, t0, t1):
    return [r for r in log if t0 <= r[0] <= t1]


def test_spoof_interleaved_at_50_hz_is_never_followed(ekf_kit):
    """A second publisher on sensors/usbl: fixes 30 m off at 50 Hz for 10 s, stamped on the
    node clock (so every genuine fix's stamp is taken by a spoofed one first), interleaved with
    the genuine 1 Hz fixes. Before: the lock-out recovery fused a spoofed fix after 3 gated
    ones, and the estimate went ~30 m off. Now: error < 1 m, alarm while it lasts, no recovery,
    the genuine fixes keep being fused."""
    truth = ekf_kit.Truth()
    off = np.array([21.2, 21.2, 0.0])  # 30 m
    R = np.diag([0.15**2, 0.15**2, 0.3**2])
    spoof = []
    for k in range(500):
        ts = 60.0 + 0.02 * k
        spoof.append((ts, ts, USBL, truth.state(ts)[:3] + off, R))
    ekf, log = _run(ekf_kit, truth, _stream(ekf_kit, truth, 100.0, extra=spoof))
    during = _window(log, 60.0, 80.0)
    err = max(r[1] for r in during)
    print(f'\nspoof: max horizontal error {err:.3f} m')
    assert err < 1.0
    assert all(r[4]['active'] for r in _window(log, 61.0, 79.0))
    assert 'USBL rejected' in _window(log, 65.0, 65.0)[0][4]['reason']
    assert not any(r[4]['active'] for r in _window(log, 82.0, 100.0))
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 0
    assert c['gated'] >= 495  # the spoofed ones (a few genuine outliers may add)
    assert ekf.stats[USBL].conflicting >= 9  # the genuine fixes stamped like a spoofed one
    assert c['accepted'] >= 95  # ... were fused anyway


def test_multipath_burst_of_10_s_is_rejected_and_alarmed(ekf_kit):
    """The genuine fixes of 10 s replaced by a stable 5 m multipath ghost: not followed."""
    truth = ekf_kit.Truth()

    def ghost(t, z):
        return z + np.array([3.0, 4.0, 0.0]) if 60.0 <= t < 70.0 else z

    ekf, log = _run(ekf_kit, truth, _stream(ekf_kit, truth, 100.0, usbl=ghost))
    err = max(r[1] for r in _window(log, 60.0, 100.0))
    print(f'\nmultipath: max horizontal error {err:.3f} m')
    assert err < 1.0
    assert all(r[4]['active'] for r in _window(log, 63.0, 79.0))
    assert not any(r[4]['active'] for r in _window(log, 82.0, 100.0))
    assert ekf.counters()[USBL]['lockout_recoveries'] == 0
    assert max(r[1] for r in _window(log, 75.0, 100.0)) < 0.3  # the genuine fixes fused again


def test_outage_of_60_s_reconverges_within_3_sigma(ekf_kit):
    """60 s without USBL: dead reckoning on DVL (3 mm/s bias) + compass, covariance growing.
    The first genuine fix back is far from the drifted estimate in metres but not in sigma: the
    Mahalanobis gate accepts it, and the estimate jumps by less than 3 sigma of the covariance
    before it."""
    truth = ekf_kit.Truth()
    stream = _stream(ekf_kit, truth, 140.0, usbl=lambda t, z: None if 60.0 <= t < 120.0 else z)
    first = next(m for m in stream if m[2] == USBL and m[1] >= 120.0)
    seen = {}

    def hook(ekf, m):
        if m is first:
            seen['before'] = ekf.predict_to(m[0])

    ekf, log = _run(ekf_kit, truth, stream, hook=hook)
    x0, P0 = seen['before']
    x1, _ = ekf.predict_to(first[0])  # the fix was the last thing fed at that arrival time
    after = next(r for r in log if r[0] >= first[0] - 1e-9)
    x1 = after[2]
    j = x1[:2] - x0[:2]
    Ph = P0[:2, :2]
    m = float(math.sqrt(j @ np.linalg.solve(Ph, j)))
    sig_h = float(math.sqrt(np.trace(Ph)))
    e0 = x0[:2] - truth.state(first[0])[:2]
    print(
        f'\noutage: drift {np.hypot(*e0):.3f} m, sigma_h {sig_h:.3f} m, jump {np.hypot(*j):.3f} m'
        f' = {np.hypot(*j) / sig_h:.2f} sigma_h, Mahalanobis {m:.2f}'
    )
    assert ekf.counters()[USBL]['gated'] <= 2 and ekf.counters()[USBL]['lockout_recoveries'] == 0
    assert m <= 3.0 and np.hypot(*j) <= 3.0 * sig_h
    assert max(r[1] for r in _window(log, 125.0, 140.0)) < 0.3
    assert not any(r[4]['active'] for r in _window(log, 60.0, 140.0))


def test_true_persistent_jump_is_accepted_after_the_window(ekf_kit):
    """The fixes jump 3 m for good (the transceiver re-surveyed, or a filter driven off by a
    start-up transient) and stay consistent with each other and with the DVL motion: the alarm
    is raised, the estimate holds on dead reckoning for the recovery window, then follows."""
    truth = ekf_kit.Truth()
    jump = np.array([3.0, 0.0, 0.0])
    stream = _stream(ekf_kit, truth, 110.0, usbl=lambda t, z: z + jump if t >= 60.0 else z)
    ekf, log = _run(ekf_kit, truth, stream)
    c = ekf.counters()[USBL]
    assert c['lockout_recoveries'] == 1
    assert max(r[1] for r in _window(log, 60.0, 60.0 + W - 1.0)) < 1.0  # not before the window
    assert all(r[4]['active'] for r in _window(log, 63.0, 60.0 + W))
    off = [float(np.hypot(*(r[2][:2] - truth.state(r[0])[:2] - jump[:2]))) for r in log]
    late = [o for r, o in zip(log, off) if r[0] >= 60.0 + W + 3.0]
    print(f'\ntrue jump: error to the jumped fixes {max(late):.3f} m after the window')
    assert max(late) < 0.3
    assert 'recovered' in ekf.position_alarm()['verdict'] or not ekf.position_alarm()['locked_out']


def test_jump_that_the_dvl_motion_contradicts_stays_locked_out(ekf_kit):
    """Fixes that agree with each other but move 0.1 m/s against the DVL (a ghost dragging
    off, or a spoofer walking the fix): never fused, the alarm stays up, dead reckoning."""
    truth = ekf_kit.Truth()

    def drag(t, z):
        return z + np.array([2.0 + 0.1 * (t - 60.0), 0.0, 0.0]) if t >= 60.0 else z

    ekf, log = _run(ekf_kit, truth, _stream(ekf_kit, truth, 130.0, usbl=drag))
    assert ekf.counters()[USBL]['lockout_recoveries'] == 0
    assert max(r[1] for r in _window(log, 60.0, 130.0)) < 1.0
    a = ekf.position_alarm()
    assert a['active'] and a['locked_out'] and 'inconsistent' in a['verdict'], a


def test_late_fixes_decide_the_recovery_across_the_pruned_buffer(ekf_kit):
    """The lock-out state is kept per buffered entry: a 1.5 s buffer (shorter than the fix
    period plus latency) re-decides every late fix exactly, and the in-order and the late
    stream take the same decisions."""
    truth = ekf_kit.Truth()
    jump = np.array([0.0, -3.0, 0.0])
    stream = _stream(ekf_kit, truth, 100.0, usbl=lambda t, z: z + jump if t >= 40.0 else z)
    in_order = sorted(stream, key=lambda m: (m[1], m[2] != USBL))
    in_order = [(t, t, s, z, R) for _, t, s, z, R in in_order]
    ekf_late, _ = _run(ekf_kit, truth, stream, ekf=DpEkf(extra_states=EXTRA_DVL_BIAS, buffer_s=1.5))
    ekf_now, _ = _run(ekf_kit, truth, in_order, ekf=DpEkf(extra_states=EXTRA_DVL_BIAS))
    for ekf in (ekf_late, ekf_now):
        c = ekf.counters()[USBL]
        assert c['lockout_recoveries'] == 1, c
        x, _ = ekf.predict_to(100.0)
        assert abs(x[1] - truth.state(100.0)[1] - jump[1]) < 0.3
    assert ekf_late.counters()[USBL]['gated'] == ekf_now.counters()[USBL]['gated']


def test_a_silence_does_not_shorten_the_window(ekf_kit):
    """3 ghost fixes, 30 s without USBL, then the ghost again: the recovery needs the window
    covered by fixes, not min_fixes of them after a silence (the genuine fix would be far by
    then, the ghost must not win in 5 s)."""
    truth = ekf_kit.Truth()
    g = np.array([4.0, 0.0, 0.0])

    def usbl(t, z):
        if 60.0 <= t < 63.0 or 93.0 <= t < 100.0:
            return z + g
        return None if 63.0 <= t < 93.0 else z

    ekf, log = _run(ekf_kit, truth, _stream(ekf_kit, truth, 100.0, usbl=usbl))
    assert ekf.counters()[USBL]['lockout_recoveries'] == 0
    assert max(r[1] for r in _window(log, 60.0, 100.0)) < 1.5


def test_recovery_parameters_are_validated():
    ekf = DpEkf()
    ekf.set_usbl_recovery(window_s=5.0, min_fixes=3)
    assert ekf.usbl_recovery['window_s'] == 5.0 and ekf.usbl_recovery['min_fixes'] == 3
    for bad in (
        dict(window_s=-1.0),
        dict(min_fixes=1),
        dict(gate=0.0),
        dict(alarm_hold_s=math.nan),
    ):
        try:
            ekf.set_usbl_recovery(**bad)
        except ValueError:
            pass
        else:
            raise AssertionError(bad)
    assert ekf.usbl_recovery['window_s'] == 5.0  # a rejected set changes nothing
