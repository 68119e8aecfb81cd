"""The coverage node: the camera coverage of the net, live (issue 28).

ROS I/O only; the logic is ``coverage_live.LiveCoverage`` over the coverage core
(``rov_bringup.net.coverage``). Subscribes to ``odometry/filtered`` (a camera frame every
1 / ``camera_rate_hz`` sim s of the estimate's stamps), ``net/relative`` and ``net/locked``
(the camera is placed by the net-relative estimate, only while locked); publishes the azimuth x
depth map as a nav_msgs/OccupancyGrid on ``net/coverage`` (frame ``net_cylinder``: x = arc
length R * azimuth, y = depth, 100 = seen, 0 = not yet; coverage_live's docstring) and the seen
fraction (std_msgs/Float64) on ``net/coverage_fraction``, both latched, every 1 /
``publish_rate_hz`` sim s (and once at the end). Parameters: coverage_live.SPECS (ranges,
read-only where the grid depends on them), packaged values in ``config/coverage.yaml``.

The launcher starts it when the sim's forward DVL is on (its ``dvl_forward`` parameter or the
vehicle file's ``dvl_forward.enabled``); the recorder then records both topics.

    ros2 run rov_bringup coverage_node --ros-args -r __ns:=/rov --params-file coverage.yaml
"""

import array

from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from std_msgs.msg import Bool, Float64

from rov_bringup.coverage_live import CHECKS, SPECS, LiveCoverage, param_schema  # noqa: F401
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py import net_convert as nc
from rov_msgs_py.node_utils import LeanNode, ParamSet
from rov_msgs_py.site import load_site


class CoverageNode(LeanNode):
    def __init__(self, **kwargs):
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(c.NODE_COVERAGE, **kwargs)
        self.params = ParamSet(self, SPECS, cross_checks=CHECKS)
        p = {s.name: self.params[s.name] for s in SPECS}
        self.site = load_site(p['site_file'])  # ValueError with the reason: refused
        self.cov = LiveCoverage(self.site.cage, p)
        self.params_live = p
        self.bad_messages = 0
        self.published = 0
        self._t = None
        self.pub_grid = self.create_publisher(OccupancyGrid, c.TOPIC_NET_COVERAGE, c.QOS_LATCHED)
        self.pub_frac = self.create_publisher(Float64, c.TOPIC_NET_COVERAGE_FRACTION, c.QOS_LATCHED)
        self.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_odom, c.QOS_ODOM)
        self.create_subscription(
            PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, self._on_relative, c.QOS_ODOM
        )
        self.create_subscription(Bool, c.TOPIC_NET_LOCKED, self._on_locked, c.QOS_LATCHED)
        g = self.cov
        self.get_logger().info(
            f'net coverage: {g.width} x {g.height} cells of {g.resolution_m:g} m '
            f'(azimuth {p["azimuth_deg"][0]:g}.. deg, depth {g.depth0_m:g}.. m) on '
            f'{c.TOPIC_NET_COVERAGE}'
        )

    def _live_params(self):  # the parameters that may change at run time
        for k in ('camera_rate_hz', 'publish_rate_hz', 'use_net_estimate', 'max_net_age_s'):
            self.cov.p[k] = self.params[k]

    def _on_odom(self, m):
        try:
            t, eta, _nu, _P = cv.odometry_from_msg(m)
        except cv.MessageError:
            self.bad_messages += 1
            return
        self._live_params()
        self._t = t
        self.cov.on_estimate(t, eta)
        if self.cov.publish_due(t):
            self.publish(m.header.stamp)

    def _on_relative(self, m):
        try:
            t, d, r, _cov = nc.net_relative_from_msg(m)
        except (nc.MessageError, ValueError):
            self.bad_messages += 1
            return
        self.cov.on_relative(t, d, r)

    def _on_locked(self, m):
        self.cov.on_locked(m.data)

    def publish(self, stamp=None):
        """net/coverage and net/coverage_fraction now (stamp: the estimate's, else the clock)."""
        f = self.cov.grid_fields()
        msg = OccupancyGrid()
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        msg.header.frame_id = c.NET_COVERAGE_FRAME
        msg.info.map_load_time = msg.header.stamp
        msg.info.resolution = float(f['resolution'])
        msg.info.width, msg.info.height = f['width'], f['height']
        msg.info.origin.position.x = float(f['origin_x'])
        msg.info.origin.position.y = float(f['origin_y'])
        msg.info.origin.orientation.w = 1.0
        msg.data = array.array('b', f['data'])
        self.pub_grid.publish(msg)
        self.pub_frac.publish(Float64(data=float(self.cov.fraction)))
        self.published += 1

    def destroy_node(self):
        if self._t is not None and self.context.ok():
            try:
                self.publish()  # the final map
            except Exception:  # noqa: BLE001 - shutting down: nothing to tell
                pass
        return super().destroy_node()


def make_coverage(files=(), namespace: str = c.DEFAULT_NAMESPACE, **params):
    """A coverage node on the packaged config/coverage.yaml, then ``files`` (the run's parameter
    files, where a ``/**/coverage`` entry overrides it), then ``params``."""
    from rclpy.parameter import Parameter

    from rov_msgs_py import params as pm
    from rov_msgs_py.paths import find_config

    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    fqn = f'{ns}/{c.NODE_COVERAGE}'
    names = {s.name: s for s in SPECS}
    vals = {}
    for path in [find_config('rov_bringup', 'coverage.yaml')] + list(files):
        for pattern, ps in pm.read_params_file(path):
            if pm.matches(pattern, fqn):
                vals.update({k: pm.coerce(names[k], v) for k, v in ps.items() if k in names})
                if 'use_sim_time' in ps:
                    vals['use_sim_time'] = bool(ps['use_sim_time'])
    vals.update(params)
    return CoverageNode(parameter_overrides=[Parameter(k, value=v) for k, v in vals.items()])


def main(args=None):
    from rov_msgs_py.node_utils import spin_node

    spin_node(CoverageNode, args=args)


if __name__ == '__main__':
    main()
