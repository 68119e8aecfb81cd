"""The whole graph, closed loop, in one process on simulated time (lockstep, as fast as possible).

sim -> ekf -> dp_controller -> thrust_allocator -> sim, plus the operator node that engages DP at
t = 5 s. Driven with the operator CLI's functions (the same standard service/parameter calls a
full ROS 2 install makes).
"""

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from rov_bringup import rovctl
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv


class Probe:
    """Test-side node: records truth, thruster commands and /rosout."""

    def __init__(self, s):
        self.node = Node('probe', parameter_overrides=[])
        self.truth = []
        self.cmds = []
        self.logs = []
        self.node.create_subscription(
            Odometry,
            c.TOPIC_GROUND_TRUTH,
            lambda m: self.truth.append(cv.odometry_from_msg(m)),
            c.QOS_ODOM,
        )
        self.node.create_subscription(
            JointState,
            c.TOPIC_THRUSTER_CMD,
            lambda m: self.cmds.append(cv.thruster_command_from_msg(m)),
            c.QOS_COMMAND,
        )
        self.node.create_subscription(
            Log,
            '/rosout',
            lambda m: self.logs.append(m.msg),
            QoSProfile(
                depth=1000,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            ),
        )
        s.executor.add_node(self.node)


@pytest.fixture
def graph(station_keeping):
    return station_keeping(Probe)


def test_setpoint_through_cli_moves_and_dp_off_zeroes_thrust(graph):
    """The operator CLI's setpoint reaches the controller and the vehicle sets off to it; DP off
    through the CLI then commands 0. That the new setpoint is reached (0.2 m, 2 deg by 110 s)
    runs on the headless twin (tests/unit/test_closed_loop_twin.py): the closed loop lives in
    the cores and the twin equals the graph (tests/graph/test_twin_equals_graph.py)."""
    s, probe = graph
    assert s.spin_until_sim_time(10.0, wall_timeout_s=60)
    assert s.operator.dp_state.get('mode') == 'dp', s.operator.dp_state
    d0 = math.dist(probe.truth[-1][1][:3], [2.0, -1.0, 6.0])
    ok, msg = rovctl.set_setpoint(probe.node, s.executor, 2.0, -1.0, 6.0, 45.0)
    assert ok, msg
    assert s.spin_until_sim_time(22.0, wall_timeout_s=120)
    st = rovctl.read_state(probe.node, s.executor)
    sp = [st[k] for k in ('setpoint_n', 'setpoint_e', 'setpoint_d', 'setpoint_yaw_deg')]
    assert sp == pytest.approx([2.0, -1.0, 6.0, 45.0], abs=1e-6), st
    t, eta, nu, _ = probe.truth[-1]
    dist = math.dist(eta[:3], [2.0, -1.0, 6.0])
    assert dist < 0.8 * d0, f'{dist:.3f} m from the new setpoint 12 s on, {d0:.3f} m before'
    assert math.degrees(eta[3]) > 20.0, f'heading {math.degrees(eta[3]):.2f} deg'
    assert np.max(np.abs(probe.cmds[-1][1])) > 0.01  # really holding against the current
    ok, msg = rovctl.dp_enable(probe.node, s.executor, False)
    assert ok, msg
    t_off = s.sim_time()
    assert s.spin_until_sim_time(t_off + 2.0, wall_timeout_s=60)
    after = [(tc, u) for tc, u in probe.cmds if tc >= t_off + 1.0]
    assert after, 'no thruster commands after dp off'
    assert all(np.all(u == 0.0) for _, u in after)
    assert s.operator.dp_state.get('mode') == 'off'


def test_status_and_hold_through_cli(graph):
    s, probe = graph
    assert s.spin_until_sim_time(8.0, wall_timeout_s=60)
    st = rovctl.read_state(probe.node, s.executor)
    assert st is not None and st['mode'] == 'dp'
    ok, msg = rovctl.dp_hold(probe.node, s.executor)
    assert ok, msg
    t, eta, _, _ = probe.truth[-1]
    assert s.spin_until_sim_time(12.0, wall_timeout_s=60)
    st = rovctl.read_state(probe.node, s.executor)
    # hold latched the estimate: within EKF accuracy of where the vehicle was
    assert math.hypot(st['setpoint_n'] - eta[0], st['setpoint_e'] - eta[1]) < 0.5


def test_bad_setpoints_rejected_no_crash_no_thrust_jump(graph):
    s, probe = graph
    assert s.spin_until_sim_time(10.0, wall_timeout_s=60)
    sp_before = (s.operator.dp_state['setpoint_n'], s.operator.dp_state['setpoint_e'])
    pub = probe.node.create_publisher(
        type(cv.setpoint_to_msg(0, [0, 0, 0, 0])), c.TOPIC_SETPOINT, c.QOS_COMMAND
    )
    for bad in ([float('nan'), 0, 5, 0], [1e9, 0, 5, 0], [0, 0, -30, 0], [float('inf'), 1, 1, 0]):
        pub.publish(cv.setpoint_to_msg(s.sim_time(), bad))
        s.spin_until_sim_time(s.sim_time() + 0.2)
    m = cv.setpoint_to_msg(s.sim_time(), [1, 1, 5, 0])
    m.pose.orientation.w = 0.0  # zero quaternion
    pub.publish(m)
    m = cv.setpoint_to_msg(s.sim_time(), [1, 1, 5, 0])
    m.pose.orientation.w = 1e30  # not normalisable to a unit quaternion near 1
    pub.publish(m)
    for vals in (
        [0.0, 0.0, -5.0, 0.0],
        [float('nan'), 0.0, 5.0, 0.0],
        [1.0, 2.0, 3.0],
        [1e6, 0.0, 5.0, 0.0],
        [0.0, 0.0, 5.0, 1e30],  # used to be accepted (wrapped to some heading)
    ):
        ok, reason = (
            rovctl.set_setpoint(probe.node, s.executor, *vals)
            if len(vals) == 4
            else (False, 'length')
        )
        assert not ok, vals
        assert len(vals) != 4 or reason.startswith('setpoint rejected: '), reason
    n_before = len(probe.cmds)
    assert s.spin_until_sim_time(s.sim_time() + 3.0, wall_timeout_s=60)
    st = s.operator.dp_state
    assert st['mode'] == 'dp'
    assert (st['setpoint_n'], st['setpoint_e']) == pytest.approx(sp_before)
    # the thrust path stayed smooth: no step larger than the slew limit allows
    u = np.array([x[1] for x in probe.cmds[n_before - 1 :]])
    tt = np.array([x[0] for x in probe.cmds[n_before - 1 :]])
    du = np.abs(np.diff(u, axis=0)).max(axis=1)
    dt = np.maximum(np.diff(tt), 1e-3)
    assert np.all(du <= 1.5 * dt + 1e-6)
    text = '\n'.join(probe.logs).lower()
    assert 'non-finite' in text or 'nan' in text
    assert 'workspace' in text or 'outside' in text or 'above' in text or 'below' in text


