"""The operator console's pure parts: commands (shared with rovctl), the state message, alarms,
the covariance ellipse, the web server's bind / token policy and the Foxglove layout file."""

import json
import math
import os

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Bool

from rov_bringup import commands
from rov_bringup.console_server import ConsoleConfigError, check_bind, finite
from rov_bringup.console_state import Cage, ConsoleState, alarms, cov_ellipse
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


# ------------------------------------------------------------------ commands
@pytest.mark.parametrize(
    'obj,kind',
    [
        ({'cmd': 'dp', 'on': True}, 'dp'),
        ({'cmd': 'dp', 'on': False}, 'dp'),
        ({'cmd': 'hold'}, 'hold'),
        ({'cmd': 'thrusters', 'on': False}, 'thrusters'),
        ({'cmd': 'setpoint', 'n': 2, 'e': -1, 'd': 6, 'yaw_deg': 45}, 'setpoint'),
    ],
)
def test_parse_valid(obj, kind):
    cmd = commands.parse(obj)
    assert cmd.kind == kind and cmd.service == commands.SERVICES[kind][1]


@pytest.mark.parametrize(
    'obj,why',
    [
        ([1, 2], 'JSON object'),
        ({'cmd': 'reboot'}, 'unknown command'),
        ({'cmd': 'dp', 'on': 'yes'}, 'true or false'),
        ({'cmd': 'dp'}, 'true or false'),
        ({'cmd': 'setpoint', 'n': 0, 'e': 0, 'd': 5}, '"yaw_deg" must be a number'),
        ({'cmd': 'setpoint', 'n': '1', 'e': 0, 'd': 5, 'yaw_deg': 0}, 'must be a number'),
        ({'cmd': 'setpoint', 'n': True, 'e': 0, 'd': 5, 'yaw_deg': 0}, 'must be a number'),
        ({'cmd': 'setpoint', 'n': 0, 'e': 0, 'd': 5, 'yaw_deg': 1000}, 'beyond +-360 deg'),
        ({'cmd': 'setpoint', 'n': 1e9, 'e': 0, 'd': 5, 'yaw_deg': 0}, 'hard limit'),
    ],
)
def test_parse_refuses_with_the_reason(obj, why):
    with pytest.raises(commands.CommandError) as e:
        commands.parse(obj)
    assert why in str(e.value)


def test_console_and_rovctl_refuse_the_same_setpoints_with_the_same_text():
    from rov_bringup import rovctl

    for sp in ([0, 0, 5, 1e30], [float('nan'), 0, 5, 0], [1e9, 0, 5, 0], [0, 0, 5, -400]):
        ok, msg = rovctl.set_setpoint(None, None, *sp)
        with pytest.raises(commands.CommandError) as e:
            commands.parse(dict(zip(('n', 'e', 'd', 'yaw_deg'), sp), cmd='setpoint'))
        assert not ok and msg == str(e.value) and msg.startswith('setpoint rejected: ')


def test_requests_and_outcomes():
    from rcl_interfaces.msg import ParameterType, SetParametersResult
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import SetBool

    req = commands.request(commands.setpoint(2, -1, 6, 45))
    p = req.parameters[0]
    assert p.name == 'setpoint' and p.value.type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert list(p.value.double_array_value) == [2.0, -1.0, 6.0, 45.0]
    assert commands.request(commands.dp(True)).data is True
    assert commands.request(commands.thrusters(False)).data is False
    res = SetParameters.Response(results=[SetParametersResult(successful=False, reason='outside')])
    assert commands.outcome(commands.setpoint(0, 0, 5, 0), res) == (
        False,
        'setpoint rejected: outside',
    )
    res = SetParameters.Response(results=[SetParametersResult(successful=True)])
    assert commands.outcome(commands.setpoint(0, 0, 5, 0), res) == (True, 'setpoint accepted')
    assert commands.outcome(commands.dp(True), SetBool.Response(success=True, message='m')) == (
        True,
        'm',
    )


# ------------------------------------------------------------------ state
def _diag(name='/rov/ekf', level=0, **kv):
    base = {
        'initialized': 'True',
        'sigma_h_m': '0.1',
        'position_alarm': 'False',
        'stuck_sensors': '',
    }
    for s in ('usbl', 'depth', 'compass', 'dvl'):
        base.update({f'{s}_age_s': '0.1', f'{s}_rate_hz': '10', f'{s}_gated': '0'})
        base[f'{s}_accepted'] = '5'
    base.update({k: str(v) for k, v in kv.items()})
    st = DiagnosticStatus(name=name, message='ok', level=bytes([level]))
    st.values = [KeyValue(key=k, value=v) for k, v in base.items()]
    return DiagnosticArray(status=[st])


