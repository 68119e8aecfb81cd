"""rov_dp_controller.supervisor.DpSupervisor without ROS: engage and brake latching, hold, the
odometry watchdog, the adaptation freeze, anti-windup gating, setpoint checks, fault heading and
the dp/state content, each from the events the calls return."""

import math

import numpy as np
import pytest

from rov_dp_controller import supervisor as sv
from rov_dp_controller.controller_params import controller_specs
from rov_msgs_py.health import ERROR, OK, WARN
from rov_msgs_py.params import plain

NS = 1_000_000_000
DT = 0.02
ETA = (1.0, 2.0, 5.0, 0.3)


def _params(**over):
    p = {s.name: plain(s.default) for s in controller_specs()}
    p.update(over)
    return p


def _sup(ack_when_off=True, **over):
    return sv.DpSupervisor(_params(**over), ack_when_off=ack_when_off)


def _odom(s, t, eta=ETA, nu=(0.0, 0.0, 0.0, 0.0), sigma_uv=0.01, now=None):
    P8 = np.eye(8) * 1e-4
    P8[4, 4] = P8[5, 5] = sigma_uv**2
    now_ns = round((t if now is None else now) * NS)
    return s.on_odometry(now_ns, t, np.array(eta, float), np.array(nu, float), P8, round(t * NS))


def _of(events, kind):
    return [e for e in events if e[0] == kind]


def _logs(events, level=None):
    return [e[2] for e in _of(events, sv.LOG) if level is None or e[1] == level]


def test_start_events_and_the_configured_setpoint():
    s = _sup(setpoint=[3.0, -4.0, 6.0, 90.0])
    ev = s.start()
    assert [e[0] for e in ev] == [sv.ENABLED, sv.STATE]
    assert ev[0][1] is False
    _kind, level, mode, v, est = ev[1]
    assert (level, mode) == (OK, 'off')
    assert v['setpoint_n'] == 3.0 and v['setpoint_e'] == -4.0 and v['setpoint_d'] == 6.0
    assert v['setpoint_yaw_deg'] == pytest.approx(90.0)
    assert 'reference_n' not in v and 'estimate_n' not in v  # no odometry, DP off
    assert len(est) == 15 and np.all(np.isfinite(est))


def test_off_acks_with_a_zero_wrench_only_when_asked():
    s = _sup(ack_when_off=True)
    ev = _odom(s, 1.0)
    (w,) = _of(ev, sv.WRENCH)
    assert w[1] == NS and not np.any(w[2])
    assert not _of(_odom(_sup(ack_when_off=False), 1.0), sv.WRENCH)


def test_enable_refused_without_fresh_odometry():
    s = _sup()
    ok, msg, ev = s.enable(0, True)
    assert not ok and msg == 'no fresh odometry: cannot latch the current position'
    assert _logs(ev, 'warn') == [f'dp/enable refused: {msg}']
    assert s.mode == 'off' and not s.enabled
    _odom(s, 1.0)
    ok, _msg, _ev = s.enable(round(1.6 * NS), True)  # 0.6 s > odom_timeout_s 0.5
    assert not ok


def test_engage_at_rest_latches_the_position():
    s = _sup()
    _odom(s, 1.0)
    ok, msg, ev = s.enable(NS, True)
    assert ok and msg.startswith('DP enabled, holding [1.00, 2.00, 5.00, 17.2 deg]')
    np.testing.assert_allclose(s.eta_r, ETA)
    kinds = [e[0] for e in ev]
    assert kinds == [sv.SETPOINT, sv.STATE, sv.MODE, sv.ENABLED, sv.LOG]
    assert ev[0][1] == pytest.approx([1.0, 2.0, 5.0, math.degrees(0.3)])
    assert ev[3][1] is True and ev[1][2] == 'dp'
    assert ev[2] == (sv.MODE, 'dp', False, False)  # mirrored into the mode parameter
    assert _logs(ev) == ['DP engaged, setpoint [1.00, 2.00, 5.00, 17.2 deg]']
    assert s.enable(NS, True)[:2] == (True, 'DP already enabled')
    # each odometry now gets the law's wrench with its stamp
    w = _of(_odom(s, 1.0 + DT), sv.WRENCH)
    assert len(w) == 1 and w[0][1] == round((1.0 + DT) * NS)
    ok, msg, ev = s.enable(NS, False)
    assert (ok, msg, s.mode) == (True, 'DP disabled', 'off')
    assert _logs(ev) == ['DP disabled'] and _of(ev, sv.ENABLED)[0][1] is False


