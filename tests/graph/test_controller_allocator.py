"""Graph test: dp_controller + thrust_allocator in one SingleThreadedExecutor on simulated time.

A test node plays simulator + EKF: it publishes /clock and odometry/filtered each 10 ms frame and
waits for the lockstep ack (a thrusters/command stamped >= t_k), as in docs/architecture.md.
"""

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from rov_dp_controller.allocator_node import AllocatorNode
from rov_dp_controller.controller_node import ControllerNode
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

NS = c.DEFAULT_NAMESPACE
DT_NS = 10_000_000


class Harness:
    def __init__(self):
        sim = [Parameter('use_sim_time', value=True)]
        self.ctrl = ControllerNode(namespace=NS, parameter_overrides=sim)
        self.alloc = AllocatorNode(namespace=NS, parameter_overrides=sim)
        self.node = Node('graph_test', namespace=NS, parameter_overrides=sim)
        n = self.node
        self.pub_clock = n.create_publisher(Clock, c.TOPIC_CLOCK, c.QOS_CLOCK)
        self.pub_odom = n.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
        self.pub_sp = n.create_publisher(
            type(cv.setpoint_to_msg(0.0, [0, 0, 0, 0])), c.TOPIC_SETPOINT, c.QOS_COMMAND
        )
        self.wrenches, self.cmds, self.enabled, self.states = [], [], [], []
        n.create_subscription(WrenchStamped, c.TOPIC_WRENCH, self.wrenches.append, c.QOS_COMMAND)
        n.create_subscription(JointState, c.TOPIC_THRUSTER_CMD, self.cmds.append, c.QOS_COMMAND)
        n.create_subscription(Bool, c.TOPIC_DP_ENABLED, self.enabled.append, c.QOS_LATCHED)
        n.create_subscription(DiagnosticStatus, c.TOPIC_DP_STATE, self.states.append, c.QOS_LATCHED)
        self.cli_enable = n.create_client(SetBool, c.SRV_DP_ENABLE)
        self.cli_hold = n.create_client(Trigger, c.SRV_DP_HOLD)
        self.ex = SingleThreadedExecutor()
        for x in (self.ctrl, self.alloc, self.node):
            self.ex.add_node(x)
        self.k = 0
        self.eta = np.array([1.0, 2.0, 5.0, 0.3])
        self.nu = np.zeros(4)
        # wait for discovery (in-process, fast)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and (
            self.pub_odom.get_subscription_count() < 1
            or self.pub_clock.get_subscription_count() < 3
            or not self.cli_enable.service_is_ready()
            or not self.enabled
        ):
            self.ex.spin_once(timeout_sec=0.01)

    def spin(self, seconds=0.05):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def frame(self, odom=True, eta=None, wait=0.5):
        """One 10 ms frame: /clock t_k, odometry t_k; wait for an ack stamped >= t_k."""
        self.k += 1
        ns = self.k * DT_NS
        self.pub_clock.publish(Clock(clock=cv.ns_to_stamp(ns)))
        if odom:
            e = self.eta if eta is None else eta
            self.pub_odom.publish(cv.odometry_to_msg(ns * 1e-9, e, self.nu))
        deadline = time.monotonic() + wait
        while time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.002)
            if self.cmds and cv.stamp_to_ns(self.cmds[-1].header.stamp) >= ns:
                return True
        return False

    def frames(self, n, **kw):
        return [self.frame(**kw) for _ in range(n)]

    def call(self, client, req):
        fut = client.call_async(req)
        deadline = time.monotonic() + 5.0
        while not fut.done() and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.01)
        assert fut.done(), 'service call timed out'
        return fut.result()

    def enable(self, on=True):
        return self.call(self.cli_enable, SetBool.Request(data=on))

    def close(self):
        for x in (self.ctrl, self.alloc, self.node):
            self.ex.remove_node(x)
            x.destroy_node()
        self.ex.shutdown()


pytestmark = pytest.mark.usefixtures('rclpy_default')


@pytest.fixture
def h():
    harness = Harness()
    yield harness
    harness.close()


def _u(cmd):
    return np.array(cmd.effort)


