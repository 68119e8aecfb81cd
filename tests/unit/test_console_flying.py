"""The console's flying commands (issue 26), pure: the mode, go-to, path, survey, jog and
gamepad commands of the page (parsed and checked as rovctl's, the same parameter sets and
messages), the browser gamepad -> stock joy node layout -> the controller's joy.yaml mapping,
the active plan (PlanWatch), in-position and path progress in the state message, the cage of
the site file, and the Foxglove scene's cage margin, plan and stop point."""

import math

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue

from rov_bringup import commands
from rov_bringup.console_plan import PlanWatch, parameter_values, progress_of
from rov_bringup.console_state import ConsoleState, cage_json
from rov_msgs_py import convert as cv
from rov_msgs_py.joy import JoyMapper, load_joy_mapping
from rov_msgs_py.site import Cage, load_site


# ------------------------------------------------------------------ commands
def test_mode_command_is_rovctls_parameter_set():
    cmd = commands.parse({'cmd': 'mode', 'mode': 'assisted', 'depth_hold': True})
    assert cmd.kind == 'params'
    assert dict(cmd.params) == commands.mode_params('assisted', depth_hold=True)
    assert cmd.describe() == 'mode assisted, depth hold'
    st = commands.parse({'cmd': 'mode', 'mode': 'station', 'depth_hold': True})
    assert dict(st.params) == {'mode': 'station'}  # holds are for manual / assisted only
    req = commands.request(cmd)
    assert [p.name for p in req.parameters] == ['depth_hold', 'heading_hold', 'mode']
    with pytest.raises(commands.CommandError, match='is not one of'):
        commands.parse({'cmd': 'mode', 'mode': 'warp'})
    with pytest.raises(commands.CommandError, match='true or false'):
        commands.parse({'cmd': 'mode', 'mode': 'manual', 'depth_hold': 'yes'})


def test_goto_command_sets_the_speed_then_publishes_rovctls_pose():
    cmd = commands.parse({'cmd': 'goto', 'n': 3, 'e': -2, 'd': 5, 'yaw_deg': 90, 'speed': 0.2})
    assert cmd.kind == 'goto' and cmd.setpoint == (3.0, -2.0, 5.0, 90.0)
    assert dict(cmd.params) == {'goto_speed': 0.2}
    m = commands.topic_message(cmd, 12.5)
    ref = commands.goto_msg(3, -2, 5, 90)  # rovctl goto's message
    assert m.pose == ref.pose and m.header.frame_id == ref.header.frame_id
    assert cv.setpoint_from_msg(m)[3] == pytest.approx(math.pi / 2)
    assert not commands.parse({'cmd': 'goto', 'n': 0, 'e': 0, 'd': 1, 'yaw_deg': 0}).params
    for bad, why in (
        ({'n': 0, 'e': 0, 'd': 1, 'yaw_deg': 720}, 'beyond \\+-360'),
        ({'n': 0, 'e': 0, 'd': 1, 'yaw_deg': 0, 'speed': 'fast'}, '"speed" must be a number'),
        ({'n': float('nan'), 'e': 0, 'd': 1, 'yaw_deg': 0}, 'finite'),
    ):
        with pytest.raises(commands.CommandError, match=why):
            commands.parse(dict(bad, cmd='goto'))


def test_path_command_is_a_nav_path_with_its_parameters():
    wp = [[1, 0, 4], [1, 5, 4], [-2, 5, 4.5]]
    cmd = commands.parse({'cmd': 'path', 'waypoints': wp, 'speed': 0.25})
    assert cmd.kind == 'path' and dict(cmd.params) == {'path_speed': 0.25}
    m = commands.topic_message(cmd, 1.0)
    assert np.allclose(cv.path_from_msg(m), wp)
    assert cmd.describe() == 'path of 3 waypoints at 0.25 m/s'
    for bad, why in (
        ([], 'list of'),
        ([[1, 2]], 'must be \\[N, E, D\\]'),
        ([[1, 2, 'x']], 'must be a number'),
    ):
        with pytest.raises(commands.CommandError, match=why):
            commands.parse({'cmd': 'path', 'waypoints': bad})
    with pytest.raises(commands.CommandError, match='heading must be'):
        commands.parse({'cmd': 'path', 'waypoints': wp, 'heading': 'sideways'})


