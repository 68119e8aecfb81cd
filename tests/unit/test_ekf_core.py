"""The EKF node's pure core (rov_ekf.core.EkfCore), driven without rclpy: the events and
statuses it returns for sensor data, wrenches, timer ticks and resets."""

import math

import numpy as np
import pytest

from rov_ekf.core import (
    DIAGNOSTICS,
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    EkfCore,
    Event,
    reason_kind,
)
from rov_ekf.ekf import COMPASS, DEPTH, DVL, USBL, DpEkf
from rov_ekf.ekf_params import SPECS
from rov_ekf.rejections import INFO, WARN

R_USBL = np.diag([0.04, 0.04, 0.09])
R_DVL = np.eye(3) * 1e-4


def params(**over):
    p = {s.name: s.default for s in SPECS}
    p.update(over)
    return p


def start(core, t=1.0, pos=(3.0, -2.0, 6.0), psi=0.5):
    """Initialize the core's filter from one USBL fix and one compass heading at t."""
    assert core.on_sensor(USBL, t, t, np.array(pos), R_USBL) == []  # waiting: no line
    return core.on_sensor(COMPASS, t, t, np.array([psi]), np.array([[1e-4]]))


def logs(events):
    return [(e.kind, e.text) for e in events if e.kind != DIAGNOSTICS]


def test_initialization_is_one_info_line_and_then_the_output_ticks():
    core = EkfCore(params())
    assert core.on_timer(500_000_000) == ([], None)  # nothing before the filter starts
    ev = start(core)
    assert logs(ev) == [(INFO, 'initialized at t=1.000: N 3.00 E -2.00 D 6.00 psi 28.6 deg')]
    ev, out = core.on_timer(1_020_000_000)
    assert ev == [] and out is not None
    x, P = out
    ref = DpEkf(extra_states=core.ekf.extra_states)
    assert core.ekf.n == ref.n == 10  # the default: the DVL bias states
    x2, P2 = core.ekf.predict_to(1.02)
    assert np.array_equal(x, x2) and np.array_equal(P, P2)
    core.published()
    assert dict(core.diagnostics(1.02).values)['published'] == '1'


def test_the_core_equals_a_filter_fed_directly():
    """The core adds no arithmetic: its output is DpEkf's predict_to after the same updates."""
    p = params()
    core = EkfCore(p)
    ref = DpEkf(
        accel_sigma=p['accel_noise_sigma'],
        yaw_accel_sigma=p['yaw_accel_noise_sigma'],
        accel_sigma_aided=p['accel_noise_sigma_aided'],
        aided_ramp_s=p['aided_ramp_s'],
        extra_states=p['extra_states'],
    )
    rng = np.random.default_rng(4)
    ref.update_usbl(1.0, [3.0, -2.0, 6.0], R_USBL)
    ref.update_heading(1.0, 0.5, 1e-4)
    start(core)
    for k in range(1, 200):
        t = 1.0 + 0.02 * k
        v = np.array([0.1, 0.0, 0.0]) + rng.normal(0, 0.01, 3)
        core.on_sensor(DVL, t, t, v, R_DVL)
        ref.update_dvl(t, v, R_DVL)
        _, (x, P) = core.on_timer(int(round(t * 1e9)) + 1_000_000)
        xr, Pr = ref.predict_to(int(round(t * 1e9) + 1_000_000) * 1e-9)
        assert np.array_equal(x, xr) and np.array_equal(P, Pr), k


def test_a_single_rejection_is_a_throttled_info_a_lasting_one_a_warn_and_a_status():
    core = EkfCore(params())
    start(core)
    ev = core.on_sensor(DEPTH, 1.1, 1.1, np.array([60.0]), np.array([[4e-4]]))  # 54 m off
    ((kind, text, key, status),) = ev
    assert kind == INFO and text.startswith('depth at 1.100 rejected: gate: NIS')
    assert key == ('depth', 'rejected', reason_kind('gate: NIS 1.00 > 10.83'))
    assert status is None
    warned = []
    for k in range(2, 12):  # 0.3 s apart: 2 s pass before the lock-out recovery (10 gated)
        t = 0.8 + 0.3 * k
        ev = core.on_sensor(DEPTH, t, t, np.array([60.0 + 0.01 * k]), np.array([[4e-4]]))
        if any(e.kind == WARN for e in ev):
            warned.append((k, ev))
    (k, ev), *_ = warned
    assert ev[0].kind == WARN and ev[0].key is None and 'depth rejected for' in ev[0].text
    assert ev[1].kind == DIAGNOSTICS and ev[1].status.level == LEVEL_WARN
    assert 'rejected persistently: depth' in ev[1].status.message


