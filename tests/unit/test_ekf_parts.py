"""The EKF's parts on their own (rov_ekf.layout, process, checks, history, lockout, stats,
initial): each is pure and driven here without the filter around it."""

import math

import numpy as np
import pytest

from rov_ekf.checks import SensorConfig, StuckDetector, validate, validate_input
from rov_ekf.history import Entry, History
from rov_ekf.initial import Initializer
from rov_ekf.layout import (
    COMPASS,
    DEPTH,
    DVL,
    EXTRA_DVL_BIAS,
    EXTRA_NONE,
    IX_X1,
    IX_X2,
    USBL,
    measurement_matrices,
)
from rov_ekf.lockout import (
    DEFAULT_USBL_RECOVERY,
    GATE_LOCKOUT_COUNT,
    Lockout,
    UsblLock,
    position_alarm,
    usbl_recovery_config,
    usbl_step,
    widening,
)
from rov_ekf.process import (
    KINEMATIC,
    InputBuffer,
    ProcessModel,
    ProcessNoise,
    extra_noise,
    transition,
)
from rov_ekf.stats import SensorStats, count, counters, new_stats, reject


def _model(max_step_s=0.1, extra=EXTRA_NONE):
    noise = ProcessNoise()
    noise.set((0.04, 0.04, 0.05), 0.016, (0.015, 0.015, 0.05), 2.0)
    return ProcessModel(KINEMATIC, extra, None, noise, 0.0, max_step_s)


def test_dvl_bias_adds_to_the_measured_velocity():
    H = measurement_matrices(EXTRA_DVL_BIAS)
    assert H[DVL].shape == (3, 10) and H[DVL][0, IX_X1] == H[DVL][1, IX_X2] == 1.0
    assert measurement_matrices(EXTRA_NONE)[USBL].shape == (3, 8)


def test_propagate_is_the_chain_of_steps_it_splits_the_span_into():
    pm = _model(max_step_s=0.1)
    x = np.array([1.0, 2.0, 3.0, 0.4, 0.3, -0.1, 0.02, 0.05])
    P = np.eye(8) * 0.01
    steps = list(pm.steps(x, 5.0, 0.25, None))
    assert len(steps) == 3  # 0.25 s in steps of at most 0.1 s: 3 equal ones
    xs, Ps = x, P
    for _k in range(3):
        xs, F, Q = transition(xs, 0.25 / 3, pm.noise.q_acc, pm.noise.q_yaw)
        Ps = np.dot(F, Ps).dot(F.T) + Q
    xp, Pp = pm.propagate(x, P, 5.0, 0.25, None)
    assert np.array_equal(xp, xs) and np.array_equal(Pp, Ps)
    assert np.array_equal(steps[-1][0], xs)


def test_process_noise_ramps_from_the_aided_density_and_is_validated_whole():
    n = ProcessNoise()
    n.set((0.04, 0.04, 0.05), 0.016, (0.015, 0.015, 0.05), 2.0)
    assert np.sqrt(n.q_acc_at(3.0, None)) == pytest.approx([0.04, 0.04, 0.05])
    assert np.sqrt(n.q_acc_at(3.0, 2.0)) == pytest.approx([0.0275, 0.0275, 0.05])
    with pytest.raises(ValueError):
        n.set((0.1, 0.1, 0.1), 0.016, (0.2, math.nan, 0.1))
    assert np.sqrt(n.q_acc) == pytest.approx([0.04, 0.04, 0.05])  # unchanged
    n.set((0.01, 0.01, 0.01), 0.016)  # None keeps the aided density: now capped (off)
    assert np.array_equal(n.q_acc_at(3.0, 3.0), n.q_acc)
    assert extra_noise(EXTRA_DVL_BIAS) == (2e-4, 0.003)
    with pytest.raises(ValueError):
        extra_noise(EXTRA_NONE, -1.0)


def test_input_buffer_holds_and_averages_the_wrench():
    b = InputBuffer()
    assert b.mean(0.0, 1.0) is None
    b.add(1.0, np.array([2.0, 0, 0, 0]))
    b.add(2.0, np.array([4.0, 0, 0, 0]))
    b.add(2.0, np.array([6.0, 0, 0, 0]))  # same stamp: the newest wins
    assert b.mean(0.0, 0.5)[0] == 2.0  # before the first input: the first
    assert b.mean(1.5, 2.5)[0] == pytest.approx(4.0)  # half 2, half 6
    b.prune(2.5)
    assert b.t == [2.0]