def test_survey_command_is_rovctls_survey_parameter_set():
    obj = {
        'cmd': 'survey',
        'origin': [2, -3],
        'length_m': 10,
        'width_m': 3,
        'line_heading_deg': 90,
        'spacing_m': 1,
        'depth_m': 5,
        'speed': 0.25,
    }
    cmd = commands.parse(obj)
    want = commands.survey_params(
        'lawnmower',
        origin=[2, -3],
        length_m=10,
        width_m=3,
        line_heading_deg=90,
        spacing_m=1,
        depth_m=5,
        speed=0.25,
        heading='fixed',
    )
    assert cmd.kind == 'params' and dict(cmd.params) == want
    assert list(dict(cmd.params))[-1] == 'mode'  # all or none, the mode last
    with pytest.raises(commands.CommandError, match='origin'):
        commands.parse(dict(obj, origin=[1]))
    with pytest.raises(commands.CommandError, match='"spacing_m" must be a number'):
        commands.parse({k: v for k, v in obj.items() if k != 'spacing_m'})


def test_jog_is_a_body_velocity_on_cmd_vel():
    cmd = commands.parse({'cmd': 'jog', 'u': 0.3, 'r_deg': -10})
    assert cmd.kind == 'jog' and cmd.kind in commands.STREAM_KINDS
    m = commands.topic_message(cmd, 3.0)
    v = cv.cmd_vel_from_msg(m)
    assert v == pytest.approx([0.3, 0.0, 0.0, math.radians(-10)])
    assert v == pytest.approx(commands.jog_velocity('surge', 0.3) + np.array([0, 0, 0, v[3]]))
    zero = commands.parse({'cmd': 'jog'})  # keys released: all zero
    assert not any(zero.velocity)
    with pytest.raises(commands.CommandError, match='jog beyond'):
        commands.parse({'cmd': 'jog', 'u': 5.0})
    with pytest.raises(commands.CommandError, match='"w" must be a number'):
        commands.parse({'cmd': 'jog', 'w': None})


# ------------------------------------------------------------------ gamepad
def _standard(lx=0.0, ly=0.0, rx=0.0, ry=0.0, pressed=()):
    """A browser Gamepad of the standard mapping: 4 axes (right / down positive), 17 buttons."""
    buttons = [1.0 if k in pressed else 0.0 for k in range(17)]
    return [lx, ly, rx, ry], buttons


STD_A, STD_B, STD_X, STD_Y, STD_LB, STD_BACK, STD_UP, STD_LEFT = 0, 1, 2, 3, 4, 8, 12, 14


def test_gamepad_is_mapped_to_the_joy_node_layout_and_joy_yaml():
    mapper = JoyMapper(load_joy_mapping())  # the controller's own mapping of config/joy.yaml
    mapper.update(*commands.standard_gamepad_to_joy(*_standard()))  # first: records buttons
    # left stick pushed up (browser: -1) with the deadman (left shoulder) held: full surge
    axes, buttons = commands.standard_gamepad_to_joy(*_standard(ly=-1.0, pressed=(STD_LB,)))
    assert len(axes) == 6 and len(buttons) == 15
    stick, actions = mapper.update(axes, buttons)
    assert stick == pytest.approx([1.0, 0.0, 0.0, 0.0]) and actions == []
    # left stick right: sway to starboard; right stick down: heave down; right stick right: yaw
    stick, _ = mapper.update(
        *commands.standard_gamepad_to_joy(*_standard(lx=0.5, ry=0.4, rx=0.3, pressed=(STD_LB,)))
    )
    assert stick == pytest.approx([0.0, 0.5, 0.4, 0.3])
    # the deadman released: nothing moves
    stick, _ = mapper.update(*commands.standard_gamepad_to_joy(*_standard(ly=-1.0)))
    assert stick == pytest.approx([0.0] * 4)
    # the buttons: A assisted, B hold, X manual, Y station, back off, d-pad up / left holds
    names = {
        STD_A: 'assisted',
        STD_B: 'hold',
        STD_X: 'manual',
        STD_Y: 'station',
        STD_BACK: 'off',
        STD_UP: 'depth_hold',
        STD_LEFT: 'heading_hold',
    }
    for k, action in names.items():
        _s, actions = mapper.update(*commands.standard_gamepad_to_joy(*_standard(pressed=(k,))))
        assert actions == [action], (k, actions)
        mapper.update(*commands.standard_gamepad_to_joy(*_standard()))