def test_enable_latches_and_ack_chain(h):
    # enable without any odometry fails
    res = h.enable(True)
    assert not res.success and 'odometry' in res.message
    # idle on sim time: the controller answers every odometry with a zero wrench stamped
    # with it and the allocator acks each with zeros (the lockstep ack runs through the chain)
    acks = h.frames(30)
    assert sum(acks) >= 28
    assert len(h.wrenches) >= 28
    assert all(not np.any(cv.wrench_from_msg(w)[1]) for w in h.wrenches)
    stamps_w = {cv.stamp_to_ns(w.header.stamp) for w in h.wrenches}
    assert h.k * DT_NS in stamps_w and stamps_w <= {k * DT_NS for k in range(1, h.k + 1)}
    stamps_u = [cv.stamp_to_ns(m.header.stamp) for m in h.cmds]
    assert stamps_w <= set(stamps_u)
    # and the idle timer stays silent while they come: one command per frame (the timer's
    # zeros, stamped now, would be a second one), but for the first frames (before a wrench)
    assert sum(1 for s in stamps_u if s not in stamps_w) <= 2
    assert len(stamps_u) - len(set(stamps_u)) <= 2
    assert all(np.all(_u(m) == 0.0) for m in h.cmds)
    assert h.enabled and h.enabled[-1].data is False
    # enable latches the current estimate
    res = h.enable(True)
    assert res.success, res.message
    sp = h.ctrl.params['setpoint']
    np.testing.assert_allclose(sp, [1.0, 2.0, 5.0, math.degrees(0.3)], atol=1e-9)
    h.spin(0.05)
    assert h.enabled[-1].data is True
    # move the vehicle away from the setpoint: the wrench pushes back, stamped with the odometry
    eta = h.eta + np.array([1.0, 0.0, 0.0, 0.0])
    h.wrenches.clear()
    acks = h.frames(40, eta=eta)
    assert all(acks)
    assert len(h.wrenches) >= 39
    stamps_w = {cv.stamp_to_ns(w.header.stamp) for w in h.wrenches}
    assert h.k * DT_NS in stamps_w
    assert cv.stamp_to_ns(h.cmds[-1].header.stamp) == h.k * DT_NS
    # vehicle is 1 m north of the target with heading 0.3 rad -> body force has negative X
    # toward the target: tau = R^T [-F, 0] -> X < 0
    t, tau = cv.wrench_from_msg(h.wrenches[-1])
    assert tau[0] < -1.0
    u = _u(h.cmds[-1])
    assert np.any(np.abs(u) > 0.0) and np.all(np.abs(u) <= 1.0)
    # slew: commands change at most 1.5/s * 10 ms per frame
    us = np.array([_u(m) for m in h.cmds[-30:]])
    assert np.all(np.abs(np.diff(us, axis=0)) <= 0.015 + 1e-9)
    # dp/state reports dp mode with the controller name
    st = cv.dp_state_from_msg(h.states[-1])
    assert st['mode'] == 'dp' and st['controller'] == 'adaptive-backstepping'
    assert st['error_n'] == pytest.approx(1.0, abs=1e-6)


def test_setpoint_validation(h):
    h.frames(5)
    assert h.enable(True).success
    old = h.ctrl.sup.eta_r.copy()
    # topic: NaN, outside workspace, bad quaternion
    bad = cv.setpoint_to_msg(0.0, [1.0, 2.0, 5.0, 0.0])
    bad.pose.position.x = float('nan')
    h.pub_sp.publish(bad)
    h.pub_sp.publish(cv.setpoint_to_msg(0.0, [1.0, 2.0, 500.0, 0.0]))
    q = cv.setpoint_to_msg(0.0, [1.0, 2.0, 5.0, 0.0])
    q.pose.orientation.w = 3.0
    h.pub_sp.publish(q)
    h.frames(5)
    np.testing.assert_array_equal(h.ctrl.sup.eta_r, old)
    # parameter: NaN, absurd, wrong length -> rejected with a reason
    for v in ([float('nan'), 0.0, 5.0, 0.0], [0.0, 0.0, 500.0, 0.0], [1.0, 2.0]):
        r = h.ctrl.set_parameters([Parameter('setpoint', value=v)])[0]
        assert not r.successful and r.reason
    np.testing.assert_array_equal(h.ctrl.sup.eta_r, old)
    assert list(h.ctrl.get_parameter('setpoint').value) == pytest.approx(cv.setpoint_to_param(old))
    # valid parameter -> new target
    r = h.ctrl.set_parameters([Parameter('setpoint', value=[3.0, 4.0, 6.0, 90.0])])[0]
    assert r.successful
    np.testing.assert_allclose(h.ctrl.sup.eta_r, [3.0, 4.0, 6.0, math.pi / 2])
    # valid topic setpoint -> new target, mirrored into the parameter
    h.pub_sp.publish(cv.setpoint_to_msg(0.0, [-2.0, 1.0, 8.0, math.radians(-45)]))
    h.frames(5)
    np.testing.assert_allclose(h.ctrl.sup.eta_r, [-2.0, 1.0, 8.0, math.radians(-45)], atol=1e-9)
    np.testing.assert_allclose(
        list(h.ctrl.get_parameter('setpoint').value), [-2.0, 1.0, 8.0, -45.0], atol=1e-9
    )
    # hold: setpoint := current estimate
    res = h.call(h.cli_hold, Trigger.Request())
    assert res.success
    np.testing.assert_allclose(h.ctrl.sup.eta_r, h.eta, atol=1e-9)


def test_disable_gives_zero_commands(h):
    h.frames(5)
    assert h.enable(True).success
    h.frames(30, eta=h.eta + np.array([0.0, 1.0, 1.0, 0.0]))
    assert np.any(np.abs(_u(h.cmds[-1])) > 0)
    assert h.enable(False).success
    h.spin(0.05)
    assert h.enabled[-1].data is False
    h.wrenches.clear()
    n0 = len(h.cmds)
    acks = h.frames(20)
    assert sum(acks) >= 18
    assert all(not np.any(cv.wrench_from_msg(w)[1]) for w in h.wrenches)  # zero wrenches (acks)
    assert all(np.all(_u(m) == 0.0) for m in h.cmds[n0:])


