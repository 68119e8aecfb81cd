"""The floor of the ROS graph (issue 15): the suite's per-frame message pattern with callbacks
that do no work, so the rt factor and latency that rclpy and the middleware alone allow.

The graph has the suite's five nodes (sim, ekf, dp_controller, thrust_allocator, operator),
its topic names, message types and QoS (rov_msgs_py.contract), its executors
(rov_msgs_py.executor: the in-process default, and the node-process one with
``--multiprocess``) and its lockstep: the sim publishes a frame (ground truth, the sensors due
in that frame in SENSOR_FUSION_ORDER, /clock); the EKF's 50 Hz sim-time timer publishes the
filtered odometry; the controller answers it with the wrench (and dp/state, dp/estimates every
fifth frame); the allocator answers that with the thruster command and the achieved wrench; the
sim starts the next frame when the command arrives; the operator takes ground truth and
command; /diagnostics once a second. Every message is a prebuilt serialized one and every
callback only publishes the next, so the time per frame is what the graph costs before any node
computes anything: a suite with real callbacks cannot be faster than this.

Measured: ``rt_factor`` (sim-s per wall-s at --speed 0) and ``latency_ms`` {p50, p99, max}
(at --speed 1, the frames paced to real time: wall time from the sim starting to publish a
frame to the allocator publishing its command, CLOCK_MONOTONIC, which every process of the
machine shares). scripts/bench_graph.py runs both (scripts/graph_floor.py) and records them
under ``floor``.

    .venv/bin/python scripts/graph_floor.py [--frames 3000] [--multiprocess] [--speed 0|1]
        [--domain 160]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from rov_bringup import runs

FRAME_NS = 20_000_000
#: frames per message of the sensors (compass and pressure 10 Hz, DVL 5 Hz, USBL 1 Hz, as
#: config/sim.yaml's rates) and of the controller's 10 Hz state, the sim's 1 Hz diagnostics
SENSOR_EVERY = {'compass': 5, 'depth': 5, 'dvl': 10, 'usbl': 50}
STATE_EVERY = 5
DIAG_EVERY = 50
ROLES = ('sim', 'ekf', 'dp_controller', 'thrust_allocator', 'operator')


def _messages():
    """The prebuilt serialized messages of the floor, as the suite fills them (names, frames,
    covariances: the sizes on the wire are the suite's)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import (
        PoseWithCovarianceStamped,
        TwistWithCovarianceStamped,
        WrenchStamped,
    )
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import FluidPressure, Imu, JointState
    from std_msgs.msg import Float64MultiArray

    from rov_msgs_py import contract as c

    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = 'map_ned', 'base_link_frd'
    cmd = JointState(name=list(c.THRUSTER_NAMES), effort=[0.0] * len(c.THRUSTER_NAMES))
    cmd.header.frame_id = '/rov/thrust_allocator'
    state = DiagnosticStatus(name='rov/dp', message='DP engaged: holding')
    est = Float64MultiArray(data=[0.0] * 15)
    return {
        'odom': serialize_message(odom),
        'wrench': serialize_message(WrenchStamped()),
        'cmd': serialize_message(cmd),
        'state': serialize_message(state),
        'est': serialize_message(est),
        'diag': serialize_message(DiagnosticArray(status=[state])),
        'sensors': {
            'dvl': serialize_message(TwistWithCovarianceStamped()),
            'usbl': serialize_message(PoseWithCovarianceStamped()),
            'depth': serialize_message(FluidPressure()),
            'compass': serialize_message(Imu()),
        },
    }


SENSOR_TYPES = {
    'dvl': ('geometry_msgs.msg', 'TwistWithCovarianceStamped', 'TOPIC_DVL'),
    'usbl': ('geometry_msgs.msg', 'PoseWithCovarianceStamped', 'TOPIC_USBL'),
    'depth': ('sensor_msgs.msg', 'FluidPressure', 'TOPIC_PRESSURE'),
    'compass': ('sensor_msgs.msg', 'Imu', 'TOPIC_COMPASS'),
}