def test_joy_command_from_the_page():
    axes, buttons = _standard(ly=-0.5, pressed=(STD_LB,))
    cmd = commands.parse({'cmd': 'joy', 'axes': axes, 'buttons': buttons})
    m = commands.topic_message(cmd, 2.0)
    a, b = cv.joy_from_msg(m)
    assert a[1] == pytest.approx(0.5) and b[9] == 1 and sum(b) == 1
    with pytest.raises(commands.CommandError, match='standard mapping'):
        commands.parse({'cmd': 'joy', 'axes': axes, 'buttons': buttons, 'mapping': ''})
    with pytest.raises(commands.CommandError, match='at most'):
        commands.parse({'cmd': 'joy', 'axes': [0.0] * 40, 'buttons': []})
    with pytest.raises(commands.CommandError, match='must be a number'):
        commands.parse({'cmd': 'joy', 'axes': ['x'], 'buttons': []})
    big = commands.standard_gamepad_to_joy([3.0, -7.0], [])  # clipped, missing ones zero
    assert big[0][:2] == [-1.0, 1.0] and big[0][2:] == [0.0] * 4 and big[1] == [0] * 15


# ------------------------------------------------------------------ plans and progress
def _param(name, v):
    if isinstance(v, str):
        val = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    elif isinstance(v, list):
        val = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=v)
    else:
        val = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))
    return Parameter(name=name, value=val)


def test_plan_watch_shows_the_plan_that_runs():
    pw = PlanWatch('/rov/dp_controller')
    assert pw.plan('dp') is None and pw.plan('goto') is None
    pw.on_goto([3.0, 4.0, 5.0, 0.0])
    assert pw.plan('goto', [3.0, 4.0, 5.0]) == {'kind': 'goto', 'waypoints': [[3.0, 4.0, 5.0]]}
    pw.on_path(np.array([[0.0, 0.0, 5.0], [5.0, 0.0, 5.0]]))
    pw.on_path(np.array([[0.0, 0.0, 5.0], [40.0, 0.0, 5.0]]))  # refused: not the one running
    assert pw.plan('path', [5.0, 0.0, 5.0])['waypoints'][-1] == [5.0, 0.0, 5.0]
    assert pw.plan('path', [9.0, 9.0, 9.0]) is None
    assert pw.plan('station', [5.0, 0.0, 5.0]) is None
    # the survey: the controller's parameters (defaults, then /parameter_events)
    ev = ParameterEvent(node='/rov/dp_controller')
    ev.changed_parameters = [
        _param('survey_origin', [1.0, 2.0]),
        _param('survey_length_m', 10.0),
        _param('survey_width_m', 3.0),
        _param('survey_spacing_m', 1.0),
        _param('survey_line_heading_deg', 0.0),
        _param('survey_depth_m', 6.0),
        _param('mode', 'survey'),
    ]
    other = ParameterEvent(
        node='/other/dp_controller', changed_parameters=[_param('survey_depth_m', 1)]
    )
    pw.on_parameters(other.node, parameter_values(other))
    pw.on_parameters(ev.node, parameter_values(ev))
    wp = np.array(pw.plan('survey')['waypoints'])
    assert wp.shape == (8, 3) and np.allclose(wp[:, 2], 6.0)  # 4 lines of 2 points
    assert wp[0] == pytest.approx([1.0, 2.0, 6.0]) and wp[1] == pytest.approx([11.0, 2.0, 6.0])
    assert wp[2] == pytest.approx([11.0, 3.0, 6.0])  # the next line 1 m to starboard (E)


