"""Thrust allocator node (ROS I/O only; the equations live in allocation.py and slew.py).

dp/wrench -> validate -> pseudo-inverse allocation with direction-keeping saturation ->
normalize to [-1, 1] -> Appendix A slew limiter on the wrench STAMP time -> thrusters/command and
thrusters/achieved_wrench (B times the thrust of the slewed commands), both stamped with the wrench
stamp. A 100 Hz watchdog timer on the node clock publishes zeros stamped now() whenever DP is
disabled, no wrench was ever received, or the last one is older than watchdog_timeout_s; this is
also the lockstep ack while the controller is idle.
"""
import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from rov_dp_controller.allocation import make_allocator
from rov_dp_controller.slew import RateLimiter
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.node_utils import LeanNode, Param, ParamSet, spin_node
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle


def _specs():
    return [
        Param('vehicle_file', '', "vehicle description YAML ('' = rov_msgs_py default)",
              read_only=True),
        Param('allocator', 'pseudo-inverse', 'allocation strategy', choices=('pseudo-inverse',),
              read_only=True),
        Param('slew_rate', 1.5, 'slew limit on the normalized command (1/s), Appendix A',
              lo=0.01, hi=1000.0),
        Param('watchdog_timeout_s', 0.5, 'no wrench for this long -> zero thrust',
              lo=0.01, hi=10.0),
        Param('max_wrench', [2000.0, 2000.0, 2000.0, 1000.0],
              'a wrench with any |component| above this is absurd -> zero', length=4, lo=0.0),
        Param('output_rate', 100.0, 'idle / watchdog timer rate (Hz)', lo=1.0, hi=1000.0,
              read_only=True),
    ]


class AllocatorNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_ALLOCATOR, **kwargs)
        self.params = ParamSet(self, _specs(), on_change=self._on_param)
        path = self.params['vehicle_file'] or DEFAULT_VEHICLE_FILE
        self.vehicle = load_vehicle(path)
        self.alloc = make_allocator(self.params['allocator'], self.vehicle.B,
                                    self.vehicle.f_min, self.vehicle.f_max)
        self.slew = RateLimiter(self.params['slew_rate'], self.alloc.n)
        self.dp_enabled = False
        self.last_wrench_rx_ns = None
        self.active = False             # True while wrenches drive the thrusters
        self._bad_logged = False

        self.pub_cmd = self.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
        self.pub_ach = self.create_publisher(WrenchStamped, c.TOPIC_ACHIEVED_WRENCH,
                                             c.QOS_COMMAND)
        self.create_subscription(WrenchStamped, c.TOPIC_WRENCH, self._on_wrench, c.QOS_COMMAND)
        self.create_subscription(Bool, c.TOPIC_DP_ENABLED, self._on_enabled, c.QOS_LATCHED)
        self.create_timer(1.0 / self.params['output_rate'], self._on_timer)
        self.get_logger().info(f'allocator ready: {self.vehicle.name} ({path}), '
                               f'{self.alloc.n} thrusters')

    def _on_param(self, name, value):
        if name == 'slew_rate':
            self.slew.rate = float(value)

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamp, u):
        u = np.asarray(u, dtype=float)
        cmd = cv.thruster_command_to_msg(0.0, u)
        cmd.header.stamp = stamp
        tau = self.alloc.achieved(self.alloc.denormalize(u))
        ach = cv.wrench_to_msg(0.0, tau)
        ach.header.stamp = stamp
        self.pub_cmd.publish(cmd)
        self.pub_ach.publish(ach)

    def _publish_zero(self, stamp):
        self.slew.reset()
        self._publish(stamp, np.zeros(self.alloc.n))

    # ------------------------------------------------------------------ inputs
    def _on_enabled(self, msg):
        was = self.dp_enabled
        self.dp_enabled = bool(msg.data)
        if not self.dp_enabled:
            if was:
                self.get_logger().info('DP disabled: zero thrust, slew reset')
            self.active = False
            self._publish_zero(self.get_clock().now().to_msg())

    def _on_wrench(self, msg):
        stamp = msg.header.stamp
        self.last_wrench_rx_ns = self.get_clock().now().nanoseconds
        if not self.dp_enabled:
            self._publish_zero(stamp)          # ack, but no thrust while DP is off
            return
        reason = None
        try:
            t, tau = cv.wrench_from_msg(msg)
            mw = np.asarray(self.params['max_wrench'])
            if np.any(np.abs(tau) > mw):
                reason = f'wrench {np.array2string(tau, precision=1)} exceeds max_wrench {mw}'
        except cv.MessageError as e:
            reason = str(e)
        if reason is not None:
            if not self._bad_logged:
                self.get_logger().error(f'bad wrench -> zero thrust: {reason}')
                self._bad_logged = True
            self._publish_zero(stamp)
            return
        self._bad_logged = False
        if not self.active:
            self.get_logger().info('wrench commands active')
            self.active = True
        res = self.alloc.allocate(tau)
        u = self.alloc.normalize(res.f)
        u = self.slew.update(t, u)
        self._publish(stamp, u)

    def _on_timer(self):
        now = self.get_clock().now()
        fresh = (self.last_wrench_rx_ns is not None and
                 (now.nanoseconds - self.last_wrench_rx_ns) * 1e-9
                 <= self.params['watchdog_timeout_s'])
        if self.dp_enabled and fresh:
            return
        if self.active:
            self.get_logger().warn('no wrench for watchdog_timeout_s: zero thrust')
            self.active = False
        self._publish_zero(now.to_msg())

    def on_shutdown(self):
        """Last words on the thrust path: zero to every thruster."""
        self._publish_zero(self.get_clock().now().to_msg())
        self.get_logger().info('shutdown: zero thrust commanded')


def main(args=None):
    spin_node(AllocatorNode, args=args)


if __name__ == '__main__':
    main()