def test_validation_reasons():
    cfg = SensorConfig()
    assert validate(USBL, math.nan, [0, 0, 0], np.eye(3), cfg) == 'non-finite time stamp nan'
    assert validate(DVL, 1.0, [0, 0], np.eye(3), cfg) == 'measurement has 2 values, expected 3'
    assert 'not positive definite' in validate(DEPTH, 1.0, [1.0], [[0.0]], cfg)
    assert 'absurd measurement' in validate(DVL, 1.0, [11.0, 0, 0], np.eye(3), cfg)
    t, z, R = validate(COMPASS, 1, [3 * math.pi], [[1e-4]], SensorConfig(sigma=(0.1,)))
    assert t == 1.0 and z[0] == pytest.approx(math.pi) and R[0, 0] == pytest.approx(0.01)
    assert validate_input(1.0, [1, 2])[2] == 'non-finite or malformed wrench'
    t, u, why = validate_input('x', [1, 2, 3, 4])
    assert math.isnan(t) and u is None and why.startswith('malformed input')


def test_a_sensor_repeating_its_reading_is_stuck_until_it_changes():
    d = StuckDetector({DEPTH: 3})
    assert d.check(DVL, np.zeros(3)) is None  # not watched
    assert d.check(DEPTH, np.array([5.0])) is None
    assert d.check(DEPTH, np.array([5.0])) is None
    why = d.check(DEPTH, np.array([5.0]))
    assert why.startswith('depth stuck: 3 identical readings in a row') and d.stuck() == [DEPTH]
    assert d.check(DEPTH, np.array([5.1])) is None and d.stuck() == []


def test_statistics_count_rejections_by_kind():
    st = SensorStats()
    r = reject(st, USBL, 2.0, 'why', 'invalid')
    assert not r and r.reason == 'why' and (st.rejected, st.invalid) == (1, 1)
    reject(st, USBL, 2.0, 'dup', 'duplicate')
    assert st.rejected == 1 and st.duplicate == 1 and st.last_reason == 'dup'
    count(st, 'gated', +1)
    count(st, 'gated', -1)
    count(st, 'accepted', +1)
    assert (st.gated, st.rejected, st.accepted) == (0, 1, 1)
    c = counters({USBL: st})
    assert c[USBL]['accepted'] == 1 and set(c[USBL]) >= {'lockout_recoveries', 'waiting'}
    assert set(new_stats()) == {USBL, DVL, DEPTH, COMPASS}


def _entry(sensor, t, status, z=(0.0,), x=0.0):
    e = Entry(sensor, t, np.array(z), np.eye(len(z)), status=status, rows=tuple(range(len(z))))
    e.x, e.P, e.lock = np.full(2, x), np.eye(2) * x, UsblLock(run=int(x))
    return e


def test_history_restores_the_state_before_an_entry_and_prunes_to_a_base():
    h = History()
    h.start(0.0, np.zeros(2), np.eye(2), {(0.0, 0)})
    for i, (s, st) in enumerate(
        [(DVL, 'accepted'), (DEPTH, 'gated'), (DVL, 'gated'), (DEPTH, 'gated'), (DVL, 'gated')]
    ):
        h.entries.append(_entry(s, 1.0 + i, st, x=float(i + 1)))
    r = h.restore(4)
    assert r.t == 4.0 and r.x[0] == 4.0 and r.lock.run == 4
    assert r.runs[DEPTH] == 2 and r.runs[DVL] == 1 and r.last_dvl_t == 1.0
    assert h.restore(0).t == 0.0 and h.restore(0).last_dvl_t is None
    h.prune(3.5)  # the first three go below the base
    assert [e.t for e in h.entries] == [4.0, 5.0] and h.base_t == 3.0
    assert h.base_runs[DVL] == 1 and h.base_runs[DEPTH] == 1 and h.base_last_dvl_t == 1.0
    assert h.restore(1).runs[DEPTH] == 2  # the gated run goes on below the base
    assert h.init_keys == set()
    late = _entry(DEPTH, 4.5, '')
    assert h.is_late(late) and h.insert(late) == 1
    assert h.repeat(_entry(DEPTH, 4.5, '')) == 'duplicate'
    assert h.repeat(_entry(DEPTH, 4.5, '', z=(1.0,))) == 'conflicting'
    assert h.repeat(_entry(USBL, 4.5, '')) == ''
    assert h.first_after(4.5) == 2


def test_the_count_rule_fuses_after_gate_lockout_count_gated_in_a_row():
    lk = Lockout()
    e = _entry(DEPTH, 1.0, '')
    for _ in range(GATE_LOCKOUT_COUNT[DEPTH]):
        assert lk.decide(e, np.zeros(1), None, True, [], 11.3) == (False, False)
        lk.gated(DEPTH)
    assert lk.decide(e, np.zeros(1), None, True, [], 11.3) == (True, False)
    lk.fused(DEPTH)
    assert lk.runs[DEPTH] == 0


