"""Operator commands, shared by rovctl and the operator console: parsing, validation, the service
request of each and the reading of its answer. Pure: message types only, no rclpy.

A command is a :class:`Command` (``kind`` one of KINDS); :func:`parse` makes one from the
console's JSON object (``{"cmd": "setpoint", "n": 2, "e": -1, "d": 6, "yaw_deg": 45}``) and the
``dp`` / ``hold`` / ``thrusters`` / ``setpoint`` helpers from Python values (rovctl's argv).
Every setpoint is checked here with the controller's own check (``convert.setpoint_from_param``,
i.e. ``convert.validate_setpoint``: finite, |yaw| <= 360 deg, the hard position limit) before a
request exists, and the controller checks it again against its workspace; so a setpoint from the
console and one from rovctl meet exactly the same checks and produce the same request.

=============  ===================================  =========================================
kind           service (relative to the namespace)  request
=============  ===================================  =========================================
dp             dp/enable (std_srvs/SetBool)         data = on
hold           dp/hold (std_srvs/Trigger)           -
thrusters      thrusters/enable (std_srvs/SetBool)  data = on
setpoint       dp_controller/set_parameters         setpoint = [N, E, D, yaw_deg] (double[])
params         dp_controller/                       the parameters, all or none (mode,
               set_parameters_atomically            depth_hold, goto_speed, survey_* ...)
=============  ===================================  =========================================

The console's flying commands (:func:`parse`): ``mode`` and ``survey`` are ``params`` commands
(``mode_params``, ``survey_params``: rovctl's); ``goto`` and ``path`` set their speed parameter
through ``params`` and then publish on dp/goto (PoseStamped) / dp/path (nav_msgs/Path), the
controller's answer being dp/state (``plan_accepted``) or its ``<what> refused: <reason>`` log;
``jog`` (dp/cmd_vel TwistStamped) and ``joy`` (sensor_msgs/Joy on ``joy``, a browser gamepad
mapped to the stock joy node's layout by ``standard_gamepad_to_joy``) are streams without an
answer (``topic_message``).

Flying (rovctl mode / goto / path / survey / jog): ``mode_params``, ``survey_params`` and
``path_params`` give the controller parameters of a command (a ``params`` Command sets them);
``goto_msg``, ``path_msg`` and ``jog_velocity`` the messages for dp/goto, dp/path and
dp/cmd_vel; ``load_waypoints`` reads a path file (YAML or CSV).
"""

import csv
import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
import yaml
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from sensor_msgs.msg import Joy
from std_srvs.srv import SetBool, Trigger

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

KINDS = ('dp', 'hold', 'thrusters', 'setpoint', 'mode', 'goto', 'path', 'survey', 'jog', 'joy')
#: kinds sent as topic messages, not service requests: the plans (dp/goto, dp/path: the
#: controller's answer is dp/state or its '<what> refused: <reason>' log) and the streams
#: (dp/cmd_vel, joy: no answer, sent at the page's rate)
PLAN_KINDS = ('goto', 'path')
STREAM_KINDS = ('jog', 'joy')
#: the console's jog and gamepad limits: |u|, |v|, |w| (m/s) and |r| (deg/s) of a jog (the
#: controller clips to its full-stick velocity anyway); the most axes / buttons of a gamepad
JOG_MAX_MPS = 2.0
JOG_MAX_DEG_S = 90.0
JOY_MAX_CHANNELS = 32