def test_engage_on_a_moving_vehicle_brakes_to_the_stop_point():
    s = _sup(engage_brake_s=2.0)
    eta = (0.0, 0.0, 5.0, 0.0)
    _odom(s, 1.0, eta=eta, nu=(0.3, 0.0, 0.0, 0.0))
    assert s.enable(NS, True)[0]
    np.testing.assert_allclose(s.eta_r, [0.6, 0.0, 5.0, 0.0])  # eta + v T
    assert s.ref_model.braking
    # the paper's engage (engage_brake_s 0): the latched position itself, no braking
    s = _sup(engage_brake_s=0.0)
    _odom(s, 1.0, eta=eta, nu=(0.3, 0.0, 0.0, 0.0))
    assert s.enable(NS, True)[0]
    np.testing.assert_allclose(s.eta_r, eta)
    assert not s.ref_model.braking


def test_engage_clamps_into_the_workspace():
    s = _sup(workspace_max=[50.0, 50.0, 4.0], setpoint=[0.0, 0.0, 3.0, 0.0])
    _odom(s, 1.0)
    assert s.enable(NS, True)[0]
    assert s.eta_r[2] == 4.0


def test_hold_relatches_and_is_refused_without_fresh_odometry():
    s = _sup()
    ok, msg, ev = s.hold(0)
    assert not ok and _logs(ev, 'warn') == [
        'dp/hold refused: no fresh odometry: cannot hold the current position'
    ]
    _odom(s, 1.0)
    ok, msg, ev = s.hold(NS)  # off: hold engages
    assert ok and s.enabled and msg == 'holding [1.00, 2.00, 5.00, 17.2 deg]'
    _odom(s, 1.02, eta=(2.0, 3.0, 6.0, 0.0))
    ok, msg, ev = s.hold(round(1.02 * NS))
    assert ok and [e[0] for e in ev] == [sv.SETPOINT, sv.STATE]
    np.testing.assert_allclose(s.eta_r, [2.0, 3.0, 6.0, 0.0])


def test_stale_odometry_stops_the_wrench_and_resumes_without_a_jump():
    s = _sup()
    _odom(s, 1.0)
    s.enable(NS, True)
    _odom(s, 1.02)
    assert s.tick(round(1.3 * NS)) == []  # 0.28 s old: fresh
    ev = s.tick(round(1.6 * NS))
    assert s.mode == 'stale' and s.enabled
    assert _logs(ev, 'warn') == ['odometry older than 0.5 s: stale, wrench output stopped']
    (st,) = _of(ev, sv.STATE)
    assert st[1] == ERROR and st[2] == 'stale' and st[3]['reason'] == 'odometry stale'
    assert s.tick(round(1.7 * NS)) == []  # once
    ref = s.ref_model.eta_d
    ev = _odom(s, 2.0)
    assert _logs(ev) == ['odometry is back: DP resumes'] and s.mode == 'dp'
    assert len(_of(ev, sv.WRENCH)) == 1
    np.testing.assert_allclose(s.ref_model.eta_d, ref)  # re-latched where it was
    assert s.diagnostics(round(2.0 * NS)).level == OK


def test_odometry_gap_duplicates_and_bad_messages():
    s = _sup()
    _odom(s, 1.0)
    s.enable(NS, True)
    _odom(s, 1.02)
    assert _odom(s, 1.02) == []  # a duplicate: no output
    ev = _odom(s, 1.8)
    assert _logs(ev, 'warn') == ['odometry gap of 0.78 s: restarting the step']
    assert len(_of(ev, sv.WRENCH)) == 1
    assert _logs(s.on_odometry_error('bad frame')) == ['odometry unusable, no output: bad frame']
    assert s.on_odometry_error('bad frame') == []  # logged once per run of bad ones
    _odom(s, 1.82)
    assert len(s.on_odometry_error('bad frame')) == 1


def test_adaptation_freeze_after_half_a_second_of_high_velocity_sigma():
    s = _sup()
    _odom(s, 1.0)
    s.enable(NS, True)
    t, held_at = 1.0, None
    for _ in range(40):
        t += DT
        ev = _odom(s, t, sigma_uv=0.06)
        if _logs(ev, 'warn'):
            held_at = t
            assert _logs(ev, 'warn')[0].startswith('velocity sigma 0.060 m/s > 0.05 for 0.5 s')
            break
    assert held_at == pytest.approx(1.02 + 0.5)
    assert s.adaptation_held and s.law.adaptation_frozen
    st = _of(_odom(s, t + DT, sigma_uv=0.06), sv.STATE)
    assert not st or st[0][3]['adaptation_held'] == 1
    ev = _odom(s, t + 2 * DT)
    assert _logs(ev) == ['velocity sigma 0.010 m/s <= 0.05: adaptation resumes']
    assert not s.adaptation_held and not s.law.adaptation_frozen
    # 0 = never
    s = _sup(freeze_adaptation_velocity_sigma=0.0)
    _odom(s, 1.0)
    s.enable(NS, True)
    for i in range(1, 40):
        _odom(s, 1.0 + i * DT, sigma_uv=1.0)
    assert not s.adaptation_held


