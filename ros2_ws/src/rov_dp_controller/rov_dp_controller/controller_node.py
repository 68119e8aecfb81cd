"""DP controller node (ROS I/O only). Every decision (modes, engage and braking, hold, setpoint
checks, fault heading, adaptation freeze, anti-windup gating, staleness, dp/state) is in the
pure supervisor.DpSupervisor, the equations in reference_model.py and laws/; its module docstring
describes the behaviour. This node turns messages, the clock and parameters into supervisor
calls and the events the supervisor returns into messages and log lines.

Inputs: odometry (``odometry_topic``), dp/setpoint, thrusters/achieved_wrench, thrusters/health,
/diagnostics (the EKF's position alarm), net/relative and net/locked (the net modes); flying:
dp/goto, dp/path, dp/cmd_vel, joy (mapped by rov_msgs_py.joy) and the ``mode`` parameter;
services dp/enable and dp/hold; a 10 Hz odometry watchdog. Outputs: dp/wrench (stamped with the
odometry stamp), dp/enabled, dp/state, dp/estimates, the node's health on /diagnostics.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState, Joy
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from rov_dp_controller import supervisor as sv
from rov_dp_controller.controller_params import CROSS_CHECKS, controller_specs, path_heading_args
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py import net_convert as nc
from rov_msgs_py import wire
from rov_msgs_py.joy import JoyError, JoyMapper, load_joy_mapping
from rov_msgs_py.node_utils import (
    CrossCheck,
    HealthPublisher,
    LeanNode,
    ParamSet,
    spin_node,
)


def param_schema():
    """(specs, start-up cross checks) of the node's parameters, for the launcher's check."""
    return controller_specs(), CROSS_CHECKS


class ControllerNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_CONTROLLER, **kwargs)
        self._internal_set = False  # mirroring the supervisor's setpoint or mode into parameters
        self.params = ParamSet(
            self,
            controller_specs(),
            on_change=self._on_param,
            cross_checks=CROSS_CHECKS
            + [
                # the configured setpoint is checked by the supervisor (rejected: no start)
                CrossCheck(
                    ('setpoint', 'workspace_min', 'workspace_max'),
                    self._check_setpoint,
                    at_start=False,
                ),
                CrossCheck(('mode',), self._check_mode, at_start=False),
            ],
        )
        p = self.params
        # On simulated time the lockstep ack runs through this node while DP is off as well: a
        # zero wrench per odometry, which the allocator acks with zero thrust (allocator_node),
        # so the sim waits for the EKF and this node in every frame, in one process or many
        # (an ack from the allocator's idle timer alone lets the sim outrun a lagging EKF across
        # processes under CPU load). On system time (a real vehicle) nothing is published off.
        self.sup = sv.DpSupervisor(p, ack_when_off=bool(self.get_parameter('use_sim_time').value))

        self.pub_wrench = self.create_publisher(WrenchStamped, c.TOPIC_WRENCH, c.QOS_COMMAND)
        self.pub_enabled = self.create_publisher(Bool, c.TOPIC_DP_ENABLED, c.QOS_LATCHED)
        self.pub_state = self.create_publisher(DiagnosticStatus, c.TOPIC_DP_STATE, c.QOS_LATCHED)
        self.pub_est = self.create_publisher(Float64MultiArray, c.TOPIC_DP_ESTIMATES, c.QOS_LATCHED)
        # the per-frame streams arrive serialized (raw: rov_msgs_py.cdr; no message objects)
        self.create_subscription(Odometry, p['odometry_topic'], self._on_odom, c.QOS_ODOM, raw=True)
        # user-facing input: keep rclpy's incompatible-QoS warning (see LeanNode)
        self.create_subscription(
            PoseStamped,
            c.TOPIC_SETPOINT,
            self._on_setpoint_msg,
            c.QOS_COMMAND,
            event_callbacks=SubscriptionEventCallbacks(),
        )
        # flying (user-facing as dp/setpoint): a goal, a path, the stick streams
        user = dict(event_callbacks=SubscriptionEventCallbacks())
        self.create_subscription(PoseStamped, c.TOPIC_GOTO, self._on_goto, c.QOS_COMMAND, **user)
        self.create_subscription(Path, c.TOPIC_PATH, self._on_path, c.QOS_COMMAND, **user)
        self.create_subscription(
            TwistStamped, c.TOPIC_CMD_VEL, self._on_cmd_vel, c.QOS_PILOT, **user
        )
        self.joy = JoyMapper(load_joy_mapping(p['joy_file']))
        self.create_subscription(Joy, c.TOPIC_JOY, self._on_joy, c.QOS_PILOT, **user)
        self.create_subscription(
            WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, self._on_achieved, c.QOS_COMMAND, raw=True
        )
        # the net-relative estimate (issue 28): net/locked on every change, net/relative while
        # locked -> the supervisor's on_net (the net modes, the keep-out)
        self.net_rx = nc.NetReceiver()
        self.create_subscription(
            PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, self._on_net_relative, c.QOS_ODOM
        )
        self.create_subscription(Bool, c.TOPIC_NET_LOCKED, self._on_net_locked, c.QOS_LATCHED)
        self.create_subscription(
            JointState, c.TOPIC_THRUSTER_HEALTH, self._on_health, c.QOS_LATCHED
        )
        self._ekf_diag_name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        self.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diagnostics, c.QOS_DIAGNOSTICS
        )
        self.create_service(SetBool, c.SRV_DP_ENABLE, self._srv_enable, qos_profile=c.QOS_SERVICE)
        self.create_service(Trigger, c.SRV_DP_HOLD, self._srv_hold, qos_profile=c.QOS_SERVICE)
        self.create_timer(0.1, self._on_tick)  # odometry watchdog (10 Hz)
        HealthPublisher(self, lambda: self.sup.diagnostics(self._now_ns()))  # /diagnostics, 1 Hz
        self._emit(self.sup.start())
        self.get_logger().info(
            f'{p["controller"]} controller ready, odometry from {p["odometry_topic"]}'
        )

    def _now_ns(self) -> int:
        return self.clock_ns()

    def _emit(self, events):
        """Publish and log the supervisor's events, in their order."""
        for ev in events:
            kind = ev[0]
            if kind == sv.LOG:  # one call site per severity (rclpy keys its logger by it)
                if ev[1] == 'info':
                    self.get_logger().info(ev[2])
                elif ev[1] == 'warn':
                    self.get_logger().warn(ev[2])
                else:
                    self.get_logger().error(ev[2])
            elif kind == sv.WRENCH:  # the odometry's exact stamp (the lockstep ack), wire form
                self.pub_wrench.publish(cv.wrench_to_cdr(ev[1], ev[2]))
            elif kind == sv.STATE:  # wire form too
                self.pub_state.publish(wire.dp_state_to_cdr(ev[1], ev[2], ev[3]))
                self.pub_est.publish(wire.estimates_to_cdr(ev[4]))
            elif kind == sv.ENABLED:
                self.pub_enabled.publish(Bool(data=ev[1]))
            elif kind == sv.SETPOINT:  # stored in the parameter, not applied again
                self._mirror({'setpoint': ev[1]})
            elif kind == sv.MODE:
                self._mirror({'mode': ev[1], 'depth_hold': ev[2], 'heading_hold': ev[3]})

    def _mirror(self, values):
        """Store the supervisor's values in their parameters (not applied again)."""
        new = [Parameter(k, value=v) for k, v in values.items() if self.params[k] != v]
        if not new:
            return
        self._internal_set = True
        try:
            self.set_parameters(new)
        finally:
            self._internal_set = False

    # ------------------------------------------------------------------ parameters
    def _check_setpoint(self, values):
        if self._internal_set:
            return None  # a latched setpoint, validated when it was latched
        return self.sup.check_setpoint(values)

    def _check_mode(self, values):
        if self._internal_set:
            return None  # the supervisor's own mode
        return self.sup.check_mode_param(self._now_ns(), values)

    def _on_param(self, name, value):
        if self._internal_set:
            return
        if name == 'mode':
            self._emit(self.sup.apply_mode_param(self._now_ns()))
        else:
            self._emit(self.sup.param_changed(name, value))

    # ------------------------------------------------------------------ inputs
    def _on_setpoint_msg(self, msg):
        try:
            eta_r = cv.setpoint_from_msg(msg)
        except ValueError as e:  # MessageError is a ValueError
            self._emit(self.sup.on_setpoint_error(str(e)))
            return
        self._emit(self.sup.on_setpoint(eta_r))

    def _on_goto(self, msg):
        try:
            goal = cv.setpoint_from_msg(msg)
        except ValueError as e:
            self._emit(self.sup.on_input_error('goto', str(e)))
            return
        self._emit(self.sup.goto(self._now_ns(), goal, speed=self.params['goto_speed'])[2])

    def _on_path(self, msg):
        p = self.params
        try:
            wp = cv.path_from_msg(msg)
        except ValueError as e:
            self._emit(self.sup.on_input_error('path', str(e)))
            return
        heading, value = path_heading_args(p)
        self._emit(self.sup.follow_path(self._now_ns(), wp, p['path_speed'], heading, value)[2])

    def _on_cmd_vel(self, msg):
        try:
            vel = cv.cmd_vel_from_msg(msg)
        except ValueError as e:
            self._emit(self.sup.on_stick_error(self._now_ns(), str(e)))
            return
        self._emit(self.sup.on_cmd_vel(self._now_ns(), vel))

    def _on_joy(self, msg):
        now = self._now_ns()
        try:
            stick, actions = self.joy.update(*cv.joy_from_msg(msg))
        except JoyError as e:
            self._emit(self.sup.on_stick_error(now, str(e)))
            return
        self._emit(self.sup.on_stick(now, stick))
        for act in actions:
            self._emit(self.sup.pilot_action(now, act))

    def _on_achieved(self, data):
        try:
            t, tau = cv.wrench_from_cdr(data)[:2]
        except cv.MessageError:
            return
        self.sup.on_achieved(t, tau)

    def _on_net_relative(self, msg):
        try:
            values = nc.net_relative_from_msg(msg)
        except ValueError as e:  # MessageError: dropped, never used
            self.get_logger().warning(f'net/relative dropped: {e}', throttle_duration_sec=2.0)
            return
        self._emit(self.sup.on_net(self.net_rx.on_relative(*values)))

    def _on_net_locked(self, msg):
        self._emit(self.sup.on_net(self.net_rx.on_locked(msg.data)))

    def _on_diagnostics(self, msg):
        alarm = cv.position_alarm_from_diagnostics(msg, self._ekf_diag_name)
        self._emit(self.sup.on_position_alarm(alarm))

    def _on_health(self, msg):
        try:
            _t, effort, stuck = cv.thruster_health_from_msg(msg)
        except ValueError as e:  # MessageError is a ValueError
            self._emit(self.sup.on_health_error(str(e)))
            return
        self._emit(self.sup.on_health(effort, stuck))

    def _on_odom(self, data):
        try:
            t, eta, nu, P8, stamp_ns = cv.odometry_from_cdr(data)
        except cv.MessageError as e:
            self._emit(self.sup.on_odometry_error(str(e)))
            return
        self._emit(self.sup.on_odometry(self._now_ns(), t, eta, nu, P8, stamp_ns))

    def _on_tick(self):
        self._emit(self.sup.tick(self._now_ns()))

    # ------------------------------------------------------------------ services
    def _srv_enable(self, req, res):
        res.success, res.message, events = self.sup.enable(self._now_ns(), req.data)
        self._emit(events)
        return res

    def _srv_hold(self, req, res):
        res.success, res.message, events = self.sup.hold(self._now_ns())
        self._emit(events)
        return res


def main(args=None):
    spin_node(ControllerNode, args=args)


if __name__ == '__main__':
    main()
