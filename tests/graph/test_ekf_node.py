"""Graph test of the EKF node: in-process SingleThreadedExecutor, a driver publishes /clock at
100 Hz plus synthetic sensor messages; odometry/filtered must come on every clock tick once
initialized, stamped with the tick, with a finite covariance; NaN messages must not hurt."""

import math
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu
from std_srvs.srv import Trigger

from rov_ekf.ekf_node import EkfNode, timer_period_s
from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.kinematics import wrap_angle_array

STEP_NS = 10_000_000  # 100 Hz /clock
T0_TICK = 100  # first /clock at 1.0 s
N_TICKS = 400  # 4 s of simulated time


def _spin_until(ex, cond, timeout):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.005)
    return cond()


def test_period_is_exact():
    for rate in (100.0, 50.0, 1000.0, 1.0, 300.0):
        assert int(timer_period_s(rate) * 1e9) == int(round(1e9 / rate))


@pytest.fixture
def graph():
    rclpy.init()
    ekf = EkfNode(
        namespace=c.DEFAULT_NAMESPACE, parameter_overrides=[Parameter('use_sim_time', value=True)]
    )
    drv = rclpy.create_node('ekf_test_driver', namespace=c.DEFAULT_NAMESPACE)
    ex = SingleThreadedExecutor()
    ex.add_node(ekf)
    ex.add_node(drv)
    try:
        yield ex, ekf, drv
    finally:
        ex.shutdown()
        ekf.destroy_node()
        drv.destroy_node()
        rclpy.shutdown()


def test_odometry_on_every_clock_tick(graph):
    ex, ekf, drv = graph
    pub_clock = drv.create_publisher(Clock, c.TOPIC_CLOCK, c.QOS_CLOCK)
    pubs = {
        'dvl': drv.create_publisher(TwistWithCovarianceStamped, c.TOPIC_DVL, c.QOS_SENSOR),
        'usbl': drv.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR),
        'pressure': drv.create_publisher(FluidPressure, c.TOPIC_PRESSURE, c.QOS_SENSOR),
        'compass': drv.create_publisher(Imu, c.TOPIC_COMPASS, c.QOS_SENSOR),
    }
    odoms, diags = [], []
    drv.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, odoms.append, c.QOS_ODOM)
    drv.create_subscription(DiagnosticArray, c.TOPIC_DIAGNOSTICS, diags.append, 10)

    assert _spin_until(
        ex,
        lambda: (
            all(p.get_subscription_count() >= 1 for p in pubs.values())
            and pub_clock.get_subscription_count() >= 1
            and ekf.pub_odom.get_subscription_count() >= 1
        ),
        5.0,
    ), 'discovery'

    rng = np.random.default_rng(0)
    v_ned = np.array([0.05, 0.02])
    nan_ticks = {T0_TICK + 150, T0_TICK + 250}
    first_odom_tick = None
    wall0 = time.monotonic()
    for k in range(T0_TICK, T0_TICK + N_TICKS):
        t = k * STEP_NS * 1e-9
        tr = t - T0_TICK * 0.01
        pos = np.array([3.0 + v_ned[0] * tr, -2.0 + v_ned[1] * tr, 6.0])
        psi = wrap_angle_array(math.radians(178.0) + 0.05 * tr)  # crosses +-180 deg
        cpsi, spsi = math.cos(psi), math.sin(psi)
        body = [cpsi * v_ned[0] + spsi * v_ned[1], -spsi * v_ned[0] + cpsi * v_ned[1], 0.0]
        if k in nan_ticks:  # bad messages: NaN USBL and NaN DVL, broken quaternion
            pubs['usbl'].publish(convert.usbl_to_msg(t, [float('nan'), 0.0, 0.0], 0.15, 0.3))
            pubs['dvl'].publish(convert.dvl_to_msg(t, [0.0, float('nan'), 0.0], 0.01))
            bad = convert.compass_to_msg(t, 0.0, 0.01)
            bad.orientation.w = float('nan')
            pubs['compass'].publish(bad)
        if k % 100 == 0:
            pubs['usbl'].publish(convert.usbl_to_msg(t, pos + rng.normal(0, 0.15, 3), 0.15, 0.3))
        if k % 20 == 0:
            pubs['dvl'].publish(
                convert.dvl_to_msg(t, np.array(body) + rng.normal(0, 0.01, 3), 0.01)
            )
        if k % 10 == 0:
            pubs['pressure'].publish(convert.pressure_to_msg(t, pos[2] + rng.normal(0, 0.02), 0.02))
            pubs['compass'].publish(
                convert.compass_to_msg(t, psi + rng.normal(0, math.radians(0.5)), math.radians(0.5))
            )
        pub_clock.publish(Clock(clock=convert.ns_to_stamp(k * STEP_NS)))
        want = k * STEP_NS
        if first_odom_tick is None:
            # before the first output: give the node a moment, then move on
            _spin_until(ex, lambda: len(odoms) > 0, 0.05)
            if odoms:
                first_odom_tick = k
        else:
            assert _spin_until(
                ex, lambda want=want: convert.stamp_to_ns(odoms[-1].header.stamp) >= want, 1.0
            ), f'no odometry for tick {k}'
    _spin_until(ex, lambda: False, 0.05)  # drain
    wall = time.monotonic() - wall0

    assert first_odom_tick is not None and first_odom_tick <= T0_TICK + 1, first_odom_tick
    stamps = [convert.stamp_to_ns(m.header.stamp) for m in odoms]
    expected = list(range(stamps[0], (T0_TICK + N_TICKS) * STEP_NS, STEP_NS))
    assert stamps == expected, 'one odometry per clock tick, stamped with the tick'
    for m in odoms:
        assert m.header.frame_id == c.WORLD_FRAME and m.child_frame_id == c.BODY_FRAME
        tt, eta, nu, P8 = convert.odometry_from_msg(m)
        assert np.all(np.isfinite(P8)) and np.all(np.isfinite(eta)) and np.all(np.isfinite(nu))
        assert np.all(np.diag(P8) > 0.0)
    # the estimate is sensible at the end
    _, eta, nu, P8 = convert.odometry_from_msg(odoms[-1])
    tr = (T0_TICK + N_TICKS - 1 - T0_TICK) * 0.01
    assert math.hypot(eta[0] - (3.0 + v_ned[0] * tr), eta[1] - (-2.0 + v_ned[1] * tr)) < 0.5
    assert abs(wrap_angle_array(eta[3] - (math.radians(178.0) + 0.05 * tr))) < math.radians(3)
    # bad messages were dropped and counted, not fused
    assert ekf.msg_errors['usbl'] == 2 and ekf.msg_errors['dvl'] == 2
    assert ekf.msg_errors['compass'] == 2
    # diagnostics at 1 Hz of simulated time
    assert len(diags) >= 3
    kv = {v.key: v.value for v in diags[-1].status[0].values}
    for key in (
        'usbl_accepted',
        'usbl_rejected',
        'dvl_age_s',
        'compass_accepted',
        'depth_rejected',
    ):
        assert key in kv
    assert int(kv['usbl_rejected']) == 2 and int(kv['usbl_accepted']) >= 3
    print(f'\n{len(odoms)} odometry messages for {N_TICKS} ticks in {wall:.2f} s wall')

    # a bad parameter is rejected with a reason, the old value stays
    r = ekf.set_parameters([Parameter('publish_rate_hz', value=0.0)])[0]
    assert not r.successful and r.reason
    assert ekf.params['publish_rate_hz'] == 100.0

    # ekf/reset: back to uninitialized, publishing stops
    cli = drv.create_client(Trigger, c.SRV_EKF_RESET)
    assert cli.wait_for_service(timeout_sec=2.0)
    fut = cli.call_async(Trigger.Request())
    assert _spin_until(ex, fut.done, 2.0)
    assert fut.result().success and not ekf.ekf.initialized
    n = len(odoms)
    k = T0_TICK + N_TICKS
    for kk in range(k, k + 5):
        pub_clock.publish(Clock(clock=convert.ns_to_stamp(kk * STEP_NS)))
        _spin_until(ex, lambda: False, 0.02)
    assert len(odoms) == n


