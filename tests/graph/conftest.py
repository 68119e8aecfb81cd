"""Shared helpers of the graph tests.

The bridge bench (fixture ``bench_kit``): a bench without hardware, for the graph tests and for
rehearsals: fake devices on loopback (DVL JSON on TCP, USBL on UDP, compass + depth multiplexed
on a pty "serial" line, thrusters on a pty behind a stable symlink), the FakeRov world behind
them, and the bridge suite (all nodes, or the bridge alone) on one executor, plus a probe node
that records what the tests check.

The bridge configuration deliberately uses non-trivial mountings (DVL rotated 45 deg and off the
CO, USBL transceiver off the origin and rotated, transponder and depth sensor off the CO,
magnetic heading with a declination, a compass yaw offset, XDR pressure with a surface
pressure that is not the contract atmosphere): the fake devices encode with the inverse
transforms, so DP only holds if the bridge applies every one of them.

The tier markers (``graph``, ``smoke``) and the run order of the graph tests:
``pytest_collection_modifyitems`` at the end.
"""

import math
import os
import time
from typing import List, Optional, Tuple

import numpy as np
import pytest
import yaml

from rov_bridge.endpoints import PtyPort, TcpLineServer, UdpLineSender
from rov_bridge.frames import DepthCorrection, DvlMounting, HeadingCorrection, UsblFrame
from rov_bringup.fake_rov import FakeRov
from rov_bringup.launch_bridge import NODES, BridgeSuite, overrides
from rov_msgs_py import contract as c

MOUNTING = dict(
    dvl_rpy=[0.0, 0.0, 45.0],
    dvl_xyz=[-0.10, 0.05, 0.15],
    transceiver_ned=[3.0, -2.0, 1.0],
    transceiver_yaw=30.0,
    xy_axes='east_north',
    transponder_xyz=[0.0, 0.0, -0.20],
    declination=2.5,
    compass_yaw=1.0,
    depth_z=0.10,
    surface_pa=101300.0,
    water_density=c.SEAWATER_DENSITY,
)


class Probe:
    """Test-side node: records thruster commands (with arrival time), sensor messages, the
    bridge's diagnostics and the estimate; can publish the gate and commands itself (named
    after the allocator in bridge-only benches, where it plays the allocator: the bridge obeys
    only its ``command_source``)."""

    def __init__(self, executor, name='bridge_probe'):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
        from sensor_msgs.msg import FluidPressure, Imu, JointState
        from std_msgs.msg import Bool

        from rov_msgs_py import convert as cv

        self.cv = cv
        self.node = Node(name, namespace=c.DEFAULT_NAMESPACE, start_parameter_services=False)
        self.cmds: List[Tuple[float, float, np.ndarray]] = []  # (monotonic, stamp s, u)
        self.sensors = {
            t: [] for t in (c.TOPIC_DVL, c.TOPIC_USBL, c.TOPIC_PRESSURE, c.TOPIC_COMPASS)
        }
        self.diag = {}
        self.odom = []
        self.dp_state = {}
        n = self.node
        from rclpy.qos import QoSProfile

        # a deep queue: the tests compare every command with what reached the pty, and on a
        # loaded machine this node may fall more than QOS_COMMAND's 20 messages behind
        deep = QoSProfile(
            depth=5000, reliability=c.QOS_COMMAND.reliability, durability=c.QOS_COMMAND.durability
        )
        n.create_subscription(JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, deep)
        for topic, typ in (
            (c.TOPIC_DVL, TwistWithCovarianceStamped),
            (c.TOPIC_USBL, PoseWithCovarianceStamped),
            (c.TOPIC_PRESSURE, FluidPressure),
            (c.TOPIC_COMPASS, Imu),
        ):
            n.create_subscription(
                typ, topic, lambda m, t=topic: self.sensors[t].append(m), c.QOS_SENSOR
            )
        n.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diag, c.QOS_DIAGNOSTICS
        )
        n.create_subscription(
            Odometry,
            c.TOPIC_ODOM_FILTERED,
            lambda m: self.odom.append(cv.odometry_from_msg(m)),
            c.QOS_ODOM,
        )
        n.create_subscription(
            DiagnosticStatus,
            c.TOPIC_DP_STATE,
            lambda m: setattr(self, 'dp_state', cv.dp_state_from_msg(m)),
            c.QOS_LATCHED,
        )
        self.pub_cmd = None  # created on first use: a publisher the bridge would call foreign
        self.pub_gate = None
        self._Bool = Bool
        self._JointState = JointState
        executor.add_node(n)

    def _on_cmd(self, m):
        try:
            t, u = self.cv.thruster_command_from_msg(m)
        except self.cv.MessageError:
            return
        self.cmds.append((time.monotonic(), t, u))

    def _on_diag(self, arr):
        for s in arr.status:
            if s.name.startswith('bridge/'):
                self.diag[s.name] = (s.message, {kv.key: kv.value for kv in s.values})

    def publish_gate(self, on: bool):
        """Stand-in for the allocator's latched thrusters/enabled (bridge-only benches)."""
        if self.pub_gate is None:
            self.pub_gate = self.node.create_publisher(
                self._Bool, c.TOPIC_THRUSTERS_ENABLED, c.QOS_LATCHED
            )
        self.pub_gate.publish(self._Bool(data=bool(on)))

    def publish_cmd(self, u):
        if self.pub_cmd is None:
            self.pub_cmd = self.node.create_publisher(
                self._JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND
            )
        m = self.cv.thruster_command_to_msg(0.0, u, source=self.node.get_fully_qualified_name())
        m.header.stamp = self.node.get_clock().now().to_msg()
        self.pub_cmd.publish(m)
        return self.cv.stamp_to_time(m.header.stamp)

    def close(self):
        self.node.destroy_node()


