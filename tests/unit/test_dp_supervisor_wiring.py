"""The DpSupervisor calls behind the controller node's flying interfaces, without ROS: the mode
parameter (check_mode_param / apply_mode_param, its MODE mirror), the holds parameters, the
gamepad actions, dp/cmd_vel as a stick, a bad stick input released, bad goal / path input."""

import math

import numpy as np
import pytest

from rov_dp_controller import supervisor as sv
from rov_dp_controller.controller_params import controller_specs, path_heading_args
from rov_msgs_py import contract as c
from rov_msgs_py.params import plain

NS = 1_000_000_000
DT = 0.02
ETA = (1.0, 2.0, 5.0, 0.3)


class Params(dict):
    """The supervisor's live parameter mapping, set as the node's ParamSet does."""


def _sup(**over):
    p = Params({s.name: plain(s.default) for s in controller_specs()})
    p.update(over)
    return sv.DpSupervisor(p, ack_when_off=True), p


def _odom(s, t, eta=ETA, nu=(0.0, 0.0, 0.0, 0.0)):
    P8 = np.eye(8) * 1e-4
    return s.on_odometry(round(t * NS), t, np.array(eta, float), np.array(nu, float), P8, 0)


def _of(events, kind):
    return [e for e in events if e[0] == kind]


def _logs(events, level=None):
    return [e[2] for e in _of(events, sv.LOG) if level is None or e[1] == level]


def _set_mode(s, p, t, **values):
    """A parameter set as the node makes it: the check on the staged set, then apply."""
    staged = dict(p, **values)
    why = s.check_mode_param(round(t * NS), staged)
    if why:
        return why, []
    p.update(values)
    return None, s.apply_mode_param(round(t * NS))


def test_the_mode_parameter_values_are_the_supervisors():
    assert tuple(c.DP_MODES) == sv.PARAM_MODES
    spec = next(s for s in controller_specs() if s.name == 'mode')
    assert tuple(spec.choices) == sv.PARAM_MODES and spec.default == 'off'


def test_mode_parameter_switches_with_its_holds_and_mirrors():
    s, p = _sup()
    why, _ = _set_mode(s, p, 1.0, mode='manual')
    assert why == 'no fresh odometry: cannot start manual'
    _odom(s, 1.0)
    why, ev = _set_mode(s, p, 1.0, mode='assisted', depth_hold=True)
    assert why is None and s.mode == 'assisted' and s.holds == {'depth': True, 'heading': False}
    assert (sv.MODE, 'assisted', True, False) in ev
    assert _of(ev, sv.ENABLED)[0][1] is True
    # an alias is taken and mirrored as the mode it names
    why, ev = _set_mode(s, p, 1.0, mode='station')
    assert why is None and s.mode == 'dp' and _of(ev, sv.MODE)[-1][1] == 'dp'
    # off needs no odometry
    why, ev = _set_mode(s, p, 5.0, mode='off')
    assert why is None and s.mode == 'off' and _of(ev, sv.MODE)[-1][1] == 'off'


def test_plan_modes_are_not_started_by_the_parameter():
    s, p = _sup()
    _odom(s, 1.0)
    for mode in ('goto', 'path'):
        why, _ = _set_mode(s, p, 1.0, mode=mode)
        assert 'dp/goto' in why and 'dp/path' in why
    assert s.mode == 'off'
    # ... but the mirror of a running one is accepted as a no-op
    assert s.goto(NS, [3.0, 2.0, 5.0, 0.3], speed=0.2)[0]
    assert s.check_mode_param(NS, dict(p, mode='goto')) is None


def test_survey_parameters_checked_then_started():
    s, p = _sup()
    _odom(s, 1.0)
    survey = dict(
        mode='survey',
        survey_origin=[1.0, 2.0],
        survey_length_m=4.0,
        survey_width_m=2.0,
        survey_spacing_m=1.0,
        survey_depth_m=6.0,
    )
    bad = dict(survey, survey_origin=[22.0, 2.0])
    why, _ = _set_mode(s, p, 1.0, **bad)
    assert why.startswith('survey waypoint 1') and 'cage' in why
    why, _ = _set_mode(s, p, 1.0, **dict(survey, survey_pattern='transects', survey_lines=[1.0]))
    assert why.startswith('survey: survey_lines')
    assert s.mode == 'off' and p['mode'] == 'off'
    why, ev = _set_mode(s, p, 1.0, **survey)
    assert why is None and s.mode == 'survey'
    assert len(s.plan.waypoints) == 6  # 3 lines of 4 m
    np.testing.assert_allclose(s.plan.waypoints[0], [1.0, 2.0, 6.0])
    assert _of(ev, sv.MODE)[-1][1] == 'survey'