def test_warnings_throttled_per_sensor(graph):
    """A burst of bad USBL fixes must not hide the bad DVL message that follows (the throttle
    was per call site, so one sensor's lines suppressed the other's): /rosout has both."""
    from rcl_interfaces.msg import Log

    ex, ekf, drv = graph
    pubs = {
        'dvl': drv.create_publisher(TwistWithCovarianceStamped, c.TOPIC_DVL, c.QOS_SENSOR),
        'usbl': drv.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR),
    }
    logs = []
    drv.create_subscription(Log, '/rosout', logs.append, 100)
    assert _spin_until(
        ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 5.0
    ), 'discovery'
    _spin_until(ex, lambda: False, 0.2)  # /rosout matching
    nan = float('nan')
    for i in range(5):
        pubs['usbl'].publish(convert.usbl_to_msg(1.0 + i, [nan, 0.0, 0.0], 0.15, 0.3))
        _spin_until(ex, lambda i=i: ekf.msg_errors['usbl'] > i, 1.0)
    pubs['dvl'].publish(convert.dvl_to_msg(6.0, [0.0, nan, 0.0], 0.01))
    assert _spin_until(ex, lambda: ekf.msg_errors['dvl'] == 1, 1.0)

    def lines(word):
        return [m.msg for m in logs if m.name.endswith('ekf') and f'dropped {word}' in m.msg]

    assert _spin_until(ex, lambda: lines('dvl') and lines('usbl'), 2.0), [m.msg for m in logs]
    assert len(lines('usbl')) == 1, 'USBL lines are still throttled'
    assert ekf.msg_errors['usbl'] == 5