class Bench:
    """Fake devices + FakeRov + bridge suite (see the module docstring).

    ``nodes='all'`` runs allocator, controller, EKF and bridge; ``'bridge'`` the bridge alone
    (the probe then plays the allocator). ``plant=False`` leaves the world out (the pty ends
    are still read by :meth:`read_thrusters`); ``world`` overrides FakeRov arguments."""

    def __init__(
        self,
        tmpdir: str,
        nodes: str = 'all',
        plant: bool = True,
        protocol='imc',
        noise: str = 'field',
        seed: int = 2,
        bridge_params: Optional[dict] = None,
        per_node: Optional[dict] = None,
        world: Optional[dict] = None,
    ):
        m = MOUNTING
        self.tmpdir = str(tmpdir)
        self.dvl = TcpLineServer()
        self.nmea_pty = PtyPort(os.path.join(self.tmpdir, 'nmea_serial'))
        self.thr = PtyPort(os.path.join(self.tmpdir, 'thrusters_serial'))
        params = {
            'thrusters': {'transport': self.thr.path, 'protocol': protocol},
            'dvl': {
                'transport': self.dvl.url,
                'format': 'json',
                'stamp_source': 'device',
                'mount_rpy_deg': m['dvl_rpy'],
                'mount_xyz_m': m['dvl_xyz'],
            },
            'usbl': {
                'transport': 'udp://127.0.0.1:0',
                'stamp_source': 'device',
                'transceiver_ned': m['transceiver_ned'],
                'transceiver_yaw_deg': m['transceiver_yaw'],
                'xy_axes': m['xy_axes'],
                'transponder_xyz_m': m['transponder_xyz'],
                'transponder': 'B01',
            },
            'compass': {
                'transport': self.nmea_pty.path,
                'baud': 115200,
                'declination_deg': m['declination'],
                'mount_yaw_deg': m['compass_yaw'],
            },
            'depth': {
                'transport': self.nmea_pty.path,
                'baud': 115200,
                'format': 'xdr',
                'sensor_z_m': m['depth_z'],
            },
            'surface_pressure_pa': m['surface_pa'],
            'water_density': m['water_density'],
        }
        for k, v in (bridge_params or {}).items():
            if isinstance(v, dict):
                params.setdefault(k, {}).update(v)
            else:
                params[k] = v
        self.params = params
        self.config = os.path.join(self.tmpdir, 'bridge_test.yaml')
        with open(self.config, 'w') as f:
            yaml.safe_dump({'/**/bridge': {'ros__parameters': params}}, f)
        skip = [n for n, _, _ in NODES if n != 'bridge'] if nodes == 'bridge' else []
        self.suite = BridgeSuite(self.config, per_node=per_node or overrides(), skip_nodes=skip)
        self.bridge = self.suite.nodes['bridge']
        self.probe = Probe(
            self.suite.executor, name=c.NODE_ALLOCATOR if nodes == 'bridge' else 'bridge_probe'
        )
        usbl_port = self.bridge.links['udp://127.0.0.1:0'].bound_port
        self.udp = UdpLineSender('127.0.0.1', usbl_port)
        self.world = None
        if plant:
            world_kw = dict(
                compass_format='hdg',
                compass=HeadingCorrection(m['declination'], True, m['compass_yaw']),
                depth_format='xdr',
                depth=DepthCorrection(
                    m['water_density'], c.ATMOSPHERIC_PRESSURE_PA, m['surface_pa'], m['depth_z']
                ),
            )
            world_kw.update(world or {})  # e.g. eta0, depth_offset_m, hold_until_thrust
            self.world = FakeRov(
                {
                    'dvl': self.dvl,
                    'usbl': self.udp,
                    'compass': self.nmea_pty,
                    'depth': self.nmea_pty,
                },
                self.thr,
                protocol=protocol,
                noise=noise,
                seed=seed,
                dvl_mounting=DvlMounting(m['dvl_rpy'], m['dvl_xyz']),
                usbl_frame=UsblFrame(
                    m['transceiver_ned'],
                    m['transceiver_yaw'],
                    m['xy_axes'],
                    False,
                    m['transponder_xyz'],
                ),
                **world_kw,
            )
            self.world.start()
        from rov_bridge.output import make_decoder

        self._decoder = make_decoder(protocol)
        self.frames: List[Tuple[float, int, float, float]] = []  # when the world is off

    # ---------------------------------------------------------------- helpers
    @property
    def executor(self):
        return self.suite.executor

    def spin_for(self, s):
        self.suite.spin_for(s)

    def spin_until(self, pred, timeout=30.0):
        return self.suite.spin_until(pred, timeout)

    def arm_and_engage(self, init_timeout_s: float = 20.0):
        """Wait for the EKF's odometry, arm the thrusters (bridgectl) and engage DP (rovctl),
        as an operator would; asserts each step."""
        from rov_bringup import bridgectl, rovctl

        pr = self.probe
        assert self.spin_until(lambda: len(pr.odom) > 10, init_timeout_s), (
            'the EKF never initialized'
        )
        ok, msg = bridgectl.arm(pr.node, self.executor)
        assert ok, msg
        ok, msg = rovctl.dp_enable(pr.node, self.executor, True)
        assert ok, msg

    def read_thrusters(self):
        """Without a world: read the thruster pty (call from the spin loop)."""
        data = self.thr.read(0.0)
        if data:
            now = time.monotonic()
            self.frames += [(now, tid, v, ts) for tid, v, ts in self._decoder.feed(data)]

    def spin_reading(self, seconds: float, until=None):
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            self.suite.executor.spin_once(timeout_sec=0.002)
            self.read_thrusters()
            if until is not None and until():
                return True
        return False

    def received(self):
        return list(self.world.received) if self.world is not None else list(self.frames)

    def close(self):
        if self.world is not None:
            self.world.stop()
        self.probe.close()
        self.suite.close()
        for d in (self.dvl, self.udp, self.nmea_pty, self.thr):
            d.close()


