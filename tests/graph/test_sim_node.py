"""The simulator node in a real in-process ROS graph: lockstep /clock, sensor rates, drift,
command validation, timeouts, pacing, parameters."""

import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, Imu, JointState

from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_sim.sim_node import SimNode

DT_NS = 10_000_000  # RK4 step
FRAME_NS = 20_000_000  # lockstep frame = /clock step (sim.yaml frame_period_s)


class GraphPeer(Node):
    """Acts as the rest of the graph: acks each /clock with a thruster command stamped at it.
    Named after the allocator (the sim obeys only its ``command_source``)."""

    def __init__(self, context, ack=True, u=None, name=c.NODE_ALLOCATOR):
        super().__init__(
            name,
            namespace=c.DEFAULT_NAMESPACE,
            context=context,
            parameter_overrides=[Parameter('use_sim_time', value=True)],
        )
        self.ack = ack
        self.u = np.zeros(6) if u is None else np.asarray(u, dtype=float)
        self.clock_ns = []
        self.stamps = {k: [] for k in ('gt', 'dvl', 'usbl', 'pressure', 'compass')}
        self.gt = []
        self.pub = self.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
        # an observer of every /clock message: best effort like the publisher, but deep (the
        # contract's depth 1 is what a time source needs: only the newest)
        deep = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(ClockMsg, c.TOPIC_CLOCK, self._on_clock, deep)
        self.create_subscription(Odometry, c.TOPIC_GROUND_TRUTH, self._on_gt, c.QOS_TRUTH)
        for key, typ, topic in (
            ('dvl', TwistWithCovarianceStamped, c.TOPIC_DVL),
            ('usbl', PoseWithCovarianceStamped, c.TOPIC_USBL),
            ('pressure', FluidPressure, c.TOPIC_PRESSURE),
            ('compass', Imu, c.TOPIC_COMPASS),
        ):
            self.create_subscription(
                typ,
                topic,
                lambda m, k=key: self.stamps[k].append(convert.stamp_to_ns(m.header.stamp)),
                c.QOS_SENSOR,
            )

    def _on_clock(self, m):
        ns = convert.stamp_to_ns(m.clock)
        self.clock_ns.append(ns)
        if self.ack:
            self.send(ns, self.u)

    def _on_gt(self, m):
        t, eta, nu, _ = convert.odometry_from_msg(m)
        self.stamps['gt'].append(convert.stamp_to_ns(m.header.stamp))
        self.gt.append((convert.stamp_to_ns(m.header.stamp), eta, nu))

    def send(self, ns, u, names=None):
        msg = convert.thruster_command_to_msg(0.0, u, source=self.get_fully_qualified_name())
        msg.header.stamp = convert.ns_to_stamp(ns)
        msg.effort = [float(x) for x in u]  # may be malformed on purpose
        if names is not None:
            msg.name = names
        self.pub.publish(msg)


def make_sim(context, **params):
    p = dict(
        speed=0.0, noise='none', wait_for_graph_s=2.0, lockstep_timeout_s=1.0, wait_for_nodes=['']
    )
    p.update(params)
    overrides = [Parameter('use_sim_time', value=True)] + [
        Parameter(k, value=v) for k, v in p.items()
    ]
    return SimNode(context=context, parameter_overrides=overrides)


def spin_until(ex, pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.005)
        if pred():
            return True
    return False


@pytest.fixture
def graph(ctx):
    made = []
    ex = SingleThreadedExecutor(context=ctx)

    def build(tester_kw=None, **sim_params):
        tester = GraphPeer(ctx, **(tester_kw or {}))
        sim = make_sim(ctx, **sim_params)
        for n in (tester, sim):
            ex.add_node(n)
            made.append(n)
        return ex, sim, tester

    yield build
    for n in made:
        ex.remove_node(n)
        n.destroy_node()
    ex.shutdown()


