"""The operator node's flying actions (mission.FLIGHT_KINDS) through the standard interfaces
(ROS I/O only; the schedule is operator_core.OperatorCore's, the headless twin makes the same
supervisor calls in headless.Twin._run_flight)."""

import math

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from rov_bringup import mission
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv


class ServiceCall:
    """A service call in flight, as OperatorCore's schedule sees it: (ok, the response)."""

    def __init__(self, future):
        self.future = future

    def done(self) -> bool:
        return self.future.done()

    def outcome(self):
        res = self.future.result()
        ok = getattr(res, 'success', True)
        if hasattr(res, 'results'):
            ok = all(r.successful for r in res.results)
        return ok, res


class _FlightCall(ServiceCall):
    """A flying action's call: (ok, the reasons of a refusal or the message)."""

    def outcome(self):
        res = self.future.result()
        if hasattr(res, 'results'):
            bad = [r.reason for r in res.results if not r.successful]
            return not bad, '; '.join(bad) or 'ok'
        return bool(res.success), res.message


class FlightIO:
    """The flying actions of mission.FLIGHT_KINDS through the standard interfaces: the
    controller's parameters (SetParameters), dp/hold, dp/goto, dp/path, dp/cmd_vel; the
    controller's warnings from /rosout and dp/wrench for the per-frame log."""

    def __init__(self, node):
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from nav_msgs.msg import Path
        from rcl_interfaces.msg import Log
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        self.node = node
        qs = c.QOS_SERVICE
        self.param_cli = node.create_client(
            SetParameters, f'{c.NODE_CONTROLLER}/set_parameters', qos_profile=qs
        )
        self.hold_cli = node.create_client(Trigger, c.SRV_DP_HOLD, qos_profile=qs)
        self.goto_pub = node.create_publisher(PoseStamped, c.TOPIC_GOTO, c.QOS_COMMAND)
        self.path_pub = node.create_publisher(Path, c.TOPIC_PATH, c.QOS_COMMAND)
        self.vel_pub = node.create_publisher(TwistStamped, c.TOPIC_CMD_VEL, c.QOS_PILOT)
        rosout = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(Log, '/rosout', self._on_rosout, rosout)
        node.create_subscription(
            WrenchStamped, c.TOPIC_WRENCH, self._on_wrench, c.QOS_COMMAND, raw=True
        )

    def ready(self, kind: str) -> bool:
        if kind in ('mode', 'param'):
            return self.param_cli.service_is_ready()
        return kind != 'hold' or self.hold_cli.service_is_ready()

    def cmd_vel(self, t, vel):
        self.vel_pub.publish(cv.cmd_vel_to_msg(t, vel))

    def start(self, t, ev):
        if ev.kind in ('mode', 'param'):
            pairs = mission.flight_params(ev)
            req = SetParameters.Request(
                parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in pairs]
            )
            return _FlightCall(self.param_cli.call_async(req))
        if ev.kind == 'hold':
            return _FlightCall(self.hold_cli.call_async(Trigger.Request()))
        if ev.kind == 'goto':
            n, e, d, yaw = ev.value
            self.goto_pub.publish(cv.setpoint_to_msg(t, [n, e, d, math.radians(yaw)]))
        else:  # path
            self.path_pub.publish(cv.path_to_msg(t, ev.value))
        return None

    def _on_rosout(self, m):
        if m.name.endswith(c.NODE_CONTROLLER) and m.level >= 30:  # WARN, ERROR, FATAL
            self.node.core.on_controller_log('warn' if m.level == 30 else 'error', m.msg)

    def _on_wrench(self, data):
        try:
            t, tau = cv.wrench_from_cdr(data)[:2]
        except cv.MessageError:
            return
        self.node.core.on_wrench(t, tau)
