"""The sim node's net topics (ROS I/O only, issue 28): per forward DVL sample of a SimCore frame
one sensor_msgs/Range per beam and, when valid, the twist relative to the net; per frame the
truth ground_truth/net. Created only when SimCore has the net (the ``dvl_forward`` parameter)."""

from geometry_msgs.msg import TwistWithCovarianceStamped
from sensor_msgs.msg import Range
from std_msgs.msg import Float64MultiArray

from rov_msgs_py import contract as c
from rov_msgs_py import net_convert as nc


class NetPublishers:
    def __init__(self, node, core):
        self.geom = core.net.geometry
        self.ranges = [
            node.create_publisher(Range, t, c.QOS_SENSOR) for t in c.TOPIC_DVL_FORWARD_RANGES
        ]
        self.twist = node.create_publisher(
            TwistWithCovarianceStamped, c.TOPIC_DVL_FORWARD_TWIST, c.QOS_SENSOR
        )
        self.truth = node.create_publisher(Float64MultiArray, c.TOPIC_GROUND_TRUTH_NET, c.QOS_TRUTH)

    def publish(self, f):
        """The frame's forward DVL samples (their own stamps), then its truth."""
        for s in f.net:
            for i, pub in enumerate(self.ranges):
                pub.publish(nc.range_to_msg(s.t_ns, i, s.ranges[i], self.geom))
            if s.velocity_valid:
                self.twist.publish(nc.forward_twist_to_msg(s.t_ns, s.velocity, s.velocity_sigma))
        if f.net_truth is not None:
            self.truth.publish(nc.net_truth_to_msg(f.t_ns, f.net_truth))