class FloorGraph:
    """The nodes of ``roles`` (all five in one process, or one per process) with their
    do-nothing callbacks. ``frames``: the sim stops after that many; ``speed`` 0 (as fast as
    the graph goes) or 1 (frames paced to real time)."""

    def __init__(self, roles, frames, speed, multiprocess):
        import importlib

        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from geometry_msgs.msg import WrenchStamped
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from rov_msgs_py import contract as c
        from rov_msgs_py.executor import make_executor, node_process_executor_kind

        self.frames, self.speed = frames, speed
        self.frame, self.done = 1, False  # frame 0 would be sim time 0: the timers wait a period
        self.t_frame, self.t_cmd = [], []
        self.n_cmd = 0
        m = _messages()
        sim_time = [Parameter('use_sim_time', value=True)]
        self.nodes = {
            r: Node(
                r, namespace=c.DEFAULT_NAMESPACE, parameter_overrides=[] if r == 'sim' else sim_time
            )
            for r in roles
        }
        sensor_types = {
            k: (getattr(importlib.import_module(mod), cls), getattr(c, topic))
            for k, (mod, cls, topic) in SENSOR_TYPES.items()
        }
        n = self.nodes
        if 'sim' in n:
            s = n['sim']
            self._clock_pub = s.create_publisher(Clock, c.TOPIC_CLOCK, c.QOS_CLOCK)
            self._gt_pub = s.create_publisher(Odometry, c.TOPIC_GROUND_TRUTH, c.QOS_TRUTH)
            self._diag_pub = s.create_publisher(
                DiagnosticArray, c.TOPIC_DIAGNOSTICS, c.QOS_DIAGNOSTICS
            )
            self._sensor_pubs = [
                (k, s.create_publisher(sensor_types[k][0], sensor_types[k][1], c.QOS_SENSOR))
                for k in c.SENSOR_FUSION_ORDER
            ]
            s.create_subscription(
                JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND, raw=True
            )
            self._clock = Clock()
            self._m = m
        if 'ekf' in n:
            e = n['ekf']
            for typ, topic in sensor_types.values():
                e.create_subscription(typ, topic, _nothing, c.QOS_SENSOR, raw=True)
            odom_pub = e.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
            e.create_timer(FRAME_NS * 1e-9, lambda: odom_pub.publish(m['odom']))
        if 'dp_controller' in n:
            d = n['dp_controller']
            wrench_pub = d.create_publisher(WrenchStamped, c.TOPIC_WRENCH, c.QOS_COMMAND)
            state_pub = d.create_publisher(DiagnosticStatus, c.TOPIC_DP_STATE, c.QOS_LATCHED)
            est_pub = d.create_publisher(Float64MultiArray, c.TOPIC_DP_ESTIMATES, c.QOS_LATCHED)
            count = [0]

            def on_odom(_):
                wrench_pub.publish(m['wrench'])
                count[0] += 1
                if count[0] % STATE_EVERY == 0:
                    state_pub.publish(m['state'])
                    est_pub.publish(m['est'])

            d.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, on_odom, c.QOS_ODOM, raw=True)
            d.create_subscription(
                WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, _nothing, c.QOS_COMMAND, raw=True
            )
        if 'thrust_allocator' in n:
            a = n['thrust_allocator']
            cmd_pub = a.create_publisher(JointState, c.TOPIC_THRUSTER_CMD, c.QOS_COMMAND)
            ach_pub = a.create_publisher(WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, c.QOS_COMMAND)

            def on_wrench(_):
                cmd_pub.publish(m['cmd'])
                self.t_cmd.append(time.monotonic_ns())
                ach_pub.publish(m['wrench'])
                self.n_cmd += 1

            a.create_subscription(WrenchStamped, c.TOPIC_WRENCH, on_wrench, c.QOS_COMMAND, raw=True)
        if 'operator' in n:
            o = n['operator']
            o.create_subscription(Odometry, c.TOPIC_GROUND_TRUTH, _nothing, c.QOS_TRUTH, raw=True)
            o.create_subscription(
                JointState, c.TOPIC_THRUSTER_CMD, _nothing, c.QOS_COMMAND, raw=True
            )
        if not multiprocess:  # one /clock subscription for the process, as the suite does
            from rov_bringup.suite import share_time_source

            share_time_source(list(n.values()))
        kind = node_process_executor_kind() if multiprocess else None
        self.executor = make_executor(kind)
        for node in n.values():
            self.executor.add_node(node)
        self._rclpy = rclpy

    def publish_frame(self):
        f, m = self.frame, self._m
        self.t_frame.append(time.monotonic_ns())
        self._gt_pub.publish(m['odom'])
        for k, pub in self._sensor_pubs:
            if f % SENSOR_EVERY[k] == 0:
                pub.publish(m['sensors'][k])
        self._clock.clock.sec, self._clock.clock.nanosec = divmod(f * FRAME_NS, 1_000_000_000)
        self._clock_pub.publish(self._clock)
        if f % DIAG_EVERY == 0:
            self._diag_pub.publish(m['diag'])
        self._waiting = True

    def _on_cmd(self, _):
        self._waiting = False
        self.frame += 1
        self.done = self.frame > self.frames

    def wait_matched(self, n_procs, timeout_s=30.0):
        """Until every publisher of the sim has its subscribers and the command its publisher
        (the other processes discovered), then a second for the rest of the graph's matching."""
        from rov_msgs_py import contract as c

        s = self.nodes['sim']
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=0.05)
            ok = s.count_publishers(c.TOPIC_THRUSTER_CMD) >= 1
            ok = ok and s.count_subscribers(c.TOPIC_GROUND_TRUTH) >= 1
            ok = ok and all(s.count_subscribers(p.topic_name) >= 1 for _, p in self._sensor_pubs)
            ok = ok and s.count_subscribers(c.TOPIC_CLOCK) >= (1 if n_procs == 1 else 4)
            if ok:
                break
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=0.05)

    def run_sim(self):
        """The sim's loop: publish a frame, spin until its command, the next frame (at --speed 1
        not before its wall time). A frame whose command does not come in 2 s is published
        again (a message lost before the graph was matched). -> wall seconds from the first
        frame to the last command."""
        self.publish_frame()
        t0 = time.monotonic()
        t_pub = t0
        while not self.done:
            now = time.monotonic()
            if self._waiting:
                if now - t_pub > 2.0:
                    self.t_frame.pop()
                    self.publish_frame()
                    t_pub = now
                self.executor.spin_once(timeout_sec=0.5)
                continue
            due = t0 + (self.frame - 1) * FRAME_NS * 1e-9 if self.speed else now
            if now < due:
                self.executor.spin_once(timeout_sec=due - now)
                continue
            self.publish_frame()
            t_pub = now
        return time.monotonic() - t0

    def spin_until(self, cond, timeout_s):
        t_end = time.monotonic() + timeout_s
        while not cond() and time.monotonic() < t_end:
            self.executor.spin_once(timeout_sec=0.1)

    def close(self):
        for node in self.nodes.values():
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


