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
=============  ===================================  =========================================
"""

from dataclasses import dataclass
from typing import Tuple

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import SetBool, Trigger

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

KINDS = ('dp', 'hold', 'thrusters', 'setpoint')

#: kind -> (service type, service name relative to the namespace)
SERVICES = {
    'dp': (SetBool, c.SRV_DP_ENABLE),
    'hold': (Trigger, c.SRV_DP_HOLD),
    'thrusters': (SetBool, c.SRV_THRUSTERS_ENABLE),
    'setpoint': (SetParameters, f'{c.NODE_CONTROLLER}/set_parameters'),
}


class CommandError(ValueError):
    """A command refused before any request (its text is the reason shown to the operator)."""


@dataclass(frozen=True)
class Command:
    kind: str
    on: bool = False  # dp, thrusters
    setpoint: Tuple[float, float, float, float] = ()  # N, E, D (m), yaw (deg)

    @property
    def service(self) -> str:
        return SERVICES[self.kind][1]

    @property
    def srv_type(self):
        return SERVICES[self.kind][0]

    def describe(self) -> str:
        if self.kind in ('dp', 'thrusters'):
            return f'{self.kind} {"on" if self.on else "off"}'
        if self.kind == 'setpoint':
            return 'setpoint ' + ' '.join(f'{x:g}' for x in self.setpoint)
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


def parse(obj) -> Command:
    """A command object of the console's WebSocket protocol -> Command; CommandError with the
    reason otherwise. ``{"cmd": "dp", "on": true}``, ``{"cmd": "hold"}``,
    ``{"cmd": "thrusters", "on": false}``, ``{"cmd": "setpoint", "n": .., "e": .., "d": ..,
    "yaw_deg": ..}``."""
    if not isinstance(obj, dict):
        raise CommandError(f'a command is a JSON object, got {type(obj).__name__}')
    kind = obj.get('cmd')
    if kind not in KINDS:
        raise CommandError(f'unknown command {kind!r} (one of {", ".join(KINDS)})')
    if kind in ('dp', 'thrusters'):
        return Command(kind, on=_bool(obj, 'on'))
    if kind == 'hold':
        return hold()
    return setpoint(*(_number(obj, k) for k in ('n', 'e', 'd', 'yaw_deg')))


def request(cmd: Command):
    """The service request of ``cmd``."""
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
    if cmd.kind != 'setpoint':
        return bool(response.success), response.message
    if not response.results:
        return False, 'setpoint rejected: empty answer'
    r = response.results[0]
    if not r.successful:
        return False, f'setpoint rejected: {r.reason or "no reason given"}'
    return True, 'setpoint accepted'
