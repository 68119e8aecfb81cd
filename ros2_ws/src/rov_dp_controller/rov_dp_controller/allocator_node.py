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
until its ``command_timeout_s`` anyway. The equations are in allocation.AllocationPipeline.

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

from rov_dp_controller.allocation import (
    AllocationPipeline,
    make_allocator,
    make_thrust_curve,
)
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
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

#: a pause of the wrench input is logged from this many held frames on: a single held frame is
#: a wrench that crossed the frame boundary on its way between processes (--multiprocess), a
#: real pause (ekf/reset: the controller waits for odometry) lasts many (``holds`` counts all)
HOLD_LOG_FRAMES = 3


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return allocator_specs(), []


class AllocatorNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_ALLOCATOR, **kwargs)
        self.params = ParamSet(self, allocator_specs(), on_change=self._on_param)
        path = self.params['vehicle_file'] or DEFAULT_VEHICLE_FILE
        self.vehicle = load_vehicle(path)
        curve = make_thrust_curve(self.params['thrust_curve'], self.vehicle, path)
        self.alloc = make_allocator(
            self.params['allocator'],
            self.vehicle.B,
            self.vehicle.f_min,
            self.vehicle.f_max,
            priority=self.params['dof_priority'],
            weights=self.params['dof_weights'],
            curve=curve,
        )
        lag = 0.0
        if self.params['thruster_lag_model']:
            if self.vehicle.six_dof is None:  # a value that cannot be used: no start
                raise ParamConfigError(
                    self.get_fully_qualified_name(),
                    'thruster_lag_model',
                    True,
                    f'the vehicle file {path} has no six_dof section (no thruster lag to model)',
                )
            lag = self.vehicle.six_dof.thruster_time_constant_s
        self.pipe = AllocationPipeline(
            self.alloc,
            self.params['slew_rate'],
            self.params['max_wrench'],
            lag_time_constant_s=lag,
            degraded_priority=self.params['degraded_dof_priority'],
        )
        self.pipe.thrusters_enabled = bool(self.params['thrusters_enabled_at_start'])
        self.dp_enabled = False
        self.last_wrench_rx_ns = None
        self.active = False  # True while wrenches drive the thrusters
        self._bad_logged = False
        self.last_wrench_stamp_ns = None  # header stamp of the last wrench
        self._last_u = None  # the last command published
        self._last_out_ns = None  # and its stamp
        self._prev_tick_ns = None  # node time of the previous watchdog tick
        self.holds = 0  # commands republished while the wrench input paused
        self.stamp_log = StampLog('allocator_command')
        self._holding = 0  # frames held in the current pause
        # the hold exists for the sim's lockstep ack only: on system time (a real vehicle
        # through the bridge) a paused wrench input is never repeated to the thrusters
        self._hold_acks = bool(self.get_parameter('use_sim_time').value)

        self._fqn = self.get_fully_qualified_name()  # names the sender (the sim / bridge check it)
        self.pub_cmd = self.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
        self.pub_ach = self.create_publisher(WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, c.QOS_COMMAND)
        self.create_subscription(
            WrenchStamped, c.TOPIC_WRENCH, self._on_wrench, c.QOS_COMMAND, raw=True
        )
        self.create_subscription(Bool, c.TOPIC_DP_ENABLED, self._on_enabled, c.QOS_LATCHED)
        self.health = 'healthy'
        self.rejected_health = 0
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
            f'allocator ready: {self.vehicle.name} ({path}), '
            f'{self.alloc.n} thrusters, {self.params["allocator"]}, '
            f'thrusters {"enabled" if self.pipe.thrusters_enabled else "DISABLED"}'
        )

    def _on_param(self, name, value):
        if name == 'slew_rate':
            self.pipe.slew.rate = float(value)
        elif name == 'max_wrench':
            self.pipe.max_wrench = np.asarray(value, dtype=float)

    def _on_gate(self, req, res):
        on = bool(req.data)
        if on != self.pipe.thrusters_enabled:
            self.get_logger().warn(
                f'thrusters {"enabled" if on else "DISABLED: zero thrust"} (thrusters/enable)'
            )
        self.pipe.thrusters_enabled = on
        if not on:
            self._publish_zero(self.get_clock().now().nanoseconds)
        self.pub_gate.publish(Bool(data=on))
        res.success = True
        res.message = 'thrusters enabled' if on else 'thrusters disabled: zero thrust'
        return res

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamp_ns: int, u):
        """The command and its achieved wrench, stamped stamp_ns, in their wire form
        (rov_msgs_py.cdr: no message objects per frame)."""
        u = np.asarray(u, dtype=float)
        self._last_u, self._last_out_ns = u, stamp_ns
        tau = self.pipe.achieved(u, cv.ns_to_time(stamp_ns))
        self.pub_cmd.publish(cv.thruster_command_to_cdr(stamp_ns, u, self._fqn))
        self.stamp_log.mark(stamp_ns)  # latency probe (scripts/bench_graph.py)
        self.pub_ach.publish(cv.wrench_to_cdr(stamp_ns, tau))

    def _publish_zero(self, stamp_ns: int):
        u, _ = self.pipe.zero()
        self._publish(stamp_ns, u)

    # ------------------------------------------------------------------ inputs
    def _on_enabled(self, msg):
        was = self.dp_enabled
        self.dp_enabled = bool(msg.data)
        if not self.dp_enabled:
            if was:
                self.get_logger().info('DP disabled: zero thrust, slew reset')
            self.active = False
            self._publish_zero(self.get_clock().now().nanoseconds)

    def _on_health(self, msg):
        try:
            _t, effort, stuck = cv.thruster_health_from_msg(msg)
            desc = self.pipe.set_health(effort, stuck)
        except (cv.MessageError, ValueError) as e:
            self.rejected_health += 1
            self.get_logger().error(f'rejected thruster health ({e}); keeping: {self.health}')
            return
        if desc != self.health:
            log = self.get_logger().info if desc == 'healthy' else self.get_logger().warn
            log(f'thruster health: {desc}; allocating over the thrusters left')
        self.health = desc

    def _on_wrench(self, data):
        # serialized (raw subscription: rov_msgs_py.cdr, the per-frame hot path)
        now_ns = self.get_clock().now().nanoseconds
        try:
            stamp = cv.header_from_cdr(data)[0]
        except cv.MessageError:  # not even a header: no stamp to ack, zero stamped now
            stamp = now_ns
        self.last_wrench_rx_ns = now_ns
        self.last_wrench_stamp_ns = stamp
        if self._holding >= HOLD_LOG_FRAMES:
            self.get_logger().info(f'wrench input back after {self._holding} frames held')
        self._holding = 0
        if not self.dp_enabled:
            self._publish_zero(stamp)  # ack, but no thrust while DP is off
            return
        try:
            t, tau, _ = cv.wrench_from_cdr(data)
        except cv.MessageError as e:
            t, tau, reason = None, None, str(e)
        else:
            u, _, reason = self.pipe.step(t, tau)
        if reason is not None and self.pipe.thrusters_enabled:
            if not self._bad_logged:
                self.get_logger().error(f'bad wrench -> zero thrust: {reason}')
                self._bad_logged = True
            self._publish_zero(stamp)
            return
        if reason is not None:  # gate closed: zero ack, no thrust
            self._publish_zero(stamp)
            return
        self._bad_logged = False
        if not self.active:
            self.get_logger().info('wrench commands active')
            self.active = True
        self._publish(stamp, u)

    def _on_timer(self):
        now = self.get_clock().now()
        prev, self._prev_tick_ns = self._prev_tick_ns, now.nanoseconds
        fresh = (
            self.last_wrench_rx_ns is not None
            and (now.nanoseconds - self.last_wrench_rx_ns) * 1e-9
            <= self.params['watchdog_timeout_s']
        )
        if self.dp_enabled and fresh:
            if self._wrench_late(prev, now.nanoseconds):
                self._hold(now)
            return
        if fresh and self._hold_acks and not self._input_paused(prev):
            return  # DP off on sim time: the controller's zero wrench acks this frame
        if self.active:
            self.get_logger().warn('no wrench for watchdog_timeout_s: zero thrust')
            self.active = False
        self._publish_zero(now.nanoseconds)

    def _wrench_late(self, prev_tick_ns, now_ns) -> bool:
        """No wrench stamped at or after the previous tick: the input paused. (In a normal
        frame the wrench of the previous frame, stamped at the previous tick, is already here,
        so a tick that runs before this frame's wrench does not pre-empt it.)"""
        return (
            self._hold_acks
            and self._input_paused(prev_tick_ns)
            and self._last_u is not None
            and now_ns > self._last_out_ns
        )

    def _input_paused(self, prev_tick_ns) -> bool:
        """No wrench stamped at or after the previous tick."""
        return (
            prev_tick_ns is not None
            and self.last_wrench_stamp_ns is not None
            and self.last_wrench_stamp_ns < prev_tick_ns
        )

    def _hold(self, now):
        """Republish the last command stamped now (the lockstep ack) until a wrench comes or
        the watchdog zeroes the thrust."""
        self._holding += 1
        if self._holding == HOLD_LOG_FRAMES:
            self.get_logger().info(
                f'wrench input paused for {self._holding} frames: holding the last command '
                'until a wrench comes or watchdog_timeout_s'
            )
        self.holds += 1
        self._publish(now.nanoseconds, self._last_u)

    def _node_health(self):
        now = self.get_clock().now().nanoseconds
        age = None if self.last_wrench_rx_ns is None else (now - self.last_wrench_rx_ns) * 1e-9
        u = self._last_u
        return allocator_health(
            self.pipe.thrusters_enabled,
            self.dp_enabled,
            self.active,
            age,
            self.params['watchdog_timeout_s'],
            self.holds,
            self.health,
            0.0 if u is None else float(np.max(np.abs(u))),
        )

    def on_shutdown(self):
        """Last words on the thrust path: zero to every thruster."""
        self._publish_zero(self.get_clock().now().nanoseconds)
        self.stamp_log.flush()
        self.get_logger().info('shutdown: zero thrust commanded')


def main(args=None):
    spin_node(AllocatorNode, args=args)


if __name__ == '__main__':
    main()
