"""The simulator node: ROS I/O over rov_sim.core.SimCore (plant, sensors, faults, the held
thruster command; the parameters in sim_params.py). Sensor messages are stamped at their
measurement time; with latency they are published at a later frame.

Lockstep protocol (docs/architecture.md): at frame k, t_k = k * dt in integer nanoseconds, the
node publishes SimCore's frame (ground truth and the due sensors stamped t_k), then ``/clock =
t_k``. With ``lockstep`` it waits for the *ack*, a ``thrusters/command`` stamped >= t_k, or for
``lockstep_timeout_s`` of wall time, and (when ``speed`` > 0) for wall time to allow it; then
SimCore integrates to t_{k+1}. Only commands of ``command_source`` (the allocator) count, as
command and as ack: another publisher's are ignored, counted (``foreign_commands``) and logged
(rov_msgs_py.node_utils.CommandSource).

The node is driven by wall time: a 1 ms STEADY_TIME timer for pacing and timeouts, and an
immediate advance from inside the command callback when the ack arrives and pacing allows. No
callback blocks and there is no thread. A real-vehicle bridge replaces this node by publishing
the same sensor topics.
"""

import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.node_utils import (
    CommandSource,
    HealthPublisher,
    LeanNode,
    ParamSet,
    StampLog,
    create_sensor_publishers,
    spin_node,
)
from rov_sim.core import SimCore
from rov_sim.health import sim_health
from rov_sim.net_io import NetPublishers
from rov_sim.plants import PLANTS  # noqa: F401 - the registry, re-exported here
from rov_sim.sim_params import CROSS_CHECKS, NS, SPECS, vehicle_path

#: wall timer of the pacing / timeout logic: fine when pacing (speed > 0); when running as fast as
#: possible it only checks lockstep timeouts, and every wake-up costs the executor a wait-set
#: rebuild, so it ticks slowly then.
TIMER_PERIOD_S = 0.001
TIMER_PERIOD_AFAP_S = 0.05
#: wall time between "all endpoints discovered" and frame 0 (DDS matching completes)
GRAPH_SETTLE_NS = 300_000_000
#: when wall time runs ahead of sim time by more than this (graph stalled), re-anchor the pacing
#: instead of bursting to catch up
PACING_MAX_LAG_NS = NS // 2
#: most frames one timer tick may advance when not waiting for acks
MAX_STEPS_PER_TICK = 20  # <= the sensor/odom queue depth


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, CROSS_CHECKS