def _nothing(_):
    pass


def _result(wall_s, frames, t_frame, t_cmd, skip=100):
    k = min(len(t_frame), len(t_cmd))
    lat = (np.array(t_cmd[skip:k]) - np.array(t_frame[skip:k])) * 1e-6
    return {
        'frames': frames,
        'wall_s': wall_s,
        'frame_us': wall_s / frames * 1e6,
        'rt_factor': frames * FRAME_NS * 1e-9 / wall_s,
        'latency_ms': {
            'p50': float(np.percentile(lat, 50)),
            'p99': float(np.percentile(lat, 99)),
            'max': float(lat.max()),
        },
    }


def run_one_process(frames, speed, domain):
    """The five nodes in this process -> _result."""
    import rclpy

    runs.use_domain(domain)
    rclpy.init()
    try:
        g = FloorGraph(ROLES, frames, speed, multiprocess=False)
        g.wait_matched(1)
        wall = g.run_sim()
        r = _result(wall, frames, g.t_frame, g.t_cmd)
        g.close()
    finally:
        rclpy.try_shutdown()
    return r


def run_multiprocess(frames, speed, domain):
    """One process per node (this script with --role), the sim's loop in the sim process ->
    _result from the sim's and the allocator's time stamps."""
    env = runs.domain_env(domain)
    tmp = tempfile.mkdtemp(prefix='graph_floor_')
    procs = {}
    try:
        for r in reversed(ROLES):  # the sim last: its frames find the others started
            cmd = [sys.executable, '-m', 'rov_bringup.graph_floor', '--role', r]
            cmd += ['--frames', str(frames)]
            cmd += ['--speed', str(speed), '--out', os.path.join(tmp, r + '.json')]
            procs[r] = subprocess.Popen(cmd, env=env)
        procs['sim'].wait(timeout=frames * 0.05 + 120)
        procs['thrust_allocator'].wait(timeout=30)
        with open(os.path.join(tmp, 'sim.json')) as f:
            sim = json.load(f)
        with open(os.path.join(tmp, 'thrust_allocator.json')) as f:
            alloc = json.load(f)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.terminate()
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    return _result(sim['wall_s'], frames, sim['t_frame'], alloc['t_cmd'])


