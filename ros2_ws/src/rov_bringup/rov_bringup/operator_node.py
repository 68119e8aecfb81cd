"""Operator node: executes a scenario through the standard interfaces, prints live status, reports.

ROS I/O only; the schedule, the status lines, the trace and the report live in
`operator_core.py`, the scenario definitions and the metrics in `mission.py`. It does what an
operator at the Aqueous-style GUI does: `dp/enable` (std_srvs/SetBool) at the engage time,
setpoints on `dp/setpoint` (geometry_msgs/PoseStamped), current changes through the sim's
`set_parameters` service (what `ros2 param set` calls). Time is sim time: actions fire on the
ground-truth stamps.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from rov_bringup import mission
from rov_bringup.operator_core import (  # noqa: F401 - re-exported (rovctl, launch_bridge)
    SPECS,
    STATUS_LINES_KEPT,
    SYSTEM_TIME_S,
    TRACE_COLUMNS,
    TRACE_ROWS_KEPT,
    NodeLossPolicy,
    OperatorCore,
    status_line,
)
from rov_bringup.operator_flight import FlightIO, ServiceCall
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py import net_convert
from rov_msgs_py.node_utils import LeanNode, ParamSet


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, []


class OperatorNode(LeanNode):
    def __init__(
        self,
        scenario: mission.Scenario,
        duration_s: float = 0.0,
        print_status: bool = True,
        **kwargs,
    ):
        # a tool node: no parameter services (each service costs the in-process executor time)
        kwargs.setdefault('start_parameter_services', False)
        # it works on message stamps, so it needs no /clock subscription of its own
        kwargs.setdefault('parameter_overrides', [Parameter('use_sim_time', value=False)])
        super().__init__(c.NODE_OPERATOR, **kwargs)
        self.params = ParamSet(self, SPECS)
        self.scenario = scenario
        self.core = OperatorCore(
            scenario,
            duration_s=duration_s,
            status_period_s=self.params['status_period_s'],
            print_status=print_status,
            log=self.log_at,
        )
        self._wall_start = self.core.wall_start
        self.node_loss = None  # NodeLossResponse, made by enable_node_loss_response()

        # the per-frame streams arrive serialized (raw: rov_msgs_py.cdr; no message objects)
        self.create_subscription(
            Odometry, c.TOPIC_GROUND_TRUTH, self._on_truth, c.QOS_TRUTH, raw=True
        )
        self.create_subscription(DiagnosticStatus, c.TOPIC_DP_STATE, self._on_state, c.QOS_LATCHED)
        # the EKF's per-sensor counts for the report (ekf_sensors)
        self._ekf_status_name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        self.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diagnostics, c.QOS_DIAGNOSTICS
        )
        self.create_subscription(
            Float64MultiArray, c.TOPIC_DP_ESTIMATES, self._on_estimates, c.QOS_LATCHED
        )
        self.create_subscription(
            JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND, raw=True
        )
        self.sp_pub = self.create_publisher(PoseStamped, c.TOPIC_SETPOINT, c.QOS_COMMAND)
        # the net (issue 28; no messages without it): the report's net section
        nr = self.core
        self.create_subscription(
            Float64MultiArray,
            c.TOPIC_GROUND_TRUTH_NET,
            lambda m: nr.on_net_truth(m.data),
            c.QOS_TRUTH,
        )
        self.create_subscription(
            Bool, c.TOPIC_NET_LOCKED, lambda m: nr.on_net_locked(m.data), c.QOS_LATCHED
        )
        self.create_subscription(
            PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, self._on_net_relative, c.QOS_ODOM
        )
        self.enable_cli = self.create_client(SetBool, c.SRV_DP_ENABLE, qos_profile=c.QOS_SERVICE)
        self.sim_param_cli = self.create_client(
            SetParameters, f'{c.NODE_SIM}/set_parameters', qos_profile=c.QOS_SERVICE
        )
        if any(e.kind in mission.FLIGHT_KINDS for e in scenario.events):
            self.flight_io = FlightIO(self)

    # the run's state, as the launcher, the live views and the tests read it (OperatorCore)
    done = property(lambda self: self.core.done)
    sim_time = property(lambda self: self.core.sim_time)
    trace = property(lambda self: self.core.trace)
    lines = property(lambda self: self.core.lines)
    metrics = property(lambda self: self.core.metrics)
    recorder = property(lambda self: self.core.recorder)
    psi_hat = property(lambda self: self.core.psi_hat)
    ekf_diag = property(lambda self: self.core.ekf_diag)

    @property
    def dp_state(self) -> dict:
        return self.core.dp_state

    @dp_state.setter
    def dp_state(self, st: dict):
        self.core.dp_state = st

    # ---------------------------------------------------------------- start-up
    def connected(self) -> bool:
        """True once the services the scenario needs are discovered (dp/enable, sim params)."""
        return self.enable_cli.service_is_ready() and self.sim_param_cli.service_is_ready()

    def enable_node_loss_response(self, policy: str):
        """The --multiprocess launcher's part: act through the ROS interfaces when a node process
        dies (NodeLossResponse) and measure the zero-thrust time on thrusters/applied."""
        self.node_loss = NodeLossResponse(self, policy)
        self.create_subscription(
            JointState,
            c.TOPIC_THRUSTERS_APPLIED,
            self.node_loss.on_applied,
            c.QOS_COMMAND,
            raw=True,
        )
        return self.node_loss

    def set_sim_parameter(self, name, value):
        """Future of a SetParameters call on the sim (e.g. paused=False releases the run)."""
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.sim_param_cli.call_async(req)

    # ---------------------------------------------------------------- callbacks
    def _on_diagnostics(self, msg):
        for st in msg.status:
            if st.name == self._ekf_status_name:
                self.core.on_ekf_diagnostics({kv.key: kv.value for kv in st.values})

    def _on_state(self, msg):
        self.core.on_state(cv.dp_state_from_msg(msg))

    def _on_est(self, msg):
        cov = msg.pose.covariance
        self.core.on_filtered_covariance(cov[0], cov[7])

    def _on_estimates(self, msg):
        try:
            self.core.on_estimates([v for v in cv.estimates_from_msg(msg).values()])
        except cv.MessageError as e:
            self.get_logger().warn(f'estimates: {e}')

    def _on_net_relative(self, msg):
        try:
            t, d, r, _ = net_convert.net_relative_from_msg(msg)
        except cv.MessageError:
            return
        self.core.on_net_relative(t, d, r)

    def _on_cmd(self, data):
        try:
            t, u, _, _ = cv.thruster_command_from_cdr(data)
        except cv.MessageError:
            return
        self.core.on_command(t, u)

    def _on_truth(self, data):
        try:
            t, eta, nu, _, _ = cv.odometry_from_cdr(data)
        except cv.MessageError as e:
            self.get_logger().warn(f'ground truth: {e}')
            return
        self.core.on_truth(t, eta, nu, self)
        if self.node_loss is not None:
            self.node_loss.tick(t)
        self.core.after_truth(t, eta)

    # ---------------------------------------------------------------- scenario actions
    def ready(self, kind: str) -> bool:
        """The service a scenario event of this kind needs is there (OperatorCore)."""
        if kind in ('enable', 'disable'):
            return self.enable_cli.service_is_ready()
        if kind == 'current':
            return self.sim_param_cli.service_is_ready()
        if kind in mission.FLIGHT_KINDS:
            return self.flight_io.ready(kind)
        return True

    def cmd_vel(self, t: float, vel):
        self.flight_io.cmd_vel(t, vel)

    def start(self, t: float, ev: mission.Event):
        """Carry out a due scenario event: a call in flight, or None (done: a setpoint)."""
        if ev.kind in mission.FLIGHT_KINDS:
            return self.flight_io.start(t, ev)
        if ev.kind in ('enable', 'disable'):
            req = SetBool.Request(data=ev.kind == 'enable')
            return ServiceCall(self.enable_cli.call_async(req))
        if ev.kind == 'setpoint':
            n, e, d, yaw = ev.value
            self.sp_pub.publish(cv.setpoint_to_msg(t, [n, e, d, math.radians(yaw)]))
            return None
        value = [float(x) for x in ev.value]
        req = SetParameters.Request(
            parameters=[Parameter('current_force_ned', value=value).to_parameter_msg()]
        )
        return ServiceCall(self.sim_param_cli.call_async(req))

    # ---------------------------------------------------------------- trace and report
    TRACE_COLUMNS = TRACE_COLUMNS

    def open_trace(self, path: str):
        """Write the trace CSV to `path` while the run goes (before the first ground truth; the
        memory keeps only the newest TRACE_ROWS_KEPT rows); write_trace(path) closes it."""
        # the estimate's N and E standard deviations (est_sig_* columns)
        self.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_est, c.QOS_ODOM)
        self.core.open_trace(path)

    def write_trace(self, path: str):
        self.core.write_trace(path)

    def report(self, controller: str, extra: dict = None) -> dict:
        return self.core.report(controller, extra)


class NodeLossResponse:
    """The launcher's answer to a dead node process (operator_core.NodeLossPolicy decides)
    through the ROS interfaces: ``thrusters/enable``, ``dp/enable`` and ``dp/hold``, and the
    zero-thrust check on ``thrusters/applied``."""

    def __init__(self, node, policy: str = 'off'):
        self.node = node
        self.policy = NodeLossPolicy(
            policy, log=node.get_logger().warn, wall_start=node._wall_start
        )
        thr = node.create_client(SetBool, c.SRV_THRUSTERS_ENABLE, qos_profile=c.QOS_SERVICE)
        hold = node.create_client(Trigger, c.SRV_DP_HOLD, qos_profile=c.QOS_SERVICE)
        self.thr_cli, self.hold_cli = thr, hold
        self.calls = {
            'thrusters off': (thr, lambda: SetBool.Request(data=False)),
            'dp off': (node.enable_cli, lambda: SetBool.Request(data=False)),
            'thrusters on': (thr, lambda: SetBool.Request(data=True)),
            'dp hold': (hold, Trigger.Request),
        }
        self._future = None

    # the policy's state, as the launcher and the tests read it
    events = property(lambda self: self.policy.events)
    kills = property(lambda self: self.policy.kills)
    lost = property(lambda self: self.policy.lost)

    def node_died(self, name: str):
        if name == c.NODE_CONTROLLER:  # its last latched dp/state no longer holds
            self.node.dp_state = dict(self.node.dp_state, mode='lost')
        self.policy.node_died(name)

    def node_back(self, name: str):
        self.policy.node_back(name)

    def mark_kill(self, name: str):
        self.policy.mark_kill(name)

    def on_applied(self, data):
        try:
            t, u, _, _ = cv.thruster_command_from_cdr(data)
        except cv.MessageError:
            return
        self.policy.on_applied(t, u)

    def tick(self, t: float):
        p = self.policy
        p.sim_t = t
        now = time.monotonic()
        if p.pending is not None:
            client = self.calls[p.pending[0]][0]
            if self._future.done():
                res = self._future.result()
                ok = res is not None and res.success
                if p.answered(ok, res.message if ok else '', now):
                    return
            elif p.call_timed_out(now):
                client.remove_pending_request(self._future)
                p.abandoned(now)
            else:
                return
        label = p.next_call(
            now,
            ready=lambda lb: self.calls[lb][0].service_is_ready(),
            zero_seen=lambda: self.node.count_publishers(c.TOPIC_THRUSTERS_APPLIED) == 0,
        )
        if label is not None:
            client, request = self.calls[label]
            self._future = client.call_async(request())

    def summary(self) -> dict:
        return self.policy.summary()