def test_the_dvl_pair_rule_fuses_two_agreeing_gated_samples():
    lk = Lockout()
    prev = _entry(DVL, 1.0, 'gated', z=(0.5, 0.0, 0.0))
    e = _entry(DVL, 1.2, '', z=(0.51, 0.0, 0.0))
    for b in (prev, e):
        b.R = np.eye(3) * 1e-4  # 1 cm/s
    lk.gated(DVL)
    assert lk.decide(e, np.zeros(3), None, True, [prev], 16.3) == (True, True)
    outlier = _entry(DVL, 1.2, '', z=(0.8, 0.0, 0.0))
    outlier.R = e.R
    assert lk.decide(outlier, np.zeros(3), None, True, [prev], 16.3) == (False, False)
    lk.dvl_pair = False
    assert lk.decide(e, np.zeros(3), None, True, [prev], 16.3) == (False, False)


def test_widening_adds_the_squared_innovation_and_the_dvl_position_drift():
    H = measurement_matrices(EXTRA_DVL_BIAS)[DVL]
    e = _entry(DVL, 3.0, '', z=(0.0, 0.0, 0.0))
    y = np.array([0.2, 0.0, 0.0])
    w = widening(H, y, e, None, 0.0)
    assert w[4] == pytest.approx(0.04) and w[IX_X1] == 0.0 and w[0] == 0.0
    w = widening(H, y, e, 1.0, math.pi / 2)  # 2 s of 0.2 m/s surge, heading east
    assert w[0] == pytest.approx(0.0) and w[1] == pytest.approx(0.16)


def _fix(t, y, hph=0.0):
    e = Entry(USBL, t, np.zeros(3), np.eye(3) * 0.04, rows=(0, 1, 2))
    return e, np.asarray(y, float), np.eye(3) * hph


def test_usbl_lockout_waits_for_a_window_of_consistent_fixes_then_recovers():
    cfg = usbl_recovery_config(DEFAULT_USBL_RECOVERY, window_s=4.0, min_fixes=3)
    L, rec = UsblLock(), False
    for k in range(5):  # a stable 10 m offset, one fix per s
        e, y, hph = _fix(float(k), [10.0, 0.0, 0.0])
        L, rec = usbl_step(L, cfg, e, y, hph, gated=True)
        if k < 4:
            assert not rec and L.run == k + 1 and L.why.startswith('waiting')
    assert rec and L.run == 0 and L.why.startswith('recovered: 5 fixes over 4 s')
    assert L.t_alarm == 4.0 and 'USBL rejected: 5 fixes in a row' in L.alarm_text
    a = position_alarm(L, cfg, 14.0, True)
    assert a['active'] and not a['locked_out']  # held alarm_hold_s after the last gated fix
    assert not position_alarm(L, cfg, 14.1, True)['active']
    # an inconsistent one (a jumping ghost) never recovers
    L = UsblLock()
    for k in range(6):
        e, y, hph = _fix(float(k), [10.0 + 5.0 * k, 0.0, 0.0])
        L, rec = usbl_step(L, cfg, e, y, hph, gated=True)
    assert not rec and L.why.startswith('inconsistent')
    L, rec = usbl_step(L, cfg, *_fix(6.0, [0.0, 0.0, 0.0]), gated=False)
    assert not rec and L.run == 0 and L.why == 'fused' and L.t_alarm == 5.0
    with pytest.raises(ValueError):
        usbl_recovery_config(cfg, min_fixes=1)


def test_initialization_needs_usbl_and_compass_and_takes_a_better_depth():
    ini = Initializer()
    assert ini.offer(DVL, 1.0, np.zeros(3), np.eye(3))[0] == 'waiting'
    assert ini.offer(USBL, 1.0, np.array([1.0, 2.0, 3.0]), np.eye(3)) == (
        'waiting',
        'not initialized: waiting for compass',
    )
    assert ini.offer(USBL, 1.0, np.zeros(3), np.eye(3))[0] == 'duplicate'
    assert ini.offer(DEPTH, 1.1, np.array([3.5]), np.array([[0.01]]))[0] == 'waiting'
    assert ini.offer(COMPASS, 1.2, np.array([0.3]), np.array([[1e-4]])) is None
    t0, x, P, used = ini.initial_state(10, 0.5, 0.1, 0.003)
    assert t0 == 1.2 and list(x[:4]) == [1.0, 2.0, 3.5, 0.3]
    assert P[2, 2] == 0.01 and P[2, 0] == 0.0 and P[9, 9] == pytest.approx(0.003**2)
    assert [s for s, _ in used] == [USBL, COMPASS, DEPTH] and ini.meas == {}