def test_future_stamps_are_dropped_and_counted_as_rejections():
    core = EkfCore(params())
    start(core)
    (ev,) = core.on_sensor(DVL, 2.0, 3.0, np.zeros(3), R_DVL)
    assert ev == Event(
        WARN, 'dropped dvl message stamped 3.000 s, 1.000 s ahead of the clock', ('dvl', 'future')
    )
    assert core.future_drops[DVL] == 1 and core.rx_count[DVL] == 1
    assert dict(core.diagnostics(2.0).values)['dvl_rejected'] == '1'
    assert core.on_sensor(DVL, 0.0, 3.0, np.zeros(3), R_DVL) == []  # clock 0: no check


def test_without_delay_compensation_a_late_usbl_fix_is_applied_at_its_arrival():
    core = EkfCore(params(**{'usbl.delay_compensation': False}))
    start(core)
    core.on_sensor(USBL, 3.0, 2.0, np.array([3.0, -2.0, 6.0]), R_USBL)
    assert core.ekf.t == 3.0 and core.ekf.n_replays == 0


def test_bad_messages_and_wrenches_are_keyed_warnings():
    core = EkfCore(params())
    (ev,) = core.on_bad_message(USBL, 0.5, 'NaN stamp')
    assert ev == Event(WARN, 'dropped usbl message: NaN stamp', ('usbl', 'malformed'))
    assert core.msg_errors[USBL] == 1 and core.last_rx[USBL] == 0.5
    (ev,) = core.on_bad_wrench(0.6, 'short')
    assert ev.key == ('wrench', 'malformed') and core.input_errors == 1
    assert core.on_wrench(0.7, 0.7, [1.0, 0.0, 0.0, 0.0]) == [] and core.n_inputs == 1
    (ev,) = core.on_wrench(0.8, 0.8, [1e7, 0.0, 0.0, 0.0])
    assert ev.text == 'achieved wrench rejected: absurd wrench (> 1e5 N)'
    assert ev.key == ('wrench', 'rejected', 'absurd wrench (> # N)')


def test_a_clock_jump_back_resets_the_filter():
    core = EkfCore(params())
    start(core)
    assert core.on_timer(5_000_000_000)[1] is not None
    ev, out = core.on_timer(3_900_000_000)
    assert out is None and not core.ekf.initialized
    assert logs(ev) == [
        (WARN, 'clock jumped back by more than 1 s (5.000 -> 3.900 s): resetting the filter')
    ]
    assert core.on_timer(3_100_000_000)[0] == []  # less than 1 s back: no reset


def test_reset_and_parameters_reach_the_filter():
    core = EkfCore(params())
    start(core)
    assert logs(core.reset()) == [(INFO, 'filter reset on request; waiting for USBL + compass')]
    assert not core.ekf.initialized
    p = core.params
    p['usbl.gate'] = 5.0
    core.on_param('usbl.gate', 5.0)
    p['dvl.sigma'] = [0.1, 0.1, 0.1]
    core.on_param('dvl.sigma', p['dvl.sigma'])
    p['usbl.recovery_window_s'] = 7.0
    core.on_param('usbl.recovery_window_s', 7.0)
    core.on_param('dvl.pair_recovery', False)
    core.on_param('buffer_s', 9.0)
    assert core.ekf.gates[USBL] == 5.0 and core.ekf.sensor_cfg[DVL].sigma == (0.1, 0.1, 0.1)
    assert core.ekf.usbl_recovery['window_s'] == 7.0 and not core.ekf.dvl_pair_recovery
    assert core.ekf.buffer_s == 9.0
    p['accel_noise_sigma'] = [0.1, 0.1, 0.1]
    core.on_param('accel_noise_sigma', p['accel_noise_sigma'])
    assert np.allclose(core.ekf.process.noise.sig_acc, 0.1)