def test_holds_parameters_and_gamepad_toggles():
    s, p = _sup()
    _odom(s, 1.0)
    assert s.set_mode(NS, 'manual')[0]
    p['depth_hold'] = True
    ev = s.param_changed('depth_hold', True)
    assert s.holds['depth'] and _logs(ev) == ['mode manual: depth hold']
    assert not _of(ev, sv.MODE)  # the parameter's own change: nothing to mirror
    ev = s.pilot_action(NS, 'heading_hold')
    assert s.holds == {'depth': True, 'heading': True}
    assert _of(ev, sv.MODE) == [(sv.MODE, 'manual', True, True)]
    ev = s.pilot_action(NS, 'assisted')
    assert s.mode == 'assisted'
    ev = s.pilot_action(NS, 'hold')
    assert s.mode == 'dp' and _of(ev, sv.SETPOINT)
    ev = s.pilot_action(NS, 'off')
    assert s.mode == 'off'


def test_cmd_vel_asks_its_velocity_of_assisted():
    s, p = _sup()
    _odom(s, 1.0)
    assert s.set_mode(NS, 'assisted')[0]
    lim = s.assist.limits
    want = np.array([0.2, -0.1, 0.05, math.radians(5.0)])
    s.on_cmd_vel(NS, want)
    g = (np.abs(s.stick) - lim.deadband) / (1.0 - lim.deadband) * np.asarray(lim.velocity)
    np.testing.assert_allclose(np.sign(s.stick) * g, want, atol=1e-12)
    s.on_cmd_vel(NS, [5.0, 0.0, 0.0, 0.0])  # beyond full stick: full stick
    assert s.stick[0] == 1.0 and np.all(s.stick[1:] == 0.0)
    # the reference reaches the asked velocity
    s.on_cmd_vel(NS, [0.2, 0.0, 0.0, 0.0])
    t = 1.0
    for _ in range(300):
        t += DT
        s.on_cmd_vel(round(t * NS), [0.2, 0.0, 0.0, 0.0])
        _odom(s, t)
    assert s.assist.nu_d[0] == pytest.approx(0.2, abs=1e-5)  # its 0.5 s approach, 12 tau


def test_a_bad_stick_input_releases_the_stick_logged_once():
    s, p = _sup()
    _odom(s, 1.0)
    s.on_stick(NS, [0.8, 0.0, 0.0, 0.0])
    ev = s.on_stick_error(NS, 'joy axes must be finite')
    assert np.all(s.stick == 0.0) and s.stick_rx_ns == NS
    assert _logs(ev, 'warn') == ['stick input dropped, stick released: joy axes must be finite']
    assert _logs(s.on_stick_error(NS, 'again')) == []  # once per run of bad ones
    assert _logs(s.on_cmd_vel(NS, [float('nan'), 0.0, 0.0, 0.0])) == []
    s.on_stick(NS, [0.1, 0.0, 0.0, 0.0])
    assert len(_logs(s.on_stick_error(NS, 'third'))) == 1


def test_unreadable_goal_and_path_are_refused_with_the_reason():
    s, _p = _sup()
    assert _logs(s.on_input_error('goto', 'quaternion has zero norm'), 'warn') == [
        'goto refused: quaternion has zero norm'
    ]
    assert s.mode == 'off'


def test_path_heading_parameters():
    p = {s.name: plain(s.default) for s in controller_specs()}
    assert path_heading_args(p) == ('path', None)
    p.update(path_heading='fixed', path_heading_deg=90.0)
    assert path_heading_args(p) == ('fixed', pytest.approx(math.pi / 2))
    p.update(path_heading='point', path_face_point=[3.0, 4.0])
    assert path_heading_args(p) == ('point', [3.0, 4.0])