def test_anti_windup_uses_only_a_recent_achieved_wrench():
    s = _sup()
    got = []
    law = s.law
    real = law.set_achieved
    law.set_achieved = lambda cmd, ach: (got.append((cmd, ach)), real(cmd, ach))
    _odom(s, 1.0)
    s.enable(NS, True)
    _odom(s, 1.0)  # the first step: no command yet
    cmd = s.last_cmd[1].copy()
    s.on_achieved(1.0, np.array([1.0, 2.0, 3.0, 4.0]))
    _odom(s, 1.02)
    s.on_achieved(0.85, np.array([1.0, 2.0, 3.0, 4.0]))  # older than 0.1 s than the command
    _odom(s, 1.04)
    assert got[0] == (None, None)
    np.testing.assert_array_equal(got[1][0], cmd)
    np.testing.assert_array_equal(got[1][1], [1.0, 2.0, 3.0, 4.0])
    assert got[2] == (None, None)


def test_setpoints_outside_the_workspace_are_refused():
    s = _sup()
    old = s.eta_r.copy()
    ev = s.on_setpoint(np.array([60.0, 0.0, 5.0, 0.0]))
    (line,) = _logs(ev, 'warn')
    assert 'outside the workspace' in line and line.endswith('; keeping the old one')
    np.testing.assert_array_equal(s.eta_r, old)
    assert s.on_setpoint_error('frame x')[0][2] == 'setpoint rejected: frame x; keeping the old one'
    ev = s.on_setpoint(np.array([10.0, -3.0, 7.0, math.radians(400.0 - 360.0)]))
    assert _logs(ev) == ['new setpoint [10.00, -3.00, 7.00, 40.0 deg]']
    assert ev[0][0] == sv.SETPOINT and ev[0][1] == pytest.approx([10.0, -3.0, 7.0, 40.0])
    # the cross check of the parameters: the setpoint against the (new) workspace
    v = dict(s.params)
    assert s.check_setpoint(v) is None
    v['workspace_max'] = [5.0, 50.0, 100.0]  # would exclude the active setpoint
    assert 'outside the workspace' in s.check_setpoint(v)
    v = dict(s.params, setpoint=[0.0, 0.0, -1.0, 0.0])
    assert 'outside the workspace' in s.check_setpoint(v)


def test_setpoint_parameter_and_gain_changes():
    p = _params()
    s = sv.DpSupervisor(p)
    p['setpoint'] = [1.0, 1.0, 6.0, -45.0]
    ev = s.param_changed('setpoint', p['setpoint'])
    assert _logs(ev) == ['new setpoint [1.00, 1.00, 6.00, -45.0 deg]']
    assert not _of(ev, sv.SETPOINT)  # the parameter holds it already
    np.testing.assert_allclose(s.eta_r, [1.0, 1.0, 6.0, math.radians(-45.0)])
    s.law.Psi_hat = s.law.Psi_hat + 1.0
    p['K1'] = [1.0, 1.0, 1.0, 10.0]
    ev = s.param_changed('K1', p['K1'])
    assert _logs(ev) == [
        'K1 changed: adaptive-backstepping states reset to the prior '
        '(reset_estimates_on_gain_change)'
    ]
    np.testing.assert_array_equal(s.law.Psi_hat, s.law.Psi_hat_0)
    assert s.param_changed('K1', p['K1']) == []  # the same value: nothing
    p['controller'] = 'pd-bias'
    ev = s.param_changed('controller', 'pd-bias')
    assert _logs(ev) == ['controller switched to pd-bias (states reset)']
    assert type(s.law).__name__ != 'AdaptiveBackstepping'


def test_position_alarm_raises_the_state_level():
    s = _sup()
    assert s.on_position_alarm(None) == []
    ev = s.on_position_alarm((True, 'USBL contradicts the DVL'))
    assert _logs(ev, 'warn') == [
        'EKF position alarm: USBL contradicts the DVL; DP holds on dead reckoning'
    ]
    (st,) = _of(ev, sv.STATE)
    assert st[1] == WARN and st[3]['position_alarm'] == 1
    assert st[3]['position_alarm_reason'] == 'USBL contradicts the DVL'
    assert s.on_position_alarm((True, 'USBL contradicts the DVL')) == []
    ev = s.on_position_alarm((False, ''))
    assert _logs(ev) == ['EKF position alarm cleared'] and _of(ev, sv.STATE)[0][1] == OK