def test_lockstep_clock_sensors_and_drift(graph):
    # a lockstep timeout far above any CPU starvation: a frame steps only on its ack
    ex, sim, tester = graph(lockstep_timeout_s=30.0)
    assert spin_until(ex, lambda: sim.sim_time_ns >= 3_000_000_000, 60.0), sim.sim_time_ns
    spin_until(ex, lambda: False, 0.05)  # drain in-flight messages
    clocks = np.array(tester.clock_ns)
    assert clocks[0] == 0
    np.testing.assert_array_equal(np.diff(clocks), FRAME_NS)  # exact, integer ns
    assert sim.timeouts == 0
    # per simulated second: 1 USBL, 5 DVL, 10 depth, 10 compass, 50 ground truth (frames)
    window = lambda k: [s for s in tester.stamps[k] if s < 3_000_000_000]  # noqa: E731
    assert len(window('usbl')) == 3
    assert len(window('dvl')) == 15
    assert len(window('pressure')) == 30
    assert len(window('compass')) == 30
    assert len(window('gt')) == 150
    assert all(s % 1_000_000_000 == 0 for s in tester.stamps['usbl'])
    assert all(s % 200_000_000 == 0 for s in tester.stamps['dvl'])
    # zero thrust: drifts north-east with the current [50, 50] N and rises (buoyant)
    t0, eta0, _ = tester.gt[0]
    t1, eta1, nu1 = tester.gt[-1]
    assert t0 == 0
    np.testing.assert_allclose(eta0, [0, 0, 5, 0], atol=1e-12)
    assert eta1[0] > 0.05 and eta1[1] > 0.05
    assert eta1[2] < 5.0
    np.testing.assert_allclose(sim.plant.thrust, 0.0)


def test_malformed_commands_rejected(graph):
    ex, sim, tester = graph(tester_kw=dict(ack=False), lockstep_timeout_s=30.0)
    assert spin_until(ex, lambda: sim.started and sim.core.frames == 1, 5.0)
    assert spin_until(ex, lambda: sim.count_subscribers(c.TOPIC_THRUSTER_CMD) > 0, 2.0)
    good = np.array([0.3, 0.3, 0.3, 0.3, 0.0, 0.0])
    tester.send(0, good)
    assert spin_until(ex, lambda: sim.core.frames == 2, 2.0)
    assert sim.core.accepted_commands == 1
    t1 = sim.sim_time_ns
    tester.send(t1, [float('nan')] * 6)  # NaN
    tester.send(t1, [0.0] * 5)  # wrong length
    tester.send(t1, [2.0] * 6)  # out of [-1, 1]
    tester.send(t1, [0.0] * 6, names=['a', 'b', 'c', 'd', 'e', 'f'])  # wrong names
    assert spin_until(ex, lambda: sim.core.rejected_commands == 4, 2.0)
    spin_until(ex, lambda: False, 0.1)
    assert sim.core.frames == 2 and sim.sim_time_ns == t1  # no ack from a bad command
    np.testing.assert_array_equal(sim.core.command, good)  # last good command kept
    tester.send(t1, good)
    assert spin_until(ex, lambda: sim.core.frames == 3, 2.0)
    np.testing.assert_allclose(sim.plant.thrust, sim.core.vehicle.normalized_to_thrust(good))


def test_lockstep_timeout_and_stale_command(graph):
    ex, sim, tester = graph(
        tester_kw=dict(ack=False),
        wait_for_graph_s=0.0,
        lockstep_timeout_s=0.02,
        lockstep_first_timeout_s=0.02,
    )
    assert spin_until(ex, lambda: sim.timeouts >= 10, 5.0)
    assert sim.core.frames >= 10
    assert sim.core.stale_steps == sim.core.steps  # no command ever: zero thrust
    np.testing.assert_allclose(sim.plant.thrust, 0.0)


def test_pacing_speed_one(graph):
    ex, sim, tester = graph(speed=1.0)
    assert spin_until(ex, lambda: sim.started, 5.0)
    w0, s0 = time.monotonic(), sim.sim_time_ns
    assert spin_until(ex, lambda: sim.sim_time_ns - s0 >= 500_000_000, 5.0)
    wall = time.monotonic() - w0
    assert 0.45 < wall < 1.5, wall
    assert sim.timeouts == 0


def test_free_run_without_lockstep(graph):
    ex, sim, tester = graph(tester_kw=dict(ack=False), lockstep=False, speed=0.0)
    assert spin_until(ex, lambda: sim.sim_time_ns >= 1_000_000_000, 5.0)
    assert sim.timeouts == 0


def test_parameters(graph):
    ex, sim, tester = graph(tester_kw=dict(ack=False), wait_for_graph_s=30.0)
    r = sim.set_parameters([Parameter('current_force_ned', value=[10.0, -5.0, 0.0, 0.0])])
    assert r[0].successful
    np.testing.assert_allclose(sim.plant.tau_c_ned, [10, -5, 0, 0])
    r = sim.set_parameters([Parameter('current_force_ned', value=[1.0, 2.0])])
    assert not r[0].successful
    r = sim.set_parameters([Parameter('speed', value=-1.0)])
    assert not r[0].successful
    r = sim.set_parameters([Parameter('dt', value=0.02)])
    assert not r[0].successful
    assert sim.core.dt_ns == DT_NS
    r = sim.set_parameters([Parameter('speed', value=2.0)])
    assert r[0].successful


