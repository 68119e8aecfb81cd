"""The bridge's forward DVL topics (ROS I/O only, issue 28): a decoded forward A50 report
(rov_bridge.forward_dvl, a core Sample: ranges in ``value``, the velocity or None in ``sigma``,
its covariance in ``cov``) -> one sensor_msgs/Range per beam and, when valid, the twist
relative to the net: the same topics and frames as the simulator's (rov_sim.net_io)."""

from types import SimpleNamespace

import numpy as np
from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import Range

from rov_msgs_py import contract as c
from rov_msgs_py import net_convert as nc


class ForwardDvlPublishers:
    def __init__(self, node, p):
        self.geom = SimpleNamespace(
            min_range_m=p['dvl_forward.min_range_m'],
            max_range_m=p['dvl_forward.max_range_m'],
            field_of_view_deg=p['dvl_forward.field_of_view_deg'],
        )
        self.ranges = [
            node.create_publisher(Range, t, c.QOS_SENSOR) for t in c.DVL_FORWARD_RANGE_TOPICS
        ]
        self.twist = node.create_publisher(
            TwistWithCovarianceStamped, c.TOPIC_DVL_FORWARD_TWIST, c.QOS_SENSOR
        )

    def publish(self, s):
        for i, pub in enumerate(self.ranges):
            pub.publish(nc.range_to_msg(s.stamp_ns, i, float(s.value[i]), self.geom))
        if s.sigma is not None:  # the velocity, valid
            m = nc.forward_twist_to_msg(s.stamp_ns, s.sigma, 0.0)
            cov = np.zeros((6, 6))
            cov[:3, :3] = np.asarray(s.cov, dtype=float).reshape(3, 3)
            cov[3:, 3:] = np.eye(3) * 1.0e6
            m.twist.covariance = cov.reshape(-1).tolist()
            self.twist.publish(m)
