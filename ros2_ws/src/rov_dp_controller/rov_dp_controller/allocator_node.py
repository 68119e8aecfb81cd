"""Thrust allocator node (ROS I/O only; the equations live in allocation.py and slew.py).

dp/wrench -> validate (NaN / inf / beyond max_wrench -> zero, reason logged) -> allocation strategy
(`allocator`: 'bounded-lsq' exact prioritized bounded least squares, or 'pseudo-inverse' with
direction-keeping saturation) -> normalize to [-1, 1] (forward / reverse limit or thrust curve) ->
Appendix A slew limiter on the wrench STAMP time -> thrusters/command and thrusters/achieved_wrench
(B times the thrust of the slewed commands), both stamped with the wrench stamp: every wrench gives
exactly one command with its stamp (the lockstep ack). A watchdog timer (`output_rate`) on the node
clock publishes zeros stamped now() whenever DP is disabled, no wrench was ever received, or the
last one is older than watchdog_timeout_s; this is also the lockstep ack while the controller is
idle. On sim time the controller answers every odometry with a zero wrench while DP is off, which
is acked here with zeros: then the timer stays silent while those wrenches come (one per tick), so
the lockstep waits for the EKF and the controller in every frame. While the watchdog still counts
the last wrench as fresh but no wrench came for the previous clock tick (the controller waits for
odometry after an ``ekf/reset``), the same timer republishes the last command stamped now() (on sim
time only): every frame gets its ack and the lockstep does not stall (it used to wait
``lockstep_timeout_s`` of wall time per frame until the watchdog fired); the sim held that command
until its ``command_timeout_s`` anyway. The equations are in allocation.AllocationPipeline, the
decisions in allocator_core.AllocatorCore.

Thruster gate: service `thrusters/enable` (std_srvs/SetBool); while disabled every command is zero
(wrenches are still acked, with zeros) and the slew state is reset; the state is published latched
on `thrusters/enabled` (std_msgs/Bool). `thrusters_enabled_at_start` (true in the sim suite) sets
the state at start. A bridge to real thrusters must honour `thrusters/enabled` too (and zero its
outputs when it is false or unknown).

Thruster health: ``thrusters/health`` (sensor_msgs/JointState, latched; effort = the available
fraction of thruster_1..6, position = known stuck commands, see the contract) re-poses the
allocation over the thrusters that are left (allocation.AllocationPipeline.set_health): a dead
thruster gets command 0 and no column, a weak one is commanded up to 1/effort of the thrust within
its limits, a stuck one's force is subtracted from the demand; the achieved wrench is what the
degraded thrusters deliver. A malformed health message is rejected with a logged reason and the
previous health stays.
"""

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from rov_dp_controller.allocator_core import HOLD_LOG_FRAMES, AllocatorCore  # noqa: F401
from rov_dp_controller.allocator_params import allocator_specs
from rov_dp_controller.health import allocator_health
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.node_utils import (
    HealthPublisher,
    LeanNode,
    ParamConfigError,
    ParamSet,
    StampLog,
    spin_node,
)


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return allocator_specs(), []


class AllocatorNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_ALLOCATOR, **kwargs)
        self.params = ParamSet(self, allocator_specs(), on_change=self._on_param)
        values = {s.name: self.params[s.name] for s in self.params.specs}
        # the hold exists for the sim's lockstep ack only: on system time (a real vehicle
        # through the bridge) a paused wrench input is never repeated to the thrusters
        hold_acks = bool(self.get_parameter('use_sim_time').value)
        try:
            self.core = AllocatorCore(values, hold_acks=hold_acks, log=self.log_at)
        except ValueError as e:  # a value that cannot be used: no start
            raise ParamConfigError(
                self.get_fully_qualified_name(), 'thruster_lag_model', True, str(e)
            ) from None
        self.vehicle, self.alloc, self.pipe = self.core.vehicle, self.core.alloc, self.core.pipe
        self.stamp_log = StampLog('allocator_command')
        self._fqn = self.get_fully_qualified_name()  # names the sender (the sim / bridge check it)
        self.pub_cmd = self.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
        self.pub_ach = self.create_publisher(WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, c.QOS_COMMAND)
        self.create_subscription(
            WrenchStamped, c.TOPIC_WRENCH, self._on_wrench, c.QOS_COMMAND, raw=True
        )
        self.create_subscription(Bool, c.TOPIC_DP_ENABLED, self._on_enabled, c.QOS_LATCHED)
        self.create_subscription(
            JointState, c.TOPIC_THRUSTER_HEALTH, self._on_health, c.QOS_LATCHED
        )
        self.pub_gate = self.create_publisher(Bool, c.TOPIC_THRUSTERS_ENABLED, c.QOS_LATCHED)
        self.create_service(
            SetBool, c.SRV_THRUSTERS_ENABLE, self._on_gate, qos_profile=c.QOS_SERVICE
        )
        self.create_timer(1.0 / self.params['output_rate'], self._on_timer)
        HealthPublisher(self, self._node_health)  # /diagnostics, 1 Hz
        self.pub_gate.publish(Bool(data=self.pipe.thrusters_enabled))
        self.get_logger().info(
            f'allocator ready: {self.vehicle.name} ({self.core.vehicle_path}), '
            f'{self.alloc.n} thrusters, {self.params["allocator"]}, '
            f'thrusters {"enabled" if self.pipe.thrusters_enabled else "DISABLED"}'
        )

    # the core's state, as the tests and the health read it
    dp_enabled = property(lambda self: self.core.dp_enabled)
    active = property(lambda self: self.core.active)
    holds = property(lambda self: self.core.holds)
    health = property(lambda self: self.core.health)
    rejected_health = property(lambda self: self.core.rejected_health)

    def _now_ns(self) -> int:
        return self.clock_ns()

    def _on_param(self, name, value):
        self.core.set_param(name, value)

    def _on_gate(self, req, res):
        on = bool(req.data)
        self._publish(self.core.set_thrusters_enabled(on, self._now_ns()))
        self.pub_gate.publish(Bool(data=on))
        res.success = True
        res.message = 'thrusters enabled' if on else 'thrusters disabled: zero thrust'
        return res

    def _publish(self, out):
        """A core Output as thrusters/command and thrusters/achieved_wrench, in their wire
        form (rov_msgs_py.cdr: no message objects per frame)."""
        if out is None:
            return
        self.pub_cmd.publish(cv.thruster_command_to_cdr(out.stamp_ns, out.u, self._fqn))
        self.stamp_log.mark(out.stamp_ns)  # latency probe (scripts/bench_graph.py)
        self.pub_ach.publish(cv.wrench_to_cdr(out.stamp_ns, out.tau))

    # ------------------------------------------------------------------ inputs
    def _on_enabled(self, msg):
        self._publish(self.core.on_dp_enabled(bool(msg.data), self._now_ns()))

    def _on_health(self, msg):
        try:
            _t, effort, stuck = cv.thruster_health_from_msg(msg)
        except cv.MessageError as e:
            self.core.on_health_error(e)
            return
        self.core.on_health(effort, stuck)

    def _on_wrench(self, data):
        # serialized (raw subscription: rov_msgs_py.cdr, the per-frame hot path), decoded once
        now_ns = self._now_ns()
        try:
            t, tau, stamp = cv.wrench_from_cdr(data)
        except cv.MessageError as e:
            try:
                stamp = cv.header_from_cdr(data)[0]
            except cv.MessageError:  # not even a header: no stamp to ack, zero stamped now
                stamp = now_ns
            out = self.core.on_wrench(now_ns, stamp, error=e)
        else:
            out = self.core.on_wrench(now_ns, stamp, t, tau)
        self._publish(out)

    def _on_timer(self):
        self._publish(self.core.on_timer(self._now_ns()))

    def _node_health(self):
        core = self.core
        u = core.last_u
        return allocator_health(
            core.thrusters_enabled,
            core.dp_enabled,
            core.active,
            core.wrench_age_s(self._now_ns()),
            self.params['watchdog_timeout_s'],
            core.holds,
            core.health,
            0.0 if u is None else float(np.max(np.abs(u))),
        )

    def on_shutdown(self):
        """Last words on the thrust path: zero to every thruster."""
        self._publish(self.core.zero(self._now_ns()))
        self.stamp_log.flush()
        self.get_logger().info('shutdown: zero thrust commanded')


def main(args=None):
    spin_node(AllocatorNode, args=args)


if __name__ == '__main__':
    main()