def test_watchdog_and_stale(h):
    h.frames(5)
    assert h.enable(True).success
    h.frames(30, eta=h.eta + np.array([0.0, 1.0, 1.0, 0.0]))
    assert np.any(np.abs(_u(h.cmds[-1])) > 0)
    t_last = h.k * DT_NS
    # odometry stops, /clock keeps running
    h.wrenches.clear()
    n0 = len(h.cmds)
    u_last = _u(h.cmds[-1])
    # the first frame without odometry gets no ack (the wrench of the frame before is its
    # latest); every later one is acked (the lockstep does not stall): the last command is held,
    # stamped with each tick, until the watchdog, then zeros. Those acks may take long on a
    # loaded machine, so they get a second each (a frame returns as soon as its ack is there)
    acked = h.frames(1, odom=False, wait=0.05) + h.frames(69, odom=False, wait=1.0)
    assert not h.wrenches
    assert not any(a is False for a in acked[1:]), acked
    later = [m for m in h.cmds[n0:]]
    nonzero = [cv.stamp_to_ns(m.header.stamp) for m in later if np.any(_u(m) != 0.0)]
    zero = [cv.stamp_to_ns(m.header.stamp) for m in later if np.all(_u(m) == 0.0)]
    wd_ns = int(round(h.alloc.params['watchdog_timeout_s'] * 1e9))
    assert nonzero and max(nonzero) <= t_last + wd_ns
    assert all(np.array_equal(_u(m), u_last) for m in later if np.any(_u(m) != 0.0))
    assert h.alloc.holds == len(nonzero)
    assert zero and min(zero) >= t_last + wd_ns - DT_NS
    assert max(zero) == h.k * DT_NS
    assert h.ctrl.sup.mode == 'stale'
    assert cv.dp_state_from_msg(h.states[-1])['mode'] == 'stale'
    # odometry returns: DP resumes without a jump in the reference
    ref_before = h.ctrl.sup.ref_model.eta_d
    h.frames(10, eta=h.eta + np.array([0.0, 1.0, 1.0, 0.0]))
    assert h.ctrl.sup.mode == 'dp'
    assert len(h.wrenches) >= 9
    np.testing.assert_allclose(h.ctrl.sup.ref_model.eta_d, ref_before, atol=1e-3)


def test_bad_odometry_and_absurd_wrench(h):
    h.frames(5)
    assert h.enable(True).success
    h.frames(20, eta=h.eta + np.array([0.5, 0.5, 0.5, 0.0]))
    # non-finite odometry: the controller publishes nothing for that frame
    h.wrenches.clear()
    h.frame(eta=np.array([float('nan'), 0.0, 5.0, 0.0]), wait=0.05)
    assert not any(cv.stamp_to_ns(w.header.stamp) == h.k * DT_NS for w in h.wrenches)
    # an absurd wrench (e.g. from a faulty controller) -> zero thrust with that stamp
    pub = h.node.create_publisher(WrenchStamped, c.TOPIC_WRENCH, c.QOS_COMMAND)
    h.spin(0.05)
    h.k += 1
    ns = h.k * DT_NS
    h.pub_clock.publish(Clock(clock=cv.ns_to_stamp(ns)))
    w = cv.wrench_to_msg(ns * 1e-9, [1e6, 0.0, 0.0, 0.0])
    pub.publish(w)
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        h.ex.spin_once(timeout_sec=0.005)
        got = [m for m in h.cmds if cv.stamp_to_ns(m.header.stamp) == ns]
        if got:
            break
    assert got and np.all(_u(got[-1]) == 0.0)


def test_idle_without_odometry_the_timer_acks_and_on_system_time_no_wrench(h):
    """Without odometry the allocator's timer acks every frame alone; a controller on system
    time (a real vehicle) publishes no wrench while DP is off."""
    assert all(h.frames(10, odom=False)) and not h.wrenches
    ctrl = ControllerNode(namespace=NS + '_wall')
    node = Node('wall_test', namespace=NS + '_wall')
    got = []
    node.create_subscription(WrenchStamped, c.TOPIC_WRENCH, got.append, c.QOS_COMMAND)
    pub = node.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
    ex = SingleThreadedExecutor()
    for x in (ctrl, node):
        ex.add_node(x)
    try:
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and pub.get_subscription_count() < 1:
            ex.spin_once(timeout_sec=0.01)
        assert pub.get_subscription_count() >= 1
        for _ in range(20):
            pub.publish(cv.odometry_to_msg(time.time(), h.eta, h.nu))
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.002)
        assert ctrl.sup.odom is not None and not got
    finally:
        for x in (ctrl, node):
            ex.remove_node(x)
            x.destroy_node()
        ex.shutdown()