def zero_time(frames, t_event: float, n: int = 6, t_end: Optional[float] = None):
    """Earliest time after ``t_event`` from which every thruster's value is 0 and stays 0
    (frames: (monotonic, thruster index, value, ts)); None if never. ``t_end`` bounds the
    observation window."""
    cur = {}
    t_zero = None
    for t, k, v, _ts in frames:
        if t_end is not None and t > t_end:
            break
        cur[k] = v
        if t < t_event:
            continue
        if len(cur) == n and all(x == 0.0 for x in cur.values()):
            if t_zero is None:
                t_zero = t
        else:
            t_zero = None
    return t_zero


def decoded_sets(frames, n: int = 6):
    """Group frames into complete sets per header timestamp: {ts: [value_0 .. value_n-1]}."""
    sets = {}
    for _t, k, v, ts in frames:
        sets.setdefault(ts, [math.nan] * n)[k] = v
    return {ts: vals for ts, vals in sets.items() if not any(math.isnan(x) for x in vals)}


Bench.zero_time = staticmethod(zero_time)
Bench.decoded_sets = staticmethod(decoded_sets)


class BenchKit:
    """What the bridge tests use from here (the ``bench_kit`` fixture)."""

    MOUNTING = MOUNTING
    Probe = Probe
    Bench = Bench