class SimNode(LeanNode):
    """SimCore + /clock with the lockstep protocol."""

    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', c.DEFAULT_NAMESPACE)
        super().__init__(c.NODE_SIM, **kwargs)
        self.params = ParamSet(self, SPECS, on_change=self._on_param, cross_checks=CROSS_CHECKS)
        p = self.params
        cfg = {s.name: p[s.name] for s in SPECS}
        self.core = SimCore(cfg, vehicle_path=vehicle_path(p['vehicle_file']))
        self._log(self.core.init_events)

        self.timeouts = 0  # lockstep timeouts
        self._acked = False
        self._ever_acked = False  # an ack came: the graph is warm (lockstep_first_timeout_s)
        self._graph_ready_ns = None
        self._start_wall_ns = time.monotonic_ns()
        self._frame_wall_ns = 0
        self._anchor_wall_ns = 0
        self._anchor_sim_ns = 0

        self.pub_gt = self.create_publisher(Odometry, c.TOPIC_GROUND_TRUTH, c.QOS_TRUTH)
        pubs = create_sensor_publishers(self)
        self.pub_dvl, self.pub_usbl, self.pub_pressure, self.pub_compass = pubs
        self._sensor_out = {
            'usbl': (convert.usbl_to_msg, self.pub_usbl),
            'dvl': (convert.dvl_to_msg, self.pub_dvl),
            'depth': (convert.pressure_to_msg, self.pub_pressure),
            'compass': (convert.compass_to_msg, self.pub_compass),
        }
        self.pub_clock = self.pub_applied = None
        if p['publish_clock']:
            self.pub_clock = self.create_publisher(ClockMsg, c.TOPIC_CLOCK, c.QOS_CLOCK)
        if p['publish_applied_thrust']:  # what the last frame integrated
            qos = c.QOS_COMMAND
            self.pub_applied = self.create_publisher(JointState, c.TOPIC_THRUSTERS_APPLIED, qos)
        self.pub_health = self.create_publisher(JointState, c.TOPIC_THRUSTER_HEALTH, c.QOS_LATCHED)
        self.pub_net = None if self.core.net is None else NetPublishers(self, self.core)
        self.cmd_source = CommandSource(self, c.TOPIC_THRUSTER_CMD, p['command_source'])
        self.sub_cmd = self.create_subscription(
            JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND, raw=True
        )
        self._wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.stamp_log = StampLog('sim_frame')
        self.timer = None
        self._make_timer()
        HealthPublisher(self, self._node_health)  # /diagnostics, 1 Hz of sim time

        core = self.core
        self.get_logger().info(
            f'sim: plant {core.plant_name}, vehicle "{core.vehicle.name}" ({core.vehicle_path}), '
            f'noise profile "{p["noise"]}", seed {p["seed"]}, {core.current_text()}, dt {p["dt"]} '
            f's, lockstep {p["lockstep"]}, speed {p["speed"]}, initial pose {p["initial_pose"]}, '
            f'thruster commands from {self.cmd_source.expected or "any publisher"}'
        )

    # ------------------------------------------------------------------------------------------
    @property
    def sim_time_ns(self) -> int:
        return self.core.t_ns

    @property
    def started(self) -> bool:
        return self.core.started

    @property
    def plant(self):
        return self.core.plant

    @property
    def faults(self):
        return self.core.faults

    @property
    def foreign_commands(self) -> int:
        """thrusters/command messages ignored: not from ``command_source``."""
        return self.cmd_source.rejected

    def _log(self, events):
        log = self.get_logger()
        for e in events:
            if e.level == 'info':
                log.info(e.text)
            else:
                log.warning(e.text)

    def _graph_missing(self):
        """What the sim still waits for before frame 0: nodes, a thruster command publisher and
        a subscriber on every sensor topic (so that no early message is lost)."""
        missing = []
        names = {(n, ns) for n, ns in self.get_node_names_and_namespaces()}
        ns = self.get_namespace()
        nodes = [n for n in self.params['wait_for_nodes'] if n]
        for node in nodes:
            if (node, ns) not in names:
                missing.append(f'node {node}')
        if self.count_publishers(c.TOPIC_THRUSTER_CMD) == 0:
            missing.append(f'a {c.TOPIC_THRUSTER_CMD} publisher')
        if nodes:
            net = c.TOPIC_DVL_FORWARD_RANGES if self.pub_net is not None else ()
            for topic in (c.TOPIC_DVL, c.TOPIC_USBL, c.TOPIC_PRESSURE, c.TOPIC_COMPASS, *net):
                if self.count_subscribers(topic) == 0:
                    missing.append(f'a {topic} subscriber')
            # the ack chain's own link (controller -> allocator): its first wrenches must not be
            # published before the allocator's reader is there (across processes)
            w = c.TOPIC_WRENCH
            if self.count_publishers(w) == 0 or self.count_subscribers(w) == 0:
                missing.append(f'a {c.TOPIC_WRENCH} publisher and subscriber')
        return missing

    def _make_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        period = TIMER_PERIOD_S if self.params['speed'] > 0 else TIMER_PERIOD_AFAP_S
        self.timer = self.create_timer(period, self._on_tick, clock=self._wall_clock)

    def _on_param(self, name, value):
        self._log(self.core.set_param(name, value))
        if name == 'speed':
            self._reanchor(time.monotonic_ns())
            self._make_timer()
        elif name == 'paused':
            self.get_logger().info('paused' if value else 'running')
            self._reanchor(time.monotonic_ns())
            self._frame_wall_ns = time.monotonic_ns()  # no lockstep timeout for the pause

    # ------------------------------------------------------------------------------------------
    def _on_cmd(self, data: bytes):
        # the serialized command (raw subscription: rov_msgs_py.cdr, the per-frame hot path)
        try:
            source = convert.header_from_cdr(data)[1]
        except convert.MessageError:
            source = None  # undecodable: rejected below, whoever sent it
        if source is not None and not self.cmd_source.accept(source):
            return  # a foreign publisher: neither applied nor an ack (logged, counted)
        try:
            _, u, stamp_ns, _ = convert.thruster_command_from_cdr(data)
        except convert.MessageError as e:
            ev = self.core.reject_command(e)
            self.get_logger().warning(ev.text, throttle_duration_sec=ev.throttle_s)
            return
        if self.core.on_command(stamp_ns, u):  # the ack of the current frame
            self._acked = True
            self._ever_acked = True
            self._advance(time.monotonic_ns())

    def _on_tick(self):
        now = time.monotonic_ns()
        if self.params['paused']:
            return
        if not self.core.started:
            waited = (now - self._start_wall_ns) / NS
            missing = self._graph_missing()
            if missing and waited < self.params['wait_for_graph_s']:
                self._graph_ready_ns = None
                return
            if missing:
                self.get_logger().warning(
                    f'graph incomplete after {waited:.1f} s (missing: {", ".join(missing)}); '
                    'starting anyway'
                )
            elif self._graph_ready_ns is None:
                self._graph_ready_ns = now  # let endpoint matching settle
                return
            elif now - self._graph_ready_ns < GRAPH_SETTLE_NS:
                return
            self.get_logger().info(f'graph ready after {waited:.2f} s wall; simulation starts')
            self._reanchor(now)
            self._publish(self.core.first_frame(), now)
            # frame 0 needs no ack: timers created at t = 0 first fire one period later
            self._acked = True
            return
        if self.params['lockstep'] and not self._acked:
            timeout_s = self.params[
                'lockstep_timeout_s' if self._ever_acked else 'lockstep_first_timeout_s'
            ]
            if now - self._frame_wall_ns >= timeout_s * NS:
                self.timeouts += 1
                self.get_logger().warning(
                    f'no {c.TOPIC_THRUSTER_CMD} stamped >= {self.sim_time_ns / NS:.3f} s within '
                    f'{timeout_s} s wall; stepping anyway '
                    f'({self.timeouts} timeouts)',
                    throttle_duration_sec=2.0,
                )
                self._acked = True
            else:
                return
        self._advance(now)

    # ------------------------------------------------------------------------------------------
    def _reanchor(self, now_ns: int):
        self._anchor_wall_ns = now_ns
        self._anchor_sim_ns = self.sim_time_ns

    def _pacing_allows(self, now_ns: int) -> bool:
        speed = self.params['speed']
        if speed <= 0.0:
            return True
        allowed = self._anchor_sim_ns + speed * (now_ns - self._anchor_wall_ns)
        next_ns = self.sim_time_ns + self.core.frame_ns
        if allowed - next_ns > PACING_MAX_LAG_NS * max(speed, 1.0):
            self._reanchor(now_ns - int(self.core.frame_ns / speed))  # graph stalled: no burst
            return True
        return next_ns <= allowed

    def _advance(self, now_ns: int):
        """Step as far as the protocol allows (one frame in lockstep)."""
        if self.params['paused']:
            return
        lockstep = self.params['lockstep']
        for _ in range(1 if lockstep else MAX_STEPS_PER_TICK):
            if lockstep and not self._acked:
                return
            if not self._pacing_allows(now_ns):
                return
            self._publish(self.core.frame(), now_ns)

    def _publish(self, f, now_ns: int):
        """A core frame: the inner steps' sensors, ground truth and the frame's sensors at t_k,
        then /clock (the frame tick)."""
        for samples in f.substep_sensors:
            self._publish_sensors(samples)
        t_ns = f.t_ns
        self.stamp_log.mark(t_ns)  # latency probe (scripts/bench_graph.py); off by default
        tr = f.truth
        # published in its wire form (rov_msgs_py.cdr: no message objects per frame)
        self.pub_gt.publish(
            convert.odometry_to_cdr(t_ns, tr.eta, tr.nu, None, tr.quaternion, tr.rates)
        )
        if self.pub_applied is not None:
            self.pub_applied.publish(
                convert.thruster_command_to_cdr(t_ns, f.applied, self.get_name())
            )
        if f.health is not None:
            msg = convert.thruster_health_to_msg(t_ns / NS, *f.health)
            msg.header.stamp = convert.ns_to_stamp(t_ns)
            self.pub_health.publish(msg)
        self._log(f.events)
        self._publish_sensors(f.sensors)
        if self.pub_net is not None:  # the forward DVL's beams and twist, the net truth
            self.pub_net.publish(f)
        if self.pub_clock is not None:
            self.pub_clock.publish(ClockMsg(clock=convert.ns_to_stamp(t_ns)))
        self._acked = False
        self._frame_wall_ns = now_ns

    def _publish_sensors(self, samples):
        for m in samples:
            to_msg, pub = self._sensor_out[m.name]
            msg = to_msg(m.t_ns / NS, *m.values)  # stamped at the measurement time (latency)
            msg.header.stamp = convert.ns_to_stamp(m.t_ns)
            pub.publish(msg)

    def _node_health(self):
        core = self.core
        return sim_health(
            core.started,
            self.params['paused'],
            core.t_ns / NS,
            core.frames,
            self.timeouts,
            core.rejected_commands,
            self.foreign_commands,
            core.stale_steps,
            0 if core.faults is None else len(core.faults.faults),
            core.plant_name,
        )

    def on_shutdown(self):
        self.stamp_log.flush()
        self.get_logger().info(
            f'sim: stopped at t = {self.sim_time_ns / NS:.2f} s after {self.core.steps} steps, '
            f'{self.timeouts} lockstep timeouts, {self.core.rejected_commands} rejected commands, '
            f'{self.foreign_commands} from foreign publishers ignored'
        )


def main(args=None):
    spin_node(SimNode, args=args)


if __name__ == '__main__':
    main()