#: kind -> (service type, service name relative to the namespace); mode and survey are
#: ``params`` commands; goto and path set their parameters (if any) through ``params`` first
SERVICES = {
    'dp': (SetBool, c.SRV_DP_ENABLE),
    'hold': (Trigger, c.SRV_DP_HOLD),
    'thrusters': (SetBool, c.SRV_THRUSTERS_ENABLE),
    'setpoint': (SetParameters, f'{c.NODE_CONTROLLER}/set_parameters'),
    'params': (SetParametersAtomically, f'{c.NODE_CONTROLLER}/set_parameters_atomically'),
}
#: topic kinds -> (message type, topic relative to the namespace, the contract's QoS)
TOPICS = {
    'goto': (PoseStamped, c.TOPIC_GOTO, 'QOS_COMMAND'),
    'path': (Path, c.TOPIC_PATH, 'QOS_COMMAND'),
    'jog': (TwistStamped, c.TOPIC_CMD_VEL, 'QOS_PILOT'),
    'joy': (Joy, c.TOPIC_JOY, 'QOS_PILOT'),
}
#: rovctl jog: axis -> index in [u, v, w, r]; yaw is given in deg/s
JOG_AXES = {'surge': 0, 'sway': 1, 'heave': 2, 'yaw': 3}


class CommandError(ValueError):
    """A command refused before any request (its text is the reason shown to the operator)."""


@dataclass(frozen=True)
class Command:
    kind: str
    on: bool = False  # dp, thrusters
    setpoint: Tuple[float, float, float, float] = ()  # N, E, D (m), yaw (deg)
    params: Tuple[Tuple[str, object], ...] = ()  # params: (name, value) in order
    waypoints: Tuple[Tuple[float, float, float], ...] = ()  # path: N, E, D (m)
    velocity: Tuple[float, ...] = ()  # jog: u, v, w (m/s), r (rad/s)
    joy: Tuple[Tuple[float, ...], Tuple[int, ...]] = ((), ())  # joy: axes, buttons (joy layout)
    what: str = ''  # the text of describe() when set

    @property
    def service(self) -> str:
        return SERVICES[self.kind][1]

    @property
    def srv_type(self):
        return SERVICES[self.kind][0]

    def describe(self) -> str:
        if self.what:
            return self.what
        if self.kind in ('dp', 'thrusters'):
            return f'{self.kind} {"on" if self.on else "off"}'
        if self.kind == 'setpoint':
            return 'setpoint ' + ' '.join(f'{x:g}' for x in self.setpoint)
        if self.kind == 'params':
            return ', '.join(f'{k}={v}' for k, v in self.params)
        return self.kind


def check_setpoint(n, e, d, yaw_deg) -> Tuple[float, float, float, float]:
    """The setpoint [N, E, D, yaw_deg] as floats, or CommandError('setpoint rejected: <why>')
    (``convert.setpoint_from_param``, the controller's own check)."""
    try:
        cv.setpoint_from_param([n, e, d, yaw_deg])
    except cv.MessageError as err:
        raise CommandError(f'setpoint rejected: {err}') from None
    return (float(n), float(e), float(d), float(yaw_deg))


def dp(on: bool) -> Command:
    return Command('dp', on=bool(on))


def hold() -> Command:
    return Command('hold')


def thrusters(on: bool) -> Command:
    return Command('thrusters', on=bool(on))


def setpoint(n, e, d, yaw_deg) -> Command:
    return Command('setpoint', setpoint=check_setpoint(n, e, d, yaw_deg))


def params(values: dict) -> Command:
    """Set the controller parameters ``values`` (name -> bool, float, str or list of floats),
    in order, all or none."""
    return Command('params', params=tuple(values.items()))


def mode_params(mode: str, depth_hold=None, heading_hold=None) -> dict:
    """The parameters of ``rovctl mode``: the mode and, for manual and assisted, both holds
    (a flag not given is off)."""
    if mode not in c.DP_MODES:
        raise CommandError(f'mode {mode!r} is not one of {", ".join(c.DP_MODES)}')
    out = {}
    if mode in ('manual', 'assisted'):
        out = {'depth_hold': bool(depth_hold), 'heading_hold': bool(heading_hold)}
    elif depth_hold or heading_hold:
        raise CommandError(f'--depth-hold / --heading-hold are for manual and assisted, not {mode}')
    out['mode'] = mode
    return out