def test_diagnostics_levels_and_rates():
    core = EkfCore(params(stale_timeout_s=5.0))
    st = core.diagnostics(0.5)
    assert st.level == LEVEL_WARN and st.message.startswith('not initialized')
    start(core)
    for k in range(10):
        core.on_sensor(DVL, 1.0 + 0.1 * k, 1.0 + 0.1 * k, np.zeros(3), R_DVL)
    st = core.diagnostics(2.0)
    v = dict(st.values)
    assert st.level == LEVEL_OK and st.message == 'ok'
    assert v['initialized'] == 'True' and v['states'] == 'N E D psi u v w r b_u b_v'
    assert v['dvl_accepted'] == '10' and v['position_alarm'] == 'False'
    assert float(v['usbl_age_s']) == pytest.approx(1.0)
    core.on_sensor(DVL, 3.0, 3.0, np.zeros(3), R_DVL)
    assert float(dict(core.diagnostics(3.0).values)['dvl_rate_hz']) == pytest.approx(1.0)
    st = core.diagnostics(8.0)  # the USBL's last fix at 1 s
    assert st.level == LEVEL_WARN and st.message == 'no USBL fix for 7.0 s: dead reckoning'
    core.ekf.P[0, 0] = math.nan
    assert core.diagnostics(8.0).level == LEVEL_ERROR


def _spoofed_run(core):
    """USBL fixes at 1 Hz (DVL at rest at 50 Hz between them), 30 m off for k = 5..11:
    -> {k: events of the fix}."""
    start(core)
    out = {}
    for k in range(1, 30):
        t = 1.0 + k
        for j in range(50):
            tj = t - 1.0 + 0.02 * j
            core.on_sensor(DVL, tj, tj, np.zeros(3), R_DVL)
        pos = np.array([3.0 + (30.0 if 5 <= k < 12 else 0.0), -2.0, 6.0])
        out[k] = core.on_sensor(USBL, t, t, pos, R_USBL)
    return out


def test_the_position_alarm_is_raised_and_cleared_at_once():
    """alarm_count 2: the 2nd gated fix in a row raises it (WARN line + status); the first
    fix more than alarm_hold_s (10 s) after the last gated one clears it."""
    core = EkfCore(params(**{'usbl.alarm_count': 2}))
    ev = _spoofed_run(core)
    assert [e.kind for e in ev[6]] == [INFO, WARN, DIAGNOSTICS]
    assert ev[6][1].text.startswith('position alarm: USBL rejected: 2 fixes in a row over 1.0 s')
    assert ev[6][1].text.endswith(': holding on dead reckoning')
    assert dict(ev[6][2].status.values)['position_alarm'] == 'True'
    assert ev[6][2].status.message.startswith('position alarm: USBL rejected')
    assert [e.kind for e in ev[7]] == [WARN, DIAGNOSTICS]  # the lasting rejection (2 s)
    edges = [k for k, e in ev.items() if any(x.kind == DIAGNOSTICS for x in e)]
    assert edges == [6, 7, 22]  # the first fix more than 10 s after the last gated (k = 11)
    assert logs(ev[22]) == [(INFO, 'position alarm cleared: USBL fixes fused again')]
    assert dict(ev[22][-1].status.values)['position_alarm'] == 'False'


def test_a_status_that_carries_the_alarm_is_its_edge():
    """alarm_count 3 (the default): the lasting-rejection status of the 3rd gated fix already
    says position_alarm True, so no second line or status for the same edge."""
    core = EkfCore(params())
    ev = _spoofed_run(core)
    assert [e.kind for e in ev[7]] == [WARN, DIAGNOSTICS]
    assert ev[7][0].text.startswith('usbl rejected for 2.0 s (3 in a row, since 6.000)')
    assert dict(ev[7][1].status.values)['position_alarm'] == 'True'
    assert [k for k, e in ev.items() if any(x.kind == DIAGNOSTICS for x in e)] == [7, 22]


def test_startup_line():
    core = EkfCore(params())
    assert core.startup_event() == Event(
        INFO,
        'ekf up: kinematic (10 states), 100 Hz output, buffer 3.0 s, waiting for USBL + '
        'compass to initialize',
    )