@pytest.fixture(scope='session')
def bench_kit():
    return BenchKit


@pytest.fixture(scope='module')
def ctx():
    """One rclpy context per test module (init before, shutdown after)."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


@pytest.fixture(scope='module')
def rclpy_default():
    """rclpy's default context for a module's nodes (``pytestmark = usefixtures(...)``)."""
    import rclpy

    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def station_keeping():
    """Factory: the one-process station-keeping suite (field noise, seed 3, --speed 0) with a
    test node made by ``probe(suite)`` (it has ``.node``) -> (suite, probe); closed after."""
    from rov_bringup import mission, suite

    made = []

    def make(probe):
        sc = mission.get_scenario('station-keeping')
        s = suite.InProcessSuite(sc, suite.scenario_overrides(sc, noise='field', seed=3, speed=0.0))
        p = probe(s)
        made.append((s, p))
        return s, p

    yield make
    for s, p in made:
        p.node.destroy_node()
        s.close()


# ---------------------------------------------------------------- tiers and run order
#: the graph tests of the quick tier (``smoke``; ./scripts/test --quick): one short check of each
#: node's wiring (sim, EKF, controller and allocator, the gate, the bridge), the closed loop with
#: the operator CLI, and the launcher as a user runs it (module::test, parametrized ids in full)
SMOKE = (
    'test_sim_node.py::test_lockstep_clock_sensors_and_drift',
    'test_ekf_node.py::test_odometry_on_every_clock_tick',
    'test_controller_allocator.py::test_enable_latches_and_ack_chain',
    'test_allocator_gate.py::test_gate_service_latched_state_and_lockstep',
    'test_bridge_watchdog.py::test_a_pwm_output_carries_the_commands_and_the_watchdog',
    'test_closed_loop.py::test_status_and_hold_through_cli',
    'test_launcher.py::test_run_writes_report[one-process]',
)

#: the longest modules first, so that the two pytest-xdist workers of ./scripts/test end together:
#: xdist hands out modules (and the group of tests/conftest.py SHARED_WORKER) in this order, then
#: the other graph modules, then the other unit modules. The times in the comments: the sums of
#: the module's slowest tests (--durations=60) of `./scripts/test -m "not quick"` (2 workers,
#: load 5) and, for the unit modules, of `./scripts/test --quick`, 2026-12-22
HEAVY_FIRST = (
    'test_node_loss.py',  # 185 s
    'test_campaign_kill.py',  # 131 s
    'test_bridge_e2e.py',  # 52 s, the pty group with the next four (77 s) and a unit module
    'test_bridge_first_dive.py',
    'test_recording.py',
    'test_bridge_watchdog.py',
    'test_bridge_replay.py',
    'test_launcher.py',  # 88 s
    'test_console_browser.py',  # 63 s
    'test_modes_node.py',  # 46 s
    'test_colcon_install.py',  # 39 s
    'test_closed_loop_twin.py',  # 34 s (unit)
    'test_twin_equals_graph.py',  # 30 s
    'test_executor.py',  # 23 s
    'test_closed_loop.py',  # 23 s
    'test_campaign_engines.py',  # 21 s
    'test_fault_heading_launch.py',  # 18 s
    'test_campaign_dask.py',  # 17 s
    'test_dp_supervisor_modes.py',  # 16 s (unit)
    'test_ekf_usbl_lockout.py',  # 15 s (unit)
    'test_ctrl_law.py',  # 10 s (unit)
    'test_usbl_spoof.py',  # 8 s
    'test_ekf_extended.py',  # 8 s (unit)
)

_HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """The tier markers of the graph tests (pytest.ini) and the run order of all (HEAVY_FIRST)."""
    for item in items:
        if os.path.dirname(str(item.path)) == _HERE:
            item.add_marker(pytest.mark.graph)
            if f'{item.path.name}::{item.name}' in SMOKE:
                item.add_marker(pytest.mark.smoke)
                item.add_marker(pytest.mark.quick)

    def rank(item):
        m = item.path.name
        if m in HEAVY_FIRST:
            return HEAVY_FIRST.index(m)
        return len(HEAVY_FIRST) + (os.path.dirname(str(item.path)) != _HERE)

    items.sort(key=rank)  # stable: each module's tests keep their order
