"""rovctl's flying commands (rov_bringup.commands): the parameters and messages of mode, goto,
path, survey and jog, and the path files, without ROS nodes."""

import math

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rcl_interfaces.srv import SetParametersAtomically

from rov_bringup import commands as cmd
from rov_bringup import rovctl
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv


def test_mode_params():
    assert cmd.mode_params('manual', depth_hold=True) == {
        'depth_hold': True,
        'heading_hold': False,
        'mode': 'manual',
    }
    assert cmd.mode_params('station') == {'mode': 'station'}
    with pytest.raises(cmd.CommandError, match='not one of'):
        cmd.mode_params('warp')
    with pytest.raises(cmd.CommandError, match='manual and assisted'):
        cmd.mode_params('dp', heading_hold=True)


def test_params_request_types_and_outcome():
    c_ = cmd.params(
        {'mode': 'survey', 'depth_hold': True, 'survey_speed': 1, 'survey_origin': [1, 2]}
    )
    assert c_.srv_type is SetParametersAtomically
    assert c_.service == f'{c.NODE_CONTROLLER}/set_parameters_atomically'
    req = cmd.request(c_)
    types = [(p.name, p.value.type) for p in req.parameters]
    assert types == [
        ('mode', ParameterType.PARAMETER_STRING),
        ('depth_hold', ParameterType.PARAMETER_BOOL),
        ('survey_speed', ParameterType.PARAMETER_DOUBLE),
        ('survey_origin', ParameterType.PARAMETER_DOUBLE_ARRAY),
    ]
    assert list(req.parameters[3].value.double_array_value) == [1.0, 2.0]
    res = SetParametersAtomically.Response(result=SetParametersResult(successful=False, reason='x'))
    assert cmd.outcome(c_, res) == (False, 'refused: x')
    res.result.successful = True
    assert cmd.outcome(c_, res)[0] is True


def test_survey_and_path_params():
    v = cmd.survey_params('lawnmower', origin=[1, 2], length_m=10, speed=None, heading='path')
    assert v == {
        'survey_pattern': 'lawnmower',
        'survey_origin': [1.0, 2.0],
        'survey_length_m': 10.0,
        'survey_heading': 'path',
        'mode': 'survey',
    }
    assert list(v)[-1] == 'mode'  # applied after the pattern's values
    with pytest.raises(cmd.CommandError, match='finite'):
        cmd.survey_params('lawnmower', length_m=float('nan'))
    with pytest.raises(cmd.CommandError):
        cmd.survey_params('spiral')
    assert cmd.path_params(speed=0.2, heading='point', face=(1, 2)) == {
        'path_speed': 0.2,
        'path_heading': 'point',
        'path_face_point': [1.0, 2.0],
    }
    with pytest.raises(cmd.CommandError):
        cmd.path_params(heading='sideways')


def test_goto_path_and_jog_messages():
    m = cmd.goto_msg(2, -1, 6, 45)
    np.testing.assert_allclose(cv.setpoint_from_msg(m), [2, -1, 6, math.radians(45)])
    with pytest.raises(cmd.CommandError, match='setpoint rejected'):
        cmd.goto_msg(float('nan'), 0, 5, 0)
    assert len(cmd.path_msg([[0, 0, 5], [1, 0, 5]]).poses) == 2
    with pytest.raises(cmd.CommandError, match='path rejected'):
        cmd.path_msg([[0, 0, float('inf')]])
    assert cmd.jog_velocity('yaw', 10) == [0.0, 0.0, 0.0, pytest.approx(math.radians(10))]
    assert cmd.jog_velocity('sway', -0.2) == [0.0, -0.2, 0.0, 0.0]
    with pytest.raises(cmd.CommandError):
        cmd.jog_velocity('roll', 1)


def test_path_files(tmp_path):
    y = tmp_path / 'p.yaml'
    y.write_text('- [0, 0, 5]\n- [2, 0, 5]\n')
    np.testing.assert_array_equal(cmd.load_waypoints(str(y)), [[0, 0, 5], [2, 0, 5]])
    y.write_text('waypoints:\n  - [1, 1, 4]\n')
    assert cmd.load_waypoints(str(y)).shape == (1, 3)
    f = tmp_path / 'p.csv'
    f.write_text('n,e,d\n0,0,5\n# a comment\n2,1,5.5\n')
    np.testing.assert_array_equal(cmd.load_waypoints(str(f)), [[0, 0, 5], [2, 1, 5.5]])
    for text, name in (('- [0, 0]\n', 'a.yaml'), ('1,2,x\n', 'b.csv'), ('', 'c.yaml')):
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(cmd.CommandError, match=name):
            cmd.load_waypoints(str(p))
    with pytest.raises(cmd.CommandError, match='cannot be read'):
        cmd.load_waypoints(str(tmp_path / 'missing.yaml'))


def test_cli_refuses_garbage_before_any_session(tmp_path, capsys):
    bad = tmp_path / 'bad.csv'
    bad.write_text('1,2\n')
    with pytest.raises(SystemExit):
        rovctl.main(['mode', 'warp'])
    with pytest.raises(SystemExit):
        rovctl.main(['jog', 'roll', '1'])
    assert rovctl.main(['path', str(bad)]) == 1  # read before a ROS session starts
    assert 'bad.csv' in capsys.readouterr().err