def _state_with_everything():
    s = ConsoleState(Cage(radius_m=12.0, depth_m=8.0))
    P8 = np.eye(8) * 0.01
    P8[0, 1] = P8[1, 0] = 0.005
    s.on_odometry(cv.odometry_to_msg(10.0, [1.0, 2.0, 5.0, math.radians(30)], [0, 0, 0, 0], P8))
    s.on_truth(cv.odometry_to_msg(10.0, [1.1, 2.1, 5.0, 0.0], [0, 0, 0, 0]))
    s.on_dp_state(
        cv.dp_state_to_msg(
            0,
            'dp',
            dict(
                setpoint_n=1.0,
                setpoint_e=2.0,
                setpoint_d=5.0,
                setpoint_yaw_deg=30.0,
                error_n=0.1,
                error_e=0.0,
                error_d=0.0,
                error_yaw_deg=1.0,
                error_ne=0.1,
            ),
        )
    )
    s.on_usbl(cv.usbl_to_msg(9.0, [1.0, 2.0, 5.0], 0.5, 0.2))
    s.on_thrusters(cv.thruster_command_to_msg(10.0, [0.1, -0.2, 0.3, -0.4, 0.5, 0.6]))
    s.on_dp_enabled(Bool(data=True))
    s.on_thrusters_enabled(Bool(data=True))
    s.on_diagnostics(_diag())
    return s


def test_snapshot_is_json_with_everything():
    s = _state_with_everything()
    snap = json.loads(json.dumps(finite(s.snapshot(t_wall=123.0)), allow_nan=False))
    assert snap['type'] == 'state' and snap['t_wall'] == 123.0 and snap['sim_t'] == 10.0
    assert snap['mode'] == 'dp' and snap['dp_enabled'] and snap['thrusters_enabled']
    assert snap['est']['n'] == pytest.approx(1.0) and snap['est']['yaw_deg'] == pytest.approx(30)
    assert snap['truth']['e'] == pytest.approx(2.1)
    assert snap['setpoint'] == {'n': 1.0, 'e': 2.0, 'd': 5.0, 'yaw_deg': 30.0}
    assert snap['error']['ne'] == pytest.approx(0.1)
    assert snap['thrusters'] == pytest.approx([0.1, -0.2, 0.3, -0.4, 0.5, 0.6])
    assert snap['usbl'][0]['t'] == 9.0
    assert snap['ekf']['initialized'] and set(snap['ekf']['sensors']) == {
        'usbl',
        'depth',
        'compass',
        'dvl',
    }
    assert snap['alarms'] == []


def test_alarms_stale_gated_saturation_watchdog():
    s = _state_with_everything()
    s.on_diagnostics(_diag(usbl_age_s='7.5', dvl_gated='3'))
    s.on_diagnostics(_diag(usbl_age_s='8.5', dvl_gated='5', stuck_sensors='depth'))
    s.on_thrusters(cv.thruster_command_to_msg(10.0, [1.0, 0, 0, 0, 0, -0.99]))
    ids = {a['id']: a for a in alarms(s)}
    assert 'stale_usbl' in ids and '8.5 s' in ids['stale_usbl']['text']
    assert ids['gated_dvl']['text'] == 'dvl: 2 fix(es) gated out'
    assert 'stuck_depth' in ids
    assert ids['saturation']['text'] == 'thruster saturation: T1, T6'
    # commands stop while DP is on: the thrust watchdog; the controller's stale mode
    s.on_odometry(cv.odometry_to_msg(12.0, [1.0, 2.0, 5.0, 0.0], [0, 0, 0, 0]))
    s.on_dp_state(cv.dp_state_to_msg(2, 'stale', {'anti_windup_dofs': 5}))
    ids = {a['id']: a for a in alarms(s)}
    assert {'watchdog_thrusters', 'watchdog_odometry', 'anti_windup'} <= set(ids)
    assert ids['anti_windup']['text'] == 'wrench limited in N,D'
    s.on_diagnostics(_diag(position_alarm='True', position_alarm_reason='usbl lockout'))
    assert any(a['id'] == 'position_alarm' and a['level'] == 'error' for a in alarms(s))


def test_bad_messages_are_counted_not_raised():
    s = ConsoleState()
    m = cv.odometry_to_msg(1.0, [0, 0, 0, 0], [0, 0, 0, 0])
    m.header.frame_id = 'wrong'
    assert not s.on_odometry(m) and s.bad_messages == 1 and s.snapshot()['est'] is None


