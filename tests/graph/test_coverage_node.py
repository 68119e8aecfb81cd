"""The coverage node (rov_bringup/coverage_node.py) on a real rclpy graph, simulated time, one
in-process executor: a driver publishes /clock, the estimate and the net-relative estimate; the
node's net/coverage (OccupancyGrid) and net/coverage_fraction equal the pure LiveCoverage fed
the same decoded messages; nothing is covered before the lock; bad parameters are refused with
the reason, at start and at run time."""

import math
import time

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from rov_bringup import coverage_live as cl
from rov_bringup.coverage_node import CoverageNode, make_coverage
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py import net_convert as nc
from rov_msgs_py.site import load_site

SECTOR = dict(azimuth_deg=[-20.0, 20.0], depth_m=[2.0, 8.0])


def _spin_until(ex, cond, timeout=20.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.01)
    return cond()


def _params(**kw):
    vals = dict(use_sim_time=True, **SECTOR)
    vals.update(kw)
    return [Parameter(k, value=v) for k, v in vals.items()]


@pytest.fixture
def graph():
    rclpy.init()
    try:
        node = CoverageNode(namespace=c.DEFAULT_NAMESPACE, parameter_overrides=_params())
        drv = rclpy.create_node('coverage_test_driver', namespace=c.DEFAULT_NAMESPACE)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        ex.add_node(drv)
        yield ex, node, drv
        ex.shutdown()
        node.destroy_node()
        drv.destroy_node()
    finally:
        rclpy.shutdown()


def test_coverage_map_on_the_graph(graph):
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Bool

    ex, node, drv = graph
    p_clock = drv.create_publisher(Clock, c.TOPIC_CLOCK, c.QOS_CLOCK)
    p_odom = drv.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
    p_rel = drv.create_publisher(PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, c.QOS_ODOM)
    p_lock = drv.create_publisher(Bool, c.TOPIC_NET_LOCKED, c.QOS_LATCHED)
    grids, fracs = [], []
    drv.create_subscription(OccupancyGrid, c.TOPIC_NET_COVERAGE, grids.append, c.QOS_LATCHED)
    drv.create_subscription(Float64, c.TOPIC_NET_COVERAGE_FRACTION, fracs.append, c.QOS_LATCHED)
    assert _spin_until(ex, lambda: p_odom.get_subscription_count() == 1)
    assert _spin_until(ex, lambda: node.pub_grid.get_subscription_count() == 1)

    p = {s.name: node.params[s.name] for s in cl.SPECS}
    ref = cl.LiveCoverage(load_site('').cage, p)  # fed what the node decodes
    cov2 = np.diag([1e-4, 1e-4])
    snaps = []

    def step(k, locked):
        t_ns = 1_000_000_000 + k * 20_000_000  # 50 Hz from 1 s
        t = t_ns * 1e-9
        p_clock.publish(Clock(clock=cv.ns_to_stamp(t_ns)))
        e = 0.2 * max(t - 2.0, 0.0)  # moving east along the net, 1.5 m from it
        psi = math.atan2(e, 23.5)
        if locked:
            m = nc.net_relative_to_msg(t_ns, 25.0 - math.hypot(23.5, e), 0.02, cov2)
            p_rel.publish(m)
            tr, d, r, _c = nc.net_relative_from_msg(m)
            ref.on_relative(tr, d, r)
            assert _spin_until(ex, lambda: node.cov.net is not None and node.cov.net[0] == tr)
        om = cv.odometry_to_msg(t, [23.5, e, 5.0, psi], np.zeros(4))
        p_odom.publish(om)
        te, eta, _nu, _P = cv.odometry_from_msg(om)
        ref.on_estimate(te, eta)
        if ref.publish_due(te):  # what the node publishes now
            snaps.append((te, ref.grid.covered.copy(), ref.fraction))
        assert _spin_until(ex, lambda: node.cov.pose is not None and node.cov.pose[0] == te)

    for k in range(100):  # 2 s unlocked: nothing covered, the map published (all 0)
        step(k, False)
    assert _spin_until(ex, lambda: len(grids) >= 2 and len(fracs) >= 2)
    assert fracs[-1].data == 0.0 and node.cov.frames == 0 and node.cov.skipped == 10
    p_lock.publish(Bool(data=True))
    ref.on_locked(True)
    assert _spin_until(ex, lambda: node.cov.locked)
    for k in range(100, 400):  # 6 s locked
        step(k, True)
    n = len(grids)
    assert _spin_until(ex, lambda: len(grids) == 8 and len(fracs) == 8), (len(grids), n)
    assert len(snaps) == 8 and snaps[-1][0] == pytest.approx(8.0)
    for g, f, (ts, covered, frac) in zip(grids, fracs, snaps):  # 1 Hz on the stamps
        assert g.header.frame_id == c.NET_COVERAGE_FRAME
        assert cv.stamp_to_time(g.header.stamp) == pytest.approx(ts, abs=1e-9)
        assert g.info.resolution == pytest.approx(0.25)
        assert g.info.origin.position.x == pytest.approx(25.0 * math.radians(-20.0), abs=1e-6)
        assert g.info.origin.position.y == pytest.approx(2.0)
        assert g.info.origin.orientation.w == 1.0
        d = cl.decode_grid(
            g.info.width,
            g.info.height,
            g.info.resolution,
            g.info.origin.position.x,
            g.info.origin.position.y,
            np.array(g.data, dtype=np.int8),
            25.0,
        )
        assert np.array_equal(d['covered'], covered)
        assert f.data == frac == pytest.approx(covered.mean())
    assert [f.data for f in fracs[:2]] == [0.0, 0.0] and fracs[-1].data > 0.01
    assert node.cov.frames == ref.frames == 30
    # around the camera's depth; azimuth: from 0 (the footprint's half width 1.5 tan 35 deg
    # = 1.05 m, 2.4 deg at 25 m) to 1.2 m east (7 s at 0.2 m/s, + 1.05 m: 5.2 deg)
    covered = snaps[-1][1]
    assert abs(ref.grid.depth[covered].mean() - 5.0) < 0.15
    az = np.degrees(ref.grid.az[covered])
    assert -3.0 < az.min() < -1.5 and 4.0 < az.max() < 6.0


def test_bad_parameters_refused():
    from rov_msgs_py.param_node import ParamConfigError

    rclpy.init()
    try:
        for bad in (
            dict(resolution_m=0.0),
            dict(azimuth_deg=[30.0, 10.0]),
            dict(depth_m=[6.0, 2.0]),
        ):
            with pytest.raises(ParamConfigError):
                CoverageNode(namespace=c.DEFAULT_NAMESPACE, parameter_overrides=_params(**bad))
        node = make_coverage((), c.DEFAULT_NAMESPACE, **SECTOR)
        try:
            assert node.params['resolution_m'] == 0.25  # the packaged coverage.yaml
            res = node.set_parameters([Parameter('camera_rate_hz', value=-1.0)])
            assert not res[0].successful and 'camera_rate_hz' in res[0].reason
            res = node.set_parameters([Parameter('resolution_m', value=0.5)])
            assert not res[0].successful  # read-only: the grid depends on it
            res = node.set_parameters([Parameter('camera_rate_hz', value=2.0)])
            assert res[0].successful and node.params['camera_rate_hz'] == 2.0
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()