def _health(dead=None):
    e = np.ones(6)
    if dead is not None:
        e[dead - 1] = 0.0
    return e, np.zeros(6)


def test_fault_heading_moves_the_setpoint_heading():
    s = _sup()
    s.env_force.force = np.array([50.0, 50.0])  # as estimated while DP held on 6 thrusters
    ev = s.on_health(*_health(1))
    assert s.health == 'thruster_1 dead' and s.env_force.frozen
    assert s.fault_heading_deg == pytest.approx(64.0)
    assert math.degrees(s.eta_r[3]) == pytest.approx(64.0)
    (mirror,) = _of(ev, sv.SETPOINT)
    assert mirror[1] == pytest.approx([0.0, 0.0, 5.0, 64.0])
    assert _logs(ev, 'warn')[0].startswith('thruster_1 dead: heading 0.0 -> 64.0 deg')
    st = _of(ev, sv.STATE)[-1][3]
    assert st['thruster_health'] == 'thruster_1 dead'
    assert st['fault_heading_deg'] == pytest.approx(64.0)
    assert (st['environment_force_n'], st['environment_force_e']) == (50.0, 50.0)
    assert s.on_health(*_health(1)) == []  # the same fault again: nothing
    # an operator setpoint with an unholdable heading is adjusted, logged
    ev = s.on_setpoint(np.array([1.0, 2.0, 6.0, math.radians(10.0)]))
    assert math.degrees(s.eta_r[3]) == pytest.approx(64.0)
    assert _logs(ev, 'warn') == [
        'setpoint: heading 10.0 deg cannot be held with thruster_1 dead: using 64.0 '
        '(fault_heading; position as given)'
    ]
    # a bad health is rejected, the health stays
    e, stuck = _health(1)
    e[2] = 2.0
    ev = s.on_health(e, stuck)
    assert s.rejected_health == 1 and s.health == 'thruster_1 dead'
    assert _of(ev, sv.LOG)[0][1] == 'error'
    # restored: logged, the heading stays
    ev = s.on_health(*_health())
    assert s.degraded is None and s.health == 'healthy' and not s.env_force.frozen
    assert math.degrees(s.eta_r[3]) == pytest.approx(64.0)
    assert _logs(ev)[0].startswith('thruster health restored (was: thruster_1 dead)')


def test_fault_heading_off_and_without_an_estimate():
    s = _sup(fault_heading=False)
    s.env_force.force = np.array([50.0, 50.0])
    ev = s.on_health(*_health(1))
    assert s.eta_r[3] == 0.0 and s.fault_heading_deg is None
    assert _logs(ev, 'warn')[0].endswith('; fault_heading is off: heading kept')
    s = _sup()
    ev = s.on_health(*_health(1))
    assert s.eta_r[3] == 0.0 and s.fault_heading_deg is None
    assert 'no estimate of the environmental force' in _logs(ev, 'warn')[0]


def test_state_content_while_holding():
    s = _sup(state_rate_hz=10.0)
    _odom(s, 1.0)
    s.enable(NS, True)
    s.on_setpoint(np.array([1.5, 2.0, 5.0, 0.3]))
    t = 1.0
    states = []
    for _ in range(10):
        t += DT
        states += _of(_odom(s, t), sv.STATE)
    # 10 Hz on odometry time, after the forced one of the setpoint at 1.0
    assert [st[3]['time'] for st in states] == pytest.approx([1.1, 1.2])
    _k, level, mode, v, est = states[-1]
    assert (level, mode, v['controller']) == (OK, 'dp', 'adaptive-backstepping')
    assert v['setpoint_n'] == 1.5
    assert v['estimate_n'] == 1.0 and v['error_n'] == pytest.approx(-0.5)
    assert v['error_ne'] == pytest.approx(0.5)
    assert v['wrench_x'] > 0.0  # toward the setpoint
    assert {'reference_n', 'reference_yaw_deg', 'wrench_n', 'anti_windup_dofs'} <= set(v)
    assert {'estimate_tau_dN', 'estimate_b_X', 'estimate_b_Y'} <= set(v)  # the extended model
    assert v['position_alarm'] == 0 and v['adaptation_held'] == 0
    np.testing.assert_array_equal(est, s.law.estimates)
    level2, mode2, v2 = s.state(t)
    assert (level2, mode2) == (level, mode) and v2['time'] == t