def test_cov_ellipse():
    e = cov_ellipse([[4.0, 0.0], [0.0, 1.0]], n_sigma=1.0)
    assert e['a'] == pytest.approx(2.0) and e['b'] == pytest.approx(1.0)
    assert abs(math.sin(math.radians(e['angle_deg']))) < 1e-9  # along N
    e = cov_ellipse([[1.0, 0.9], [0.9, 1.0]], n_sigma=2.0)
    assert e['angle_deg'] % 180.0 == pytest.approx(45.0)  # towards NE
    assert e['a'] == pytest.approx(2 * math.sqrt(1.9))
    assert math.isnan(cov_ellipse([[math.nan, 0], [0, 1]])['a'])


def test_finite_replaces_nan_for_json():
    assert finite({'a': [1.0, math.nan, {'b': math.inf}], 'c': 's'}) == {
        'a': [1.0, None, {'b': None}],
        'c': 's',
    }


# ------------------------------------------------------------------ server policy, layout
def test_bind_policy():
    check_bind('127.0.0.1', None)
    check_bind('localhost', None)
    with pytest.raises(ConsoleConfigError, match='needs a token'):
        check_bind('0.0.0.0', None)
    with pytest.raises(ConsoleConfigError, match='at least 16'):
        check_bind('0.0.0.0', 'short')
    check_bind('0.0.0.0', 'x' * 16)


def test_launcher_refuses_a_public_console_without_a_token(capsys, monkeypatch):
    from rov_bringup import launcher as launch

    monkeypatch.delenv('ROV_CONSOLE_TOKEN', raising=False)
    with pytest.raises(SystemExit) as e:
        launch.parse_args(['--console', '--console-bind', '0.0.0.0'])
    assert e.value.code == 2 and 'needs a token' in capsys.readouterr().err
    a = launch.parse_args(['--console', '9000', '--console-bind', '0.0.0.0',
                           '--console-token', 'a' * 20, '--foxglove'])  # fmt: skip
    assert a.console == 9000 and a.foxglove == 8765 and a.console_token == 'a' * 20
    monkeypatch.setenv('ROV_CONSOLE_TOKEN', 'b' * 16)
    assert launch.parse_args(['--console', '--console-bind', '0.0.0.0']).console_token == 'b' * 16


def test_foxglove_layout_names_topics_of_the_contract():
    path = os.path.join(ROOT, 'ros2_ws', 'src', 'rov_bringup', 'config', 'foxglove_layout.json')
    layout = json.load(open(path))
    known = {
        f'{c.DEFAULT_NAMESPACE}/{t}'
        for t in (
            c.TOPIC_ODOM_FILTERED,
            c.TOPIC_GROUND_TRUTH,
            c.TOPIC_USBL,
            c.TOPIC_THRUSTER_CMD,
            c.TOPIC_DP_STATE,
            'scene',
            'scene_tf',
        )
    } | {c.TOPIC_DIAGNOSTICS}
    text = json.dumps(layout['configById'])
    used = {t for t in known if t in text}
    assert used == known
    for cfg in layout['configById'].values():
        for p in cfg.get('paths', []):
            assert p['value'].split('.')[0] in known
    assert set(layout['configById']) >= {'3D!rov', 'Plot!position', 'Plot!thrusters'}


# ------------------------------------------------------------------ readout, history, events
def test_readout_rows_add_up_with_units():
    from rov_bringup.console_state import NO_VALUE, readout

    est = {'n': 1.234, 'e': -2.0, 'd': 5.5, 'yaw_deg': -1.0}
    sp = {'n': 1.0, 'e': -2.5, 'd': 6.0, 'yaw_deg': 358.0}
    rows = {r['id']: r for r in readout(est, sp)['rows']}
    assert [r['unit'] for r in rows.values()] == ['m', 'm', 'm', 'deg', 'm']
    assert (rows['n']['est'], rows['n']['sp'], rows['n']['err']) == ('1.23', '1.00', '+0.23')
    assert rows['e']['err'] == '+0.50' and rows['d']['err'] == '-0.50'
    # headings in [0, 360), the error wrapped: -1 deg against 358 deg is +1 deg, not -359
    assert (rows['yaw_deg']['est'], rows['yaw_deg']['sp']) == ('359.0', '358.0')
    assert rows['yaw_deg']['err'] == '+1.0'
    assert rows['ne']['err'] == f'{math.hypot(0.234, 0.5):.2f}'
    # nothing known yet: no numbers, no error
    rows = {r['id']: r for r in readout(None, None)['rows']}
    assert all(r['est'] in (NO_VALUE, '') and r['err'] == NO_VALUE for r in rows.values())
    rows = {r['id']: r for r in readout(est, None)['rows']}
    assert (
        rows['n']['est'] == '1.23' and rows['n']['sp'] == NO_VALUE and rows['n']['err'] == NO_VALUE
    )