def run_role(role, frames, speed, out):
    """One node of the multiprocess floor, until the frames are done (sim, allocator) or until
    terminated (the others)."""
    import rclpy

    rclpy.init()
    g = FloorGraph((role,), frames, speed, multiprocess=True)
    data = {}
    if role == 'sim':
        g.wait_matched(len(ROLES))
        data = {'wall_s': g.run_sim(), 't_frame': g.t_frame}
    elif role == 'thrust_allocator':
        g.spin_until(lambda: g.n_cmd >= frames, timeout_s=frames * 0.05 + 120)
        data = {'t_cmd': g.t_cmd}
    else:
        try:
            g.spin_until(lambda: False, timeout_s=frames * 0.05 + 120)
        except KeyboardInterrupt:
            pass
    if out and data:
        with open(out, 'w') as f:
            json.dump(data, f)
    rclpy.try_shutdown()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--frames', type=int, default=3000, help='20 ms frames (3000: 60 sim-s)')
    ap.add_argument('--speed', type=int, choices=(0, 1), default=0)
    ap.add_argument('--multiprocess', action='store_true', help='one process per node')
    ap.add_argument('--domain', type=int, default=160, help='ROS_DOMAIN_ID')
    ap.add_argument('--role', choices=ROLES, help=argparse.SUPPRESS)
    ap.add_argument('--out', help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.role:
        import signal

        signal.signal(signal.SIGTERM, signal.default_int_handler)
        run_role(a.role, a.frames, a.speed, a.out)
        return 0
    run = run_multiprocess if a.multiprocess else run_one_process
    with runs.DomainLock(a.domain, 1):  # no other run of this host on it meanwhile
        r = run(a.frames, a.speed, a.domain)
    lat = r['latency_ms']
    print(
        f'floor ({"multiprocess" if a.multiprocess else "one process"}, --speed {a.speed}): '
        f'{r["frame_us"]:.0f} us per frame, rt {r["rt_factor"]:.1f}x, latency p50/p99/max '
        f'{lat["p50"]:.2f}/{lat["p99"]:.2f}/{lat["max"]:.2f} ms'
    )
    print(json.dumps(r))
    return 0


if __name__ == '__main__':
    sys.exit(main())