def test_nan_sensor_messages_rejected_vehicle_keeps_station(graph):
    s, probe = graph
    assert s.spin_until_sim_time(30.0, wall_timeout_s=90)
    from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
    from sensor_msgs.msg import FluidPressure, Imu

    nan = float('nan')
    pubs = {
        'dvl': probe.node.create_publisher(TwistWithCovarianceStamped, c.TOPIC_DVL, c.QOS_SENSOR),
        'usbl': probe.node.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR),
        'pressure': probe.node.create_publisher(FluidPressure, c.TOPIC_PRESSURE, c.QOS_SENSOR),
        'compass': probe.node.create_publisher(Imu, c.TOPIC_COMPASS, c.QOS_SENSOR),
    }
    n_before = len(probe.cmds)
    t0 = s.sim_time()
    for _ in range(10):
        t = s.sim_time()
        pubs['dvl'].publish(cv.dvl_to_msg(t, [nan, 0.0, 0.0], 0.01))
        pubs['usbl'].publish(cv.usbl_to_msg(t, [nan, nan, 5.0], 0.15, 0.3))
        m = cv.pressure_to_msg(t, 5.0, 0.02)
        m.fluid_pressure = nan
        pubs['pressure'].publish(m)
        m = cv.compass_to_msg(t, 0.0, 0.01)
        m.orientation.w = nan
        pubs['compass'].publish(m)
        s.spin_until_sim_time(t + 0.3)
    assert s.spin_until_sim_time(t0 + 5.0, wall_timeout_s=60)
    st = s.operator.dp_state
    assert st['mode'] == 'dp'
    assert st['error_ne'] < 0.3
    u = np.array([x[1] for x in probe.cmds[n_before - 1 :]])
    tt = np.array([x[0] for x in probe.cmds[n_before - 1 :]])
    assert np.all(np.isfinite(u))
    du = np.abs(np.diff(u, axis=0)).max(axis=1)
    assert np.all(du <= 1.5 * np.maximum(np.diff(tt), 1e-3) + 1e-6)
    text = '\n'.join(probe.logs).lower()
    assert 'non-finite' in text


def test_ekf_reset_does_not_stall_the_lockstep_and_the_trace_has_the_wrench(graph):
    """After ekf/reset the controller gets no odometry until the filter re-initializes, while
    the allocator's watchdog still counts the last wrench as fresh: the allocator must keep
    acknowledging the frames (it used to publish nothing, so every frame waited the sim's
    lockstep_timeout_s of wall time: 0.5 sim-s took about 6 s of wall)."""
    import time

    from std_srvs.srv import Trigger

    s, probe = graph
    assert s.spin_until_sim_time(12.0, wall_timeout_s=60)
    # the --trace wrench columns carry the controller's wrench in DP
    tau = [row[17:21] for row in s.operator.trace if row[0] >= 6.0]
    assert tau and all(np.all(np.isfinite(r)) for r in tau), tau[:3]
    assert max(abs(r[0]) for r in tau) > 1.0  # holding against the 50 N current
    sim = s.nodes[c.NODE_SIM]
    alloc = s.nodes[c.NODE_ALLOCATOR]
    assert alloc.holds == 0, 'no hold in a normal run'
    timeouts0 = sim.timeouts
    cli = probe.node.create_client(Trigger, c.SRV_EKF_RESET)
    assert cli.wait_for_service(timeout_sec=5.0)
    fut = cli.call_async(Trigger.Request())
    assert s.spin_until(lambda: fut.done(), wall_timeout_s=10)
    assert fut.result().success
    t0, w0 = s.sim_time(), time.monotonic()
    assert s.spin_until_sim_time(t0 + 1.0, wall_timeout_s=30)
    wall = time.monotonic() - w0
    print(f'\n1 sim-s after ekf/reset: {wall:.2f} s wall, {sim.timeouts - timeouts0} timeouts')
    assert alloc.holds > 0, 'the allocator held its command while the wrench input paused'
    assert sim.timeouts - timeouts0 <= 2, f'{sim.timeouts - timeouts0} lockstep timeouts'
    assert wall < 3.0, f'1 sim-s after ekf/reset took {wall:.1f} s of wall'
    # the filter re-initializes and DP goes on
    assert s.spin_until_sim_time(t0 + 5.0, wall_timeout_s=60)
    assert s.operator.dp_state.get('mode') == 'dp', s.operator.dp_state