def _finite_number(what, v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise CommandError(f'{what} must be a number, got {v!r}') from None
    if not math.isfinite(x):
        raise CommandError(f'{what} must be finite, got {x}')
    return x


def path_params(speed=None, heading=None, heading_deg=None, face=None) -> dict:
    """The dp/path parameters of ``rovctl path`` (the ones given)."""
    out = {}
    if speed is not None:
        out['path_speed'] = _finite_number('speed', speed)
    if heading is not None:
        if heading not in ('path', 'fixed', 'point'):
            raise CommandError(f'heading must be path, fixed or point, got {heading!r}')
        out['path_heading'] = heading
    if heading_deg is not None:
        out['path_heading_deg'] = _finite_number('heading_deg', heading_deg)
    if face is not None:
        out['path_face_point'] = [_finite_number('face', x) for x in face]
    return out


def survey_params(pattern: str, **kw) -> dict:
    """The parameters of ``rovctl survey PATTERN ...`` (survey_<key> for each key given),
    then mode survey (the controller starts it once all are set)."""
    if pattern not in ('lawnmower', 'transects'):
        raise CommandError(f'survey pattern must be lawnmower or transects, got {pattern!r}')
    out = {'survey_pattern': pattern}
    for k, v in kw.items():
        if v is None:
            continue
        if isinstance(v, str):
            out[f'survey_{k}'] = v
        elif isinstance(v, (list, tuple)):
            out[f'survey_{k}'] = [_finite_number(k, x) for x in v]
        else:
            out[f'survey_{k}'] = _finite_number(k, v)
    out['mode'] = 'survey'
    return out


def goto_msg(n, e, d, yaw_deg):
    """The dp/goto PoseStamped of a goal [N, E, D (m), yaw (deg)] (the setpoint check)."""
    sp = check_setpoint(n, e, d, yaw_deg)
    return cv.setpoint_to_msg(0.0, [sp[0], sp[1], sp[2], math.radians(sp[3])])


def path_msg(waypoints):
    """The dp/path nav_msgs/Path of N x 3 waypoints [N, E, D] (checked by the controller's
    own reading, convert.path_from_msg)."""
    m = cv.path_to_msg(0.0, waypoints)
    try:
        cv.path_from_msg(m)
    except cv.MessageError as err:
        raise CommandError(f'path rejected: {err}') from None
    return m


def load_waypoints(path: str) -> np.ndarray:
    """A path file: YAML (a list of [N, E, D], or a mapping with ``waypoints:``) or CSV
    (rows N, E, D; a header row of names is skipped) -> N x 3. CommandError with the reason."""
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read()
    except OSError as e:
        raise CommandError(f'{path}: cannot be read ({e.strerror})') from None
    try:
        if path.lower().endswith('.csv'):
            rows = [r for r in csv.reader(text.splitlines()) if r and not r[0].startswith('#')]
            if rows and not _numeric(rows[0][0]):
                rows = rows[1:]
            wp = [[float(x) for x in r] for r in rows]
        else:
            doc = yaml.safe_load(text)
            wp = doc.get('waypoints') if isinstance(doc, dict) else doc
        a = np.asarray(wp, dtype=float)
    except (ValueError, TypeError, yaml.YAMLError) as e:
        raise CommandError(f'{path}: not a list of [N, E, D] waypoints ({e})') from None
    if a.ndim != 2 or a.shape[1] != 3 or len(a) == 0 or not np.all(np.isfinite(a)):
        raise CommandError(f'{path}: needs rows of 3 finite values N, E, D, got {a.shape}')
    return a


def _numeric(s) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def jog_velocity(axis: str, value) -> list:
    """``rovctl jog AXIS VALUE``: the body velocity [u, v, w, r] (VALUE m/s, yaw deg/s)."""
    if axis not in JOG_AXES:
        raise CommandError(f'jog axis must be one of {", ".join(JOG_AXES)}, got {axis!r}')
    v = [0.0] * 4
    x = _finite_number('jog value', value)
    v[JOG_AXES[axis]] = math.radians(x) if axis == 'yaw' else x
    return v


def _bool(obj: dict, key: str) -> bool:
    v = obj.get(key)
    if not isinstance(v, bool):
        raise CommandError(f'{obj.get("cmd")}: "{key}" must be true or false, got {v!r}')
    return v


def _number(obj: dict, key: str) -> float:
    v = obj.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CommandError(f'setpoint rejected: "{key}" must be a number, got {v!r}')
    return float(v)  # finiteness and limits: check_setpoint, as for rovctl


def _field(obj: dict, key: str, what: str, default=None) -> float:
    """obj[key] as a finite float (``default`` when absent and a default is given)."""
    v = obj.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CommandError(f'{what}: "{key}" must be a number, got {v!r}')
    x = float(v)
    if not math.isfinite(x):
        raise CommandError(f'{what}: "{key}" must be finite, got {x}')
    return x


def _parse_mode(obj: dict) -> Command:
    mode = obj.get('mode')
    holds = {}
    for k in ('depth_hold', 'heading_hold'):
        if k in obj:
            holds[k] = _bool(obj, k)
    if mode not in ('manual', 'assisted'):
        holds = {}
    values = mode_params(mode, **holds)
    extra = ''.join(f', {k.split("_")[0]} hold' for k, v in holds.items() if v)
    return Command('params', params=tuple(values.items()), what=f'mode {mode}{extra}')


def _parse_goto(obj: dict) -> Command:
    sp = check_setpoint(*(_field(obj, k, 'goto') for k in ('n', 'e', 'd', 'yaw_deg')))
    values = {}
    if obj.get('speed') is not None:
        values['goto_speed'] = _field(obj, 'speed', 'goto')
    what = 'goto ' + ' '.join(f'{x:g}' for x in sp)
    if values:
        what += f' at {values["goto_speed"]:g} m/s'
    return Command('goto', setpoint=sp, params=tuple(values.items()), what=what)


def _parse_path(obj: dict) -> Command:
    wp = obj.get('waypoints')
    if not isinstance(wp, list) or not wp:
        raise CommandError('path: "waypoints" must be a list of [N, E, D]')
    rows = []
    for k, p in enumerate(wp):
        if not isinstance(p, list) or len(p) != 3:
            raise CommandError(f'path: waypoint {k} must be [N, E, D], got {p!r}')
        rows.append(tuple(_field(dict(zip('ned', p)), x, f'path waypoint {k}') for x in 'ned'))
    path_msg(rows)  # the controller's own reading of the message
    values = path_params(
        speed=obj.get('speed'), heading=obj.get('heading'), heading_deg=obj.get('heading_deg')
    )
    what = f'path of {len(rows)} waypoints'
    if 'path_speed' in values:
        what += f' at {values["path_speed"]:g} m/s'
    return Command('path', waypoints=tuple(rows), params=tuple(values.items()), what=what)


def _parse_survey(obj: dict) -> Command:
    o = obj.get('origin')
    if not isinstance(o, list) or len(o) != 2:
        raise CommandError('survey: "origin" must be [N, E]')
    kw = {
        'origin': [
            _field(dict(n=o[0]), 'n', 'survey origin'),
            _field(dict(e=o[1]), 'e', 'survey origin'),
        ]
    }
    for k in ('length_m', 'width_m', 'spacing_m', 'depth_m', 'speed', 'line_heading_deg'):
        kw[k] = _field(obj, k, 'survey')
    heading = obj.get('heading', 'fixed')
    if heading not in ('fixed', 'path'):
        raise CommandError(f'survey: heading must be fixed or path, got {heading!r}')
    kw['heading'] = heading
    values = survey_params('lawnmower', **kw)
    what = (
        f'survey lawnmower from [{kw["origin"][0]:g}, {kw["origin"][1]:g}] '
        f'{kw["length_m"]:g} x {kw["width_m"]:g} m along {kw["line_heading_deg"]:g} deg, '
        f'spacing {kw["spacing_m"]:g} m, depth {kw["depth_m"]:g} m, {kw["speed"]:g} m/s'
    )
    return Command('params', params=tuple(values.items()), what=what)


def _parse_jog(obj: dict) -> Command:
    v = [_field(obj, k, 'jog', 0.0) for k in ('u', 'v', 'w')]
    r = _field(obj, 'r_deg', 'jog', 0.0)
    if max(abs(x) for x in v) > JOG_MAX_MPS or abs(r) > JOG_MAX_DEG_S:
        raise CommandError(f'jog beyond {JOG_MAX_MPS:g} m/s or {JOG_MAX_DEG_S:g} deg/s')
    return Command('jog', velocity=(*v, math.radians(r)), what='jog')


def _parse_joy(obj: dict) -> Command:
    axes, buttons = obj.get('axes'), obj.get('buttons')
    if not isinstance(axes, list) or not isinstance(buttons, list):
        raise CommandError('joy: "axes" and "buttons" must be lists')
    if len(axes) > JOY_MAX_CHANNELS or len(buttons) > JOY_MAX_CHANNELS:
        raise CommandError(f'joy: at most {JOY_MAX_CHANNELS} axes and buttons')
    a = [_field(dict(a=x), 'a', 'joy axis') for x in axes]
    b = [_field(dict(b=x), 'b', 'joy button') for x in buttons]
    if obj.get('mapping', 'standard') != 'standard':
        raise CommandError("joy: only a gamepad of the browser's standard mapping is used")
    ja, jb = standard_gamepad_to_joy(a, b)
    return Command('joy', joy=(tuple(ja), tuple(jb)), what='joy')


#: the joy package's game_controller_node layout (SDL; config/joy.yaml) from the browser's
#: "standard" Gamepad mapping (w3.org/TR/gamepad): joy button k = browser button
#: JOY_BUTTON_FROM_STANDARD[k] (A, B, X, Y, back, guide, start, left stick, right stick, left
#: shoulder, right shoulder, d-pad up, down, left, right); joy axes 0-3 = the browser's sticks
#: negated (the browser gives right and down as positive, the joy driver left and up), joy
#: axes 4, 5 = the triggers (browser buttons 6, 7) as -value (0 released, -1 pressed)
JOY_BUTTON_FROM_STANDARD = (0, 1, 2, 3, 8, 16, 9, 10, 11, 4, 5, 12, 13, 14, 15)
#: a browser button at or above this value is pressed
BUTTON_PRESSED = 0.5


def standard_gamepad_to_joy(axes, buttons):
    """A browser Gamepad of the standard mapping (axes: 4 values in [-1, 1]; buttons: values in
    [0, 1]) -> (axes, buttons) of a sensor_msgs/Joy as the stock joy node gives them (6 axes,
    15 buttons 0 / 1); axes clipped to [-1, 1], a missing axis or button is 0."""

    def ax(k):
        return min(max(float(axes[k]), -1.0), 1.0) if k < len(axes) else 0.0

    def btn(k):
        return float(buttons[k]) if k < len(buttons) else 0.0

    jaxes = [
        -ax(0),
        -ax(1),
        -ax(2),
        -ax(3),
        -min(max(btn(6), 0.0), 1.0),
        -min(max(btn(7), 0.0), 1.0),
    ]
    jbuttons = [int(btn(k) >= BUTTON_PRESSED) for k in JOY_BUTTON_FROM_STANDARD]
    return [x + 0.0 for x in jaxes], jbuttons


_PARSERS = {
    'mode': _parse_mode,
    'goto': _parse_goto,
    'path': _parse_path,
    'survey': _parse_survey,
    'jog': _parse_jog,
    'joy': _parse_joy,
}


def parse(obj) -> Command:
    """A command object of the console's WebSocket protocol -> Command; CommandError with the
    reason otherwise. ``{"cmd": "dp", "on": true}``, ``{"cmd": "hold"}``,
    ``{"cmd": "thrusters", "on": false}``, ``{"cmd": "setpoint", "n": .., "e": .., "d": ..,
    "yaw_deg": ..}``, ``{"cmd": "mode", "mode": "assisted", "depth_hold": true,
    "heading_hold": true}``, ``{"cmd": "goto", "n", "e", "d", "yaw_deg", "speed"}``,
    ``{"cmd": "path", "waypoints": [[n, e, d], ...], "speed"}``, ``{"cmd": "survey",
    "origin": [n, e], "length_m", "width_m", "line_heading_deg", "spacing_m", "depth_m",
    "speed"}``, ``{"cmd": "jog", "u", "v", "w", "r_deg"}``, ``{"cmd": "joy", "axes": [...],
    "buttons": [...]}`` (a browser gamepad of the standard mapping)."""
    if not isinstance(obj, dict):
        raise CommandError(f'a command is a JSON object, got {type(obj).__name__}')
    kind = obj.get('cmd')
    if kind not in KINDS:
        raise CommandError(f'unknown command {kind!r} (one of {", ".join(KINDS)})')
    if kind in _PARSERS:
        return _PARSERS[kind](obj)
    if kind in ('dp', 'thrusters'):
        return Command(kind, on=_bool(obj, 'on'))
    if kind == 'hold':
        return hold()
    return setpoint(*(_number(obj, k) for k in ('n', 'e', 'd', 'yaw_deg')))


def topic_message(cmd: Command, t: float):
    """The message of a topic command at time ``t`` (s): dp/goto PoseStamped, dp/path Path,
    dp/cmd_vel TwistStamped, joy Joy."""
    if cmd.kind == 'goto':
        sp = cmd.setpoint
        return cv.setpoint_to_msg(t, [sp[0], sp[1], sp[2], math.radians(sp[3])])
    if cmd.kind == 'path':
        return cv.path_to_msg(t, cmd.waypoints)
    if cmd.kind == 'jog':
        return cv.cmd_vel_to_msg(t, cmd.velocity)
    if cmd.kind == 'joy':
        m = Joy()
        m.header.stamp = cv.time_to_stamp(t)
        m.axes = [float(x) for x in cmd.joy[0]]
        m.buttons = [int(x) for x in cmd.joy[1]]
        return m
    raise ValueError(f'{cmd.kind} is not a topic command')


def plan_accepted(cmd: Command, dp_state: dict) -> bool:
    """dp/state shows the plan of ``cmd`` running: mode goto / path with its goal (the last
    waypoint) as the setpoint (rovctl's check)."""
    goal = cmd.setpoint[:3] if cmd.kind == 'goto' else cmd.waypoints[-1]
    if dp_state.get('mode') != cmd.kind:
        return False
    keys = ('setpoint_n', 'setpoint_e', 'setpoint_d')
    return all(
        isinstance(dp_state.get(k), float) and abs(dp_state[k] - g) < 1e-3
        for k, g in zip(keys, goal)
    )


def _param_value(v) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    if isinstance(v, (list, tuple)):
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY)
        pv.double_array_value = [float(x) for x in v]
        return pv
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))