class Rosout:
    """The warnings the graph's nodes log (/rosout), gathered on one extra node."""

    def __init__(self, context, ex):
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.lines = []
        self.node = Node('rosout_reader', context=context, start_parameter_services=False)
        qos = QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
        )
        self.node.create_subscription(
            Log, '/rosout', lambda m: self.lines.append((m.name, m.msg)), qos
        )
        ex.add_node(self.node)

    def has(self, node_name, text):
        return any(n.endswith(node_name) and text in m for n, m in self.lines)


def test_foreign_publisher_is_ignored(graph, ctx):
    """A second publisher on thrusters/command (node 'rogue') is neither applied nor an ack, and
    is logged by name; the allocator's commands pass, also after its publisher came back (a new
    gid, the same node name)."""
    ex, sim, tester = graph(tester_kw=dict(ack=False), lockstep_timeout_s=30.0)
    log = Rosout(ctx, ex)
    rogue = GraphPeer(ctx, ack=False, name='rogue')
    ex.add_node(rogue)
    try:
        assert sim.cmd_source.expected == f'{c.DEFAULT_NAMESPACE}/{c.NODE_ALLOCATOR}'
        # frame 0 needs no ack: the sim then waits for the ack of frame 1
        assert spin_until(ex, lambda: sim.started and sim.core.frames == 2, 5.0)
        assert spin_until(ex, lambda: sim.count_subscribers(c.TOPIC_THRUSTER_CMD) > 0, 2.0)
        t0 = sim.sim_time_ns
        bad = np.array([1.0, -1.0, 1.0, -1.0, 1.0, 1.0])
        rogue.send(t0, bad)  # stamped at the frame: would be the ack
        assert spin_until(ex, lambda: sim.foreign_commands == 1, 2.0)
        spin_until(ex, lambda: False, 0.1)
        assert sim.core.frames == 2 and sim.core.command is None  # no ack, nothing applied
        np.testing.assert_allclose(sim.plant.thrust, 0.0)
        good = np.array([0.3, 0.3, 0.3, 0.3, 0.0, 0.0])
        tester.send(t0, good)
        assert spin_until(ex, lambda: sim.core.frames == 3, 2.0)
        np.testing.assert_allclose(sim.plant.thrust, sim.core.vehicle.normalized_to_thrust(good))
        t1 = sim.sim_time_ns
        for _ in range(5):
            rogue.send(t1, bad)
        assert spin_until(ex, lambda: sim.foreign_commands == 6, 2.0)
        spin_until(ex, lambda: False, 0.1)
        assert sim.core.frames == 3 and sim.sim_time_ns == t1
        np.testing.assert_array_equal(sim.core.command, good)
        assert sim.cmd_source.foreign == (f'{c.DEFAULT_NAMESPACE}/rogue',)
        assert spin_until(ex, lambda: log.has('sim', '/rov/rogue'), 2.0), log.lines
        assert sim.core.accepted_commands == 1 and sim.core.rejected_commands == 0
        # the allocator restarts: its publisher comes back with a new gid, same node name
        tester.destroy_publisher(tester.pub)
        tester.pub = tester.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
        good2 = np.array([-0.2, 0.1, 0.0, 0.0, 0.4, -0.4])
        assert spin_until(ex, lambda: sim.count_publishers(c.TOPIC_THRUSTER_CMD) == 2, 2.0)
        tester.send(t1, good2)
        assert spin_until(ex, lambda: sim.core.frames == 4, 2.0)
        np.testing.assert_allclose(sim.plant.thrust, sim.core.vehicle.normalized_to_thrust(good2))
        assert sim.foreign_commands == 6
    finally:
        for n in (rogue, log.node):
            ex.remove_node(n)
            n.destroy_node()


def test_command_source_empty_accepts_any_publisher(graph, ctx):
    ex, sim, tester = graph(tester_kw=dict(ack=False, name='rogue'), command_source='')
    assert not sim.cmd_source.enabled
    assert spin_until(ex, lambda: sim.started and sim.core.frames == 2, 5.0)
    assert spin_until(ex, lambda: sim.count_subscribers(c.TOPIC_THRUSTER_CMD) > 0, 2.0)
    tester.send(sim.sim_time_ns, np.full(6, 0.1))
    assert spin_until(ex, lambda: sim.core.frames == 3, 2.0)
    assert sim.foreign_commands == 0 and sim.core.accepted_commands == 1