def test_state_has_in_position_progress_plan_and_the_sites_cage():
    site = load_site()
    s = ConsoleState(site.cage, ekf_name='/rov/ekf')
    j = cage_json(s.cage, site.path)
    assert j['radius_m'] == 25.0 and j['margin_m'] == 2.0 and j['inner_radius_m'] == 23.0
    assert j['max_depth_m'] == 18.0 and j['site_file'].endswith('site.yaml')
    vals = dict(setpoint_n=5.0, setpoint_e=0.0, setpoint_d=5.0, setpoint_yaw_deg=0.0)
    vals.update(in_position=1, leg=1, legs=3, leg_length_m=5.0, along_track_m=2.0)
    vals.update(cross_track_m=-0.05, time_to_go_s=30.0)
    s.on_dp_state(cv.dp_state_to_msg(0, 'path', vals))
    s.plans.on_path([[0.0, 0.0, 5.0], [5.0, 0.0, 5.0]])
    snap = s.snapshot(0.0)
    assert snap['in_position'] is True
    assert snap['progress'] == {
        'leg': 1,
        'legs': 3,
        'leg_length_m': 5.0,
        'along_track_m': 2.0,
        'cross_track_m': -0.05,
        'time_to_go_s': 30.0,
    }
    assert snap['plan']['kind'] == 'path' and len(snap['plan']['waypoints']) == 2
    assert snap['holds'] is None
    s.on_dp_state(
        cv.dp_state_to_msg(0, 'assisted', dict(in_position=0, depth_hold=1, heading_hold=0))
    )
    snap = s.snapshot(0.0)
    assert snap['in_position'] is False and snap['progress'] is None and snap['plan'] is None
    assert snap['holds'] == {'depth': True, 'heading': False}
    assert progress_of({'leg': 1.0}) is None


def _entities(state):
    """The scene's entities, decoded as a Foxglove client does (protobuf, its schema)."""
    from foxglove.messages import SceneUpdate
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    from rov_bringup import foxglove_scene

    fds = descriptor_pb2.FileDescriptorSet.FromString(SceneUpdate.get_schema().data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName('foxglove.SceneUpdate'))
    upd = cls.FromString(foxglove_scene.scene_update(state, [], 1.0).encode())
    return {e.id: e for e in upd.entities}


def test_foxglove_scene_has_the_margin_ring_the_plan_and_the_stop_point():

    s = ConsoleState(Cage(radius_m=10.0, depth_m=8.0, margin_m=1.5), ekf_name='/rov/ekf')
    vals = dict(setpoint_n=2.0, setpoint_e=1.0, setpoint_d=4.0, setpoint_yaw_deg=0.0)
    s.on_dp_state(cv.dp_state_to_msg(0, 'dp', vals))
    ents = _entities(s)
    ring = ents['cage_margin'].lines
    assert len(ring) == 2
    for line, d in zip(ring, (0.0, 6.5)):
        r = [math.hypot(p.x, p.y) for p in line.points]
        assert r == pytest.approx([8.5] * len(r)) and {p.z for p in line.points} == {d}
    stop = ents['stop_point'].lines[0].points
    assert max(abs(math.hypot(p.x - 2.0, p.y - 1.0) - 0.10) for p in stop) < 1e-9
    assert 'plan' not in ents
    s.on_dp_state(cv.dp_state_to_msg(0, 'goto', dict(vals, setpoint_n=3.0)))
    s.plans.on_goto([3.0, 1.0, 4.0])
    ents = _entities(s)
    assert 'stop_point' not in ents
    assert [(p.x, p.y, p.z) for p in ents['plan'].lines[0].points] == [(3.0, 1.0, 4.0)]