def request(cmd: Command):
    """The service request of ``cmd``."""
    if cmd.kind == 'params':
        return SetParametersAtomically.Request(
            parameters=[ParameterMsg(name=k, value=_param_value(v)) for k, v in cmd.params]
        )
    if cmd.kind in ('dp', 'thrusters'):
        return SetBool.Request(data=cmd.on)
    if cmd.kind == 'hold':
        return Trigger.Request()
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY)
    value.double_array_value = [float(x) for x in cmd.setpoint]
    return SetParameters.Request(parameters=[ParameterMsg(name='setpoint', value=value)])


def outcome(cmd: Command, response) -> Tuple[bool, str]:
    """The service response of ``cmd`` -> (ok, message); a refused setpoint's message is
    ``setpoint rejected: <the controller's reason>``."""
    if cmd.kind == 'params':
        r = response.result
        if not r.successful:
            return False, f'refused: {r.reason or "no reason given"}'
        return True, 'accepted' if cmd.what else 'set ' + cmd.describe()
    if cmd.kind != 'setpoint':
        return bool(response.success), response.message
    if not response.results:
        return False, 'setpoint rejected: empty answer'
    r = response.results[0]
    if not r.successful:
        return False, f'setpoint rejected: {r.reason or "no reason given"}'
    return True, 'setpoint accepted'
