"""The EKF node's net-relative I/O (ROS only, issue 28): the forward DVL's four
sensor_msgs/Range topics in, through rov_ekf.net_relative (BeamCollector, the estimator), out on
net/locked (std_msgs/Bool, latched, on every lock change) and then, while locked, net/relative
(geometry_msgs/PoseWithCovarianceStamped, stamped at the sample; rov_msgs_py.net_convert).
The headless twin does the same per sample in the same order (rov_bringup.headless)."""

from geometry_msgs.msg import PoseWithCovarianceStamped
from sensor_msgs.msg import Range
from std_msgs.msg import Bool

from rov_ekf.net_relative import BeamCollector, NetRelativeEstimator, params_from
from rov_msgs_py import contract as c
from rov_msgs_py import net_convert as nc
from rov_msgs_py.values import ns_to_time


class NetRelativeIO:
    def __init__(self, node, values, publish):
        self.node = node
        self._publish = publish  # the node's guarded publish (pub, msg) -> bool
        self.estimator = NetRelativeEstimator(params_from(values))
        self.collector = BeamCollector()
        self.bad_messages = 0
        self.last = None  # the last NetEstimate
        self.pub_relative = node.create_publisher(
            PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, c.QOS_ODOM
        )
        self.pub_locked = node.create_publisher(Bool, c.TOPIC_NET_LOCKED, c.QOS_LATCHED)
        self.subs = [
            node.create_subscription(Range, t, self._on_range, c.QOS_SENSOR)
            for t in c.TOPIC_DVL_FORWARD_RANGES
        ]

    def _on_range(self, msg):
        try:
            beam, stamp_ns, r = nc.range_from_msg(msg)
        except nc.MessageError as e:
            self.bad_messages += 1
            self.node.get_logger().warning(f'forward DVL: {e}', throttle_duration_sec=2.0)
            return
        for t_ns, ranges in self.collector.add(beam, stamp_ns, r):
            self.on_sample(t_ns, ranges)

    def on_sample(self, t_ns, ranges):
        est = self.estimator.update(ns_to_time(t_ns), ranges)
        self.last = est
        if est.event:
            self._publish(self.pub_locked, nc.net_locked_to_msg(est.locked))
            log = self.node.get_logger()
            text = f'net lock {est.event} at t = {est.t:.2f} s ({est.n_beams} valid beams)'
            if est.event == 'locked':  # rclpy: one severity per call site
                log.info(text)
            else:
                log.warning(text)
        if est.locked:
            self._publish(
                self.pub_relative,
                nc.net_relative_to_msg(t_ns, est.distance_m, est.rel_heading_rad, est.cov),
            )