def test_snapshot_carries_the_readout_of_its_estimate_and_setpoint():
    s = _state_with_everything()
    snap = s.snapshot(t_wall=1.0)
    rows = {r['id']: r for r in snap['readout']['rows']}
    assert float(rows['n']['est']) == pytest.approx(snap['est']['n'], abs=0.005)
    assert float(rows['d']['sp']) == pytest.approx(snap['setpoint']['d'], abs=0.005)
    assert float(rows['e']['err']) == pytest.approx(
        snap['est']['e'] - snap['setpoint']['e'], abs=0.006
    )


def test_history_is_bounded_sampled_and_restarts_with_the_sim():
    from rov_bringup.console_history import HISTORY_FIELDS, History

    h = History(keep_s=10.0, dt_s=0.2)
    kept = sum(h.add((0.02 * i,) + (1.0,) * (len(HISTORY_FIELDS) - 1)) for i in range(2000))
    assert kept == pytest.approx(40.0 / 0.2, abs=1)  # 40 s offered at 50 Hz: 5 Hz rows
    assert len(h) == pytest.approx(10.0 / 0.2 + 1, abs=1)  # the last 10 s kept
    rows = h.rows()
    assert rows[-1][0] - rows[0][0] <= 10.0 and rows[-1][0] == pytest.approx(39.98, abs=0.2)
    assert all(0.19 < b[0] - a[0] < 0.25 for a, b in zip(rows, rows[1:]))
    assert h.add((1.0,) + (0.0,) * (len(HISTORY_FIELDS) - 1)) and len(h) == 1  # sim restarted


def test_event_log_is_bounded_and_rate_limited():
    from rov_bringup.console_history import EventLog

    log = EventLog(keep=5, rate_limit_s=2.0)
    for i in range(20):
        assert log.add('log', 'warn', f'odometry gap of 0.{i} s', t_wall=100.0 + 0.1 * i) or i
    assert len(log) == 1 and log.n_suppressed == 19  # one repeating message: one event
    ev = log.add('log', 'warn', 'odometry gap of 0.9 s', t_wall=103.0)
    assert ev['text'].endswith('(+19 like it left out)') and ev['seq'] == 2
    for i in range(10):
        log.add('command', 'info', f'command {"abcdefghij"[i]}', t_wall=200.0)
    evs = log.events()
    assert len(evs) == 5 and [e['seq'] for e in evs] == list(range(8, 13))
    with pytest.raises(ValueError):
        log.add('x', 'loud', 'y')


def _memory_state():
    s = ConsoleState()
    s.on_odometry(cv.odometry_to_msg(1.0, [0.0, 0.0, 5.0, 0.0], [0, 0, 0, 0]))
    s.on_dp_state(cv.dp_state_to_msg(0, 'off', {}))
    s.on_dp_enabled(Bool(data=False))
    s.on_thrusters_enabled(Bool(data=False))
    return s


def test_memory_turns_changes_into_events():
    from rov_bringup.console_history import ConsoleMemory

    sent = []
    mem = ConsoleMemory(on_event=sent.append, alarm_clear_s=2.0)
    s = _memory_state()
    evs = mem.observe(s, t_wall=10.0)
    kinds = [e['kind'] for e in evs]
    assert kinds[:3] == ['dp', 'armed', 'mode'] and evs[1]['text'].startswith('thrusters disarmed')
    assert 'alarm' in kinds  # thrusters disabled (gate) is an alarm
    assert mem.observe(s, t_wall=10.5) == []  # nothing changed: nothing new
    s.on_thrusters_enabled(Bool(data=True))
    s.on_dp_enabled(Bool(data=True))
    sp = dict(setpoint_n=1.0, setpoint_e=2.0, setpoint_d=5.0, setpoint_yaw_deg=30.0)
    s.on_dp_state(cv.dp_state_to_msg(0, 'dp', sp))
    evs = {e['kind']: e for e in mem.observe(s, t_wall=11.0, with_alarms=False)}
    assert evs['armed']['text'].startswith('thrusters armed') and evs['dp']['text'] == 'DP on'
    assert evs['mode']['text'] == 'off -> dp'
    assert evs['setpoint']['text'] == 'N 1.00 m, E 2.00 m, D 5.00 m, heading 30.0 deg'
    assert mem.observe(s, t_wall=11.1, with_alarms=False) == []  # the same setpoint again
    s.on_dp_state(cv.dp_state_to_msg(2, 'stale', dict(sp, reason='odometry stale')))
    (ev,) = mem.observe(s, t_wall=12.0, with_alarms=False)
    assert ev['level'] == 'error' and ev['text'] == 'dp -> stale: odometry stale'
    assert sent == mem.log.events()  # every event kept went to on_event


