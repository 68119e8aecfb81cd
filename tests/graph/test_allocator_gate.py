"""Graph test of the thrust allocator alone (issue 7): the thrusters/enable gate, its latched
state, the lockstep ack (one command per wrench, same stamp) and the bounded-lsq strategy."""

import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from rov_dp_controller.allocator_node import AllocatorNode
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

NS = c.DEFAULT_NAMESPACE
DT_NS = 10_000_000


@pytest.fixture(scope='module', autouse=True)
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


class H:
    def __init__(self, overrides=()):
        sim = [Parameter('use_sim_time', value=True)]
        self.alloc = AllocatorNode(namespace=NS, parameter_overrides=sim + list(overrides))
        self.node = Node('gate_test', namespace=NS, parameter_overrides=sim)
        n = self.node
        self.pub_clock = n.create_publisher(Clock, c.TOPIC_CLOCK, c.QOS_CLOCK)
        self.pub_w = n.create_publisher(WrenchStamped, c.TOPIC_WRENCH, c.QOS_COMMAND)
        self.pub_dp = n.create_publisher(Bool, c.TOPIC_DP_ENABLED, c.QOS_LATCHED)
        self.cmds, self.gate, self.ach = [], [], []
        n.create_subscription(JointState, c.TOPIC_THRUSTER_CMD, self.cmds.append, c.QOS_COMMAND)
        n.create_subscription(
            WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, self.ach.append, c.QOS_COMMAND
        )
        n.create_subscription(Bool, c.TOPIC_THRUSTERS_ENABLED, self.gate.append, c.QOS_LATCHED)
        self.cli = n.create_client(SetBool, c.SRV_THRUSTERS_ENABLE)
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.alloc)
        self.ex.add_node(self.node)
        self.k = 0
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and (
            self.pub_w.get_subscription_count() < 1
            or not self.cli.service_is_ready()
            or not self.gate
        ):
            self.ex.spin_once(timeout_sec=0.01)
        self.pub_dp.publish(Bool(data=True))
        self.spin(0.1)

    def spin(self, s):
        end = time.monotonic() + s
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.005)

    def wrench(self, tau):
        """One frame: /clock t_k and a wrench stamped t_k; returns the commands stamped t_k."""
        self.k += 1
        ns = self.k * DT_NS
        self.pub_clock.publish(Clock(clock=cv.ns_to_stamp(ns)))
        self.pub_w.publish(cv.wrench_to_msg(ns * 1e-9, tau))
        deadline = time.monotonic() + 1.0
        got = []
        while time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.002)
            got = [m for m in self.cmds if cv.stamp_to_ns(m.header.stamp) == ns]
            if got:
                break
        self.spin(0.005)
        return [m for m in self.cmds if cv.stamp_to_ns(m.header.stamp) == ns]

    def call(self, on):
        fut = self.cli.call_async(SetBool.Request(data=on))
        deadline = time.monotonic() + 5.0
        while not fut.done() and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.01)
        assert fut.done()
        self.spin(0.05)
        return fut.result()

    def close(self):
        for x in (self.alloc, self.node):
            self.ex.remove_node(x)
            x.destroy_node()
        self.ex.shutdown()


@pytest.fixture
def h():
    x = H()
    yield x
    x.close()


def test_gate_service_latched_state_and_lockstep(h):
    assert h.alloc.params['allocator'] == 'bounded-lsq'
    assert h.gate and h.gate[-1].data is True
    tau = [150.0, -60.0, 80.0, 20.0]
    for _ in range(20):
        got = h.wrench(tau)
        assert len(got) == 1  # one command per wrench
    assert np.any(np.abs(got[0].effort) > 0)
    res = h.call(False)
    assert res.success and h.gate[-1].data is False
    for _ in range(10):
        got = h.wrench(tau)
        assert len(got) == 1 and np.all(np.array(got[0].effort) == 0.0)
    ach = [a for a in h.ach if cv.stamp_to_ns(a.header.stamp) == h.k * DT_NS]
    assert ach and np.allclose(cv.wrench_from_msg(ach[-1])[1], 0.0)
    assert h.call(True).success and h.gate[-1].data is True
    got = h.wrench(tau)  # slew restarts from zero
    assert len(got) == 1 and np.all(np.array(got[0].effort) == 0.0)
    got = h.wrench(tau)
    assert 0 < np.max(np.abs(got[0].effort)) <= 0.015 + 1e-9


def test_gate_closed_at_start():
    x = H([Parameter('thrusters_enabled_at_start', value=False)])
    try:
        assert x.gate and x.gate[-1].data is False
        for _ in range(5):
            got = x.wrench([100.0, 0.0, 0.0, 0.0])
            assert len(got) == 1 and np.all(np.array(got[0].effort) == 0.0)
    finally:
        x.close()


def test_saturating_wrench_keeps_priority_dofs(h):
    """Heave and yaw (priority 1) are achieved exactly under a surge demand beyond the limits."""
    tau = np.array([900.0, 0.0, 100.0, 30.0])
    for _ in range(150):  # > 1/1.5 s: slew settles
        h.wrench(tau)
    a = [m for m in h.ach if cv.stamp_to_ns(m.header.stamp) == h.k * DT_NS][-1]
    got = cv.wrench_from_msg(a)[1]
    np.testing.assert_allclose(got[[2, 3]], tau[[2, 3]], atol=1e-6)
    assert 0 < got[0] < tau[0]