def test_memory_alarm_is_cleared_only_after_it_stayed_away():
    from rov_bringup.console_history import ConsoleMemory

    mem = ConsoleMemory(alarm_clear_s=2.0)
    s = _memory_state()
    mem.observe(s, t_wall=1.0)
    s.on_thrusters_enabled(Bool(data=True))  # the gate alarm goes away ...
    for t in (1.5, 2.0, 2.9):
        s.on_odometry(cv.odometry_to_msg(t, [0.0, 0.0, 5.0, 0.0], [0, 0, 0, 0]))
        assert [e['kind'] for e in mem.observe(s, t_wall=t)] in ([], ['armed'])
    s.on_odometry(cv.odometry_to_msg(3.6, [0.0, 0.0, 5.0, 0.0], [0, 0, 0, 0]))
    (ev,) = mem.observe(s, t_wall=3.6)  # ... and is cleared 2 sim-s later
    assert ev['kind'] == 'cleared' and ev['text'] == 'thrusters disabled (gate)'
    # fixes gated out: one-off, logged when raised (at most once per 30 s), never cleared
    s.on_diagnostics(_diag(dvl_gated='0'))
    s.on_diagnostics(_diag(dvl_gated='2'))
    (ev,) = mem.observe(s, t_wall=4.0)
    assert ev['kind'] == 'alarm' and ev['text'] == 'dvl: 2 fix(es) gated out'
    s.on_diagnostics(_diag(dvl_gated='2'))
    for t in (5.0, 9.0):
        s.on_odometry(cv.odometry_to_msg(t, [0.0, 0.0, 5.0, 0.0], [0, 0, 0, 0]))
        assert mem.observe(s, t_wall=t) == []
    s.on_diagnostics(_diag(dvl_gated='3'))
    assert mem.observe(s, t_wall=20.0) == []  # again within 30 s: left out
    assert mem.observe(s, t_wall=40.0)[0]['text'].endswith('(+1 like it left out)')


def test_memory_commands_refusals_and_the_history_message():
    from rov_bringup.console_history import HISTORY_FIELDS, ConsoleMemory

    mem = ConsoleMemory()
    mem.command('dp on', True, 'DP enabled', t_wall=1.0)
    mem.command('setpoint', False, 'setpoint rejected: setpoint yaw 1000 deg is beyond +-360 deg')
    mem.command('dp on', False, 'service /rov/dp/enable not available')
    mem.log_message('dp_controller', 'warn', 'setpoint rejected: outside the workspace')
    evs = mem.log.events()
    assert [e['kind'] for e in evs] == ['command', 'rejected', 'refused', 'rejected']
    assert evs[1]['text'] == 'setpoint rejected: setpoint yaw 1000 deg is beyond +-360 deg'
    assert evs[2]['text'] == 'dp on: service /rov/dp/enable not available'
    assert evs[3]['text'] == 'dp_controller: setpoint rejected: outside the workspace'
    s = _memory_state()
    sp = dict(setpoint_n=0.0, setpoint_e=0.0, setpoint_d=6.0, setpoint_yaw_deg=0.0, error_ne=0.3)
    s.on_dp_state(cv.dp_state_to_msg(0, 'dp', dict(sp, error_d=-1.0, error_yaw_deg=2.0)))
    for i in range(50):  # 1 sim-s of 50 Hz estimates: 5 rows
        s.on_odometry(cv.odometry_to_msg(1.0 + 0.02 * i, [0.1, 0.2, 5.0, 0.0], [0, 0, 0, 0]))
        mem.sample(s, t_wall=5.0)
    msg = json.loads(json.dumps(finite(mem.history_message()), allow_nan=False))
    assert msg['type'] == 'history' and msg['fields'] == list(HISTORY_FIELDS)
    assert len(msg['rows']) == 5
    row = dict(zip(msg['fields'], msg['rows'][-1]))
    assert row['n'] == 0.1 and row['sp_d'] == 6.0 and row['err_ne'] == 0.3 and row['dp'] == 1
    assert [e['kind'] for e in msg['events']][:4] == ['command', 'rejected', 'refused', 'rejected']
