"""The simulator node: ROS I/O over dynamics.py / plant6dof.py (plants) and sensors/ (sensor
models).

Plants (``plant`` parameter): ``paper4dof`` (default, the paper's model, a constant current
force ``current_force_ned``) or ``6dof`` (Fossen 6-DOF with thruster dynamics; the current is a
NED velocity: the equivalent of ``current_force_ned`` when ``current_from_force``, else
``current_velocity_ned``, plus a Gauss-Markov variation; optional tether force). Sensor messages
are stamped at their measurement time; with latency they are published at a later frame.

Lockstep protocol (docs/architecture.md): at frame k, t_k = k * dt in integer nanoseconds, the
node publishes ground truth and the due sensors stamped t_k, then ``/clock = t_k``. With
``lockstep`` it waits for the *ack*, a ``thrusters/command`` stamped >= t_k, or for
``lockstep_timeout_s`` of wall time, and (when ``speed`` > 0) for wall time to allow it; then it
integrates to t_{k+1} with the newest command (zero when older than ``command_timeout_s`` or when
none has arrived yet). Only commands of ``command_source`` (the allocator) count, as command and
as ack: another publisher's are ignored, counted (``foreign_commands``) and logged
(rov_msgs_py.node_utils.CommandSource).

Fault injection (rov_sim/faults.py): the ``faults`` parameter is a list of spec strings
(``KIND[:TARGET][=VALUE]@START[+DURATION]``, e.g. ``thruster_dead:3@20``,
``usbl_multipath=5@60+10``), validated as a whole (a bad list is rejected with its reason and the
old one stays) and settable at run time. Thruster faults act on the plant's thrust (a dead or weak
thruster: the plant's thrust gain; a stuck one: its command replaced), sensor faults on the
measurements before they are published. With ``publish_thruster_health`` the sim publishes the
truth ``thrusters/health`` (latched) whenever it changes (a flagged fault); without it the
allocator is not told (an unflagged fault). No fault configured: nothing of this runs.

The node is driven by wall time: a 1 ms STEADY_TIME timer for pacing and timeouts, and an
immediate advance from inside the command callback when the ack arrives and pacing allows. No
callback blocks and there is no thread. A real-vehicle bridge replaces this node by publishing
the same sensor topics.
"""

import math
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.kinematics import rotate_ne
from rov_msgs_py.node_utils import (
    CommandSource,
    CrossCheck,
    HealthPublisher,
    LeanNode,
    Param,
    ParamSet,
    StampLog,
    create_sensor_publishers,
    find_config,
    node_name_check,
    spin_node,
)
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.faults import FORMAT as FAULT_FORMAT
from rov_sim.faults import FaultInjector, check_faults
from rov_sim.health import sim_health
from rov_sim.plant6dof import SixDofPlant
from rov_sim.plants import PLANTS  # noqa: F401 - the registry, re-exported here
from rov_sim.sensors import PROFILES, SensorSuite

NS = 1_000_000_000
_FUSION_RANK = {n: i for i, n in enumerate(c.SENSOR_FUSION_ORDER)}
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


def _dt_check(v):
    ns = int(round(float(v) * NS))
    if abs(ns - float(v) * NS) > 1.0:
        return f'dt {v} s is not a whole number of nanoseconds'
    return None


# fmt: off
SPECS = [
    Param('dt', 0.01, 'RK4 integration step (s, sim time)', lo=0.001, hi=0.05,
          read_only=True, validator=_dt_check),
    Param('frame_period_s', 0.02,
          'lockstep frame: /clock step and ack period (s, a whole multiple of dt); the other '
          'nodes run their timers at this period', lo=0.001, hi=0.1, read_only=True,
          validator=_dt_check),
    Param('lockstep', True, 'advance only after a thruster command stamped >= the frame time'),
    Param('lockstep_timeout_s', 0.25, 'wall seconds to wait for the ack before stepping anyway',
          lo=0.001, hi=60.0),
    Param('lockstep_first_timeout_s', 5.0, 'wall seconds to wait for the first ack of the run '
          "(the graph's first callbacks, each node's first publish, take longer than a frame "
          'on a loaded machine: waiting for them is start-up, not a lockstep failure)',
          lo=0.001, hi=60.0),
    Param('speed', 1.0, 'sim seconds per wall second (0 = as fast as the graph allows)',
          lo=0.0, hi=1000.0),
    Param('plant', 'paper4dof', 'plant model: paper4dof (paper eqs. 1-2) | 6dof (Fossen, '
          'thruster dynamics, current velocity)', choices=PLANTS, read_only=True),
    Param('noise', 'field', 'sensor noise profile', choices=PROFILES, read_only=True),
    Param('seed', 1, 'random seed of the sensor noise', lo=0, hi=2**31 - 1, read_only=True),
    Param('initial_pose', [0.0, 0.0, 5.0, 0.0], 'initial pose [N, E, D (m), yaw_deg]',
          length=4, read_only=True),
    Param('current_force_ned', [50.0, 50.0, 0.0, 0.0],
          'constant current force in NED [X_N, X_E, Z, N] (N, N m); settable at run time',
          length=4, lo=-1000.0, hi=1000.0),
    Param('current_from_force', True,
          '6dof: current velocity = the one that loads the vehicle like current_force_ned '
          '(so force events work on both plants); false = current_velocity_ned', read_only=True),
    Param('current_velocity_ned', [0.15, 0.15, 0.0],
          '6dof: mean NED current velocity (m/s) when current_from_force is false',
          length=3, lo=-5.0, hi=5.0),
    Param('current_turn_rate_deg_s', 0.0,
          'slowly turning current: the mean current (the force on paper4dof, the velocity on '
          '6dof) turns about the down axis at this rate (deg/s, positive = clockwise seen from '
          'above), from its configured direction at t = 0; 0 = constant direction',
          lo=-10.0, hi=10.0),
    Param('current_gm_sigma', 0.02, '6dof: std of the Gauss-Markov current variation (m/s, '
          'horizontal)', lo=0.0, hi=2.0, read_only=True),
    Param('current_gm_tau_s', 300.0, '6dof: correlation time of the current variation (s)',
          lo=1.0, hi=1.0e6, read_only=True),
    Param('tether_force_ned', [0.0, 0.0, 0.0], '6dof: mean tether force in NED (N) at the '
          "vehicle file's tether point", length=3, lo=-1000.0, hi=1000.0),
    Param('tether_gm_sigma_n', 0.0, '6dof: std of the Gauss-Markov tether force variation (N, '
          'horizontal)', lo=0.0, hi=500.0, read_only=True),
    Param('tether_gm_tau_s', 120.0, '6dof: correlation time of the tether force variation (s)',
          lo=1.0, hi=1.0e6, read_only=True),
    Param('thruster_dynamics', True, '6dof: thruster lag, deadband and thrust curve of the '
          'vehicle file (false = ideal linear thrusters)', read_only=True),
    Param('usbl_transceiver_ned', [0.0, 0.0, 0.0], 'topside USBL transceiver position (m, NED); '
          'the USBL noise grows with the slant range to it', length=3, read_only=True),
    Param('vehicle_file', '', 'vehicle description YAML ("" = rov_msgs_py argus_mini.yaml)',
          read_only=True),
    Param('command_timeout_s', 0.4, 'sim seconds after which a thruster command is stale (zero); '
          'as the bridge watchdog: a dead allocator leaves zero thrust within 0.42 s',
          lo=0.0, hi=60.0),
    Param('publish_applied_thrust', False, 'publish thrusters/applied: the commands the plant '
          'integrated in each frame (after timeouts and faults), for fault drills and plots'),
    Param('wait_for_graph_s', 10.0,
          'wall seconds to wait for a thrusters/command publisher before the first frame',
          lo=0.0, hi=600.0, read_only=True),
    Param('wait_for_nodes', ['ekf', 'dp_controller', 'thrust_allocator'],
          'nodes (in this namespace) that must be up before frame 0; [""] = none'),
    Param('paused', False, 'hold the simulation (sim time stops; the launcher starts the run '
          'paused and releases it once the operator is connected)'),
    Param('publish_clock', True, 'publish /clock (the sim owns time)', read_only=True),
    Param('faults', [''], f'fault injection (rov_sim/faults.py): spec strings {FAULT_FORMAT}, '
          'e.g. thruster_dead:3@20, thruster_stuck:2=0.5@20, thruster_efficiency:1=0.5@20, '
          'usbl_lost@30+20, usbl_multipath=5@30+10, dvl_lost@30+10, compass_step=10@30, '
          'depth_stuck@30, clock_offset:usbl=0.5@30, transport_loss:dvl=20@0 (sim seconds; no '
          "+DURATION = to the end); [''] = none", validator=check_faults),
    Param('publish_thruster_health', False, 'publish the truth thrusters/health (latched) '
          'whenever a thruster fault starts or ends: the fault is flagged to the allocator'),
    Param('command_source', c.COMMAND_SOURCE_DEFAULT,
          'the only node whose thrusters/command the plant applies (name in this namespace, or '
          "/ns/name); other publishers are ignored, counted and logged; '' = any publisher",
          read_only=True, validator=node_name_check),
]


def _frame_check(v):
    dt_ns, frame_ns = int(round(v['dt'] * NS)), int(round(v['frame_period_s'] * NS))
    if frame_ns < dt_ns or frame_ns % dt_ns:
        return f'frame_period_s {v["frame_period_s"]} is not a whole multiple of dt {v["dt"]}'
    return None


CROSS_CHECKS = [CrossCheck(('dt', 'frame_period_s'), _frame_check)]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, CROSS_CHECKS
# fmt: on


def _vehicle_path(p: str) -> str:
    if p:
        return p
    try:
        return find_config('rov_msgs_py', 'argus_mini.yaml')
    except FileNotFoundError:
        return DEFAULT_VEHICLE_FILE


class SimNode(LeanNode):
    """Plant + sensors + /clock with the lockstep protocol."""

    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', c.DEFAULT_NAMESPACE)
        super().__init__(c.NODE_SIM, **kwargs)
        self.params = ParamSet(self, SPECS, on_change=self._on_param, cross_checks=CROSS_CHECKS)
        p = self.params
        self.dt_ns = int(round(p['dt'] * NS))
        frame_ns = int(round(p['frame_period_s'] * NS))  # a whole multiple (_frame_check)
        self.frame_ns = frame_ns
        self.substeps = frame_ns // self.dt_ns
        self.vehicle_path = _vehicle_path(p['vehicle_file'])
        self.vehicle = load_vehicle(self.vehicle_path)
        pose = p['initial_pose']
        eta0 = [pose[0], pose[1], pose[2], math.radians(pose[3])]
        self.plant_name = p['plant']
        if self.plant_name == '6dof':
            cur = p['current_velocity_ned'] if not p['current_from_force'] else [0.0, 0.0, 0.0]
            self.plant = SixDofPlant(
                self.vehicle,
                current_ned=cur,
                eta0=eta0,
                current_sigma=p['current_gm_sigma'],
                current_tau_s=p['current_gm_tau_s'],
                tether_ned=p['tether_force_ned'],
                tether_sigma=p['tether_gm_sigma_n'],
                tether_tau_s=p['tether_gm_tau_s'],
                seed=p['seed'],
                thruster_dynamics=p['thruster_dynamics'],
            )
            if p['current_from_force']:
                self.plant.set_current(p['current_force_ned'])
        else:
            self.plant = Paper4DofPlant(self.vehicle, p['current_force_ned'], eta0)
        self.sensors = SensorSuite(
            p['noise'], p['seed'], usbl_transceiver_ned=p['usbl_transceiver_ned']
        )
        self.faults = None  # FaultInjector; None = no fault configured (the unfaulted code)
        self._thrust_gain = None  # the gain last set on the plant
        self._health_sent = None  # the (effort, stuck) last published on thrusters/health
        self._set_faults(p['faults'])

        # counters / state (read by tests and diagnostics)
        self.k = 0  # frame index; t_k = k * dt_ns
        self.frames = 0  # frames published
        self.steps = 0  # RK4 steps taken
        self.timeouts = 0  # lockstep timeouts
        self.rejected_commands = 0  # malformed
        self.accepted_commands = 0
        self.stale_steps = 0  # steps integrated with zero thrust (stale / no command)
        self._cmd_u = None  # last good command
        self._cmd_ns = None  # its age reference (stamp, or arrival if in the future)
        self._acked = False
        self._ever_acked = False  # an ack came: the graph is warm (lockstep_first_timeout_s)
        self._started = False
        self._graph_ready_ns = None
        self._start_wall_ns = time.monotonic_ns()
        self._frame_wall_ns = 0
        self._anchor_wall_ns = 0
        self._anchor_sim_ns = 0

        self.pub_gt = self.create_publisher(Odometry, c.TOPIC_GROUND_TRUTH, c.QOS_TRUTH)
        self.pub_dvl, self.pub_usbl, self.pub_pressure, self.pub_compass = create_sensor_publishers(
            self
        )
        self.pub_clock = (
            self.create_publisher(ClockMsg, c.TOPIC_CLOCK, c.QOS_CLOCK)
            if p['publish_clock']
            else None
        )
        self.pub_applied = (
            self.create_publisher(JointState, c.TOPIC_THRUSTERS_APPLIED, c.QOS_COMMAND)
            if p['publish_applied_thrust']
            else None
        )
        self._applied_u = np.zeros(c.N_THRUSTERS)
        self.pub_health = self.create_publisher(JointState, c.TOPIC_THRUSTER_HEALTH, c.QOS_LATCHED)
        self.cmd_source = CommandSource(self, c.TOPIC_THRUSTER_CMD, p['command_source'])
        self.sub_cmd = self.create_subscription(
            JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND, raw=True
        )
        self._wall_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self.stamp_log = StampLog('sim_frame')
        self.timer = None
        self._make_timer()
        HealthPublisher(self, self._node_health)  # /diagnostics, 1 Hz of sim time

        if self.plant_name == '6dof':
            vc = self.plant.current_velocity_ned
            cur = f'current velocity NED [{vc[0]:.3f}, {vc[1]:.3f}, {vc[2]:.3f}] m/s'
        else:
            tc = self.plant.tau_c_ned
            cur = f'current NED [{tc[0]:.1f}, {tc[1]:.1f}, {tc[2]:.1f}, {tc[3]:.1f}]'
        self.get_logger().info(
            f'sim: plant {self.plant_name}, vehicle "{self.vehicle.name}" ({self.vehicle_path}), '
            f'noise profile "{p["noise"]}", seed {p["seed"]}, {cur}, dt {p["dt"]} s, lockstep '
            f'{p["lockstep"]}, '
            f'speed {p["speed"]}, initial pose {pose}, thruster commands from '
            f'{self.cmd_source.expected or "any publisher"}'
        )

    # ------------------------------------------------------------------------------------------
    @property
    def sim_time_ns(self) -> int:
        return self.k * self.dt_ns

    @property
    def started(self) -> bool:
        return self._started

    @property
    def foreign_commands(self) -> int:
        """thrusters/command messages ignored: not from ``command_source``."""
        return self.cmd_source.rejected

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
            for topic in (c.TOPIC_DVL, c.TOPIC_USBL, c.TOPIC_PRESSURE, c.TOPIC_COMPASS):
                if self.count_subscribers(topic) == 0:
                    missing.append(f'a {topic} subscriber')
            # the ack chain's own link (controller -> allocator): its first wrenches must not be
            # published before the allocator's reader is there (across processes)
            if (
                self.count_publishers(c.TOPIC_WRENCH) == 0
                or self.count_subscribers(c.TOPIC_WRENCH) == 0
            ):
                missing.append(f'a {c.TOPIC_WRENCH} publisher and subscriber')
        return missing

    def _make_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        period = TIMER_PERIOD_S if self.params['speed'] > 0 else TIMER_PERIOD_AFAP_S
        self.timer = self.create_timer(period, self._on_tick, clock=self._wall_clock)

    def _set_faults(self, specs):
        inj = FaultInjector.from_specs(list(specs), seed=self.params['seed'])
        if not inj.has_thruster_faults and self._thrust_gain is not None:
            self.plant.set_thrust_gain(None)  # no thruster fault left: the healthy plant
            self._thrust_gain = None
        if not inj.faults:
            self.faults = None if self.faults is None else inj.carry_state(self.faults)
            if self.faults is not None:
                self.get_logger().info('faults: none')
            return
        self.faults = inj.carry_state(self.faults)
        self.get_logger().warn('faults scheduled: ' + ', '.join(f.spec() for f in inj.faults))

    def _apply_thruster_faults(self, u):
        """Thrust gain on the plant (when it changes) and the stuck commands."""
        f = self.faults
        t = self.sim_time_ns
        gain = f.thrust_gain(t)
        if self._thrust_gain is None or not np.array_equal(gain, self._thrust_gain):
            self.plant.set_thrust_gain(gain)
            self._thrust_gain = gain
        return f.apply_command(t, u)

    def _publish_health(self):
        if self.faults is None or not self.params['publish_thruster_health']:
            return
        effort, stuck = self.faults.health(self.sim_time_ns)
        if self._health_sent is not None and (
            np.array_equal(effort, self._health_sent[0])
            and np.array_equal(stuck, self._health_sent[1])
        ):
            return
        msg = convert.thruster_health_to_msg(self.sim_time_ns / NS, effort, stuck)
        msg.header.stamp = convert.ns_to_stamp(self.sim_time_ns)
        self.pub_health.publish(msg)
        self._health_sent = (effort, stuck)
        self.get_logger().info(
            f'thrusters/health published: effort {np.round(effort, 3).tolist()}'
            + (f', stuck {np.round(stuck, 3).tolist()}' if np.any(stuck != 0.0) else '')
        )

    def _on_param(self, name, value):
        if name == 'faults':
            self._set_faults(value)
        elif name == 'current_force_ned':
            if self.plant_name == '6dof' and not self.params['current_from_force']:
                return
            self.plant.set_current(value)
            self.get_logger().info(f'current force NED set to {list(value)}')
        elif name == 'current_velocity_ned':
            if self.plant_name == '6dof' and not self.params['current_from_force']:
                self.plant.set_current_velocity(value)
                self.get_logger().info(f'current velocity NED set to {list(value)} m/s')
        elif name == 'tether_force_ned':
            if self.plant_name == '6dof':
                self.plant.set_tether(value)
        elif name in ('speed',):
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
            t, u, stamp_ns, _ = convert.thruster_command_from_cdr(data)
        except convert.MessageError as e:
            self.rejected_commands += 1
            self.get_logger().warning(
                f'rejected thruster command ({e}); keeping the last good one',
                throttle_duration_sec=1.0,
            )
            return
        self.accepted_commands += 1
        # the newest received command applies; its age counts from its stamp, or from its
        # arrival when the stamp lies in the future (a wrong clock must not keep it fresh forever)
        self._cmd_u = np.asarray(u, dtype=float)
        self._cmd_ns = min(stamp_ns, self.sim_time_ns)
        if self._started and stamp_ns >= self.sim_time_ns:
            self._acked = True
            self._ever_acked = True
            self._advance(time.monotonic_ns())

    def _on_tick(self):
        now = time.monotonic_ns()
        if self.params['paused']:
            return
        if not self._started:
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
            self._started = True
            self.get_logger().info(f'graph ready after {waited:.2f} s wall; simulation starts')
            self._reanchor(now)
            self._publish_frame(now)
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
        next_ns = self.sim_time_ns + self.frame_ns
        if allowed - next_ns > PACING_MAX_LAG_NS * max(speed, 1.0):
            self._reanchor(now_ns - int(self.frame_ns / speed))  # graph stalled: no burst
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
            for i in range(self.substeps):
                self._step()
                if i < self.substeps - 1:
                    self._publish_sensors()  # sensors due inside the frame, own stamps
            self._publish_frame(now_ns)

    def _current_command(self) -> np.ndarray:
        t = self.sim_time_ns
        if self._cmd_u is None or t - self._cmd_ns > self.params['command_timeout_s'] * NS:
            self.stale_steps += 1
            return np.zeros(c.N_THRUSTERS)
        return self._cmd_u

    def _turn_current(self):
        """current_turn_rate_deg_s: rotate the configured mean current to the sim time's angle."""
        rate = self.params['current_turn_rate_deg_s']
        if rate == 0.0:
            return
        a = math.radians(rate) * self.sim_time_ns / NS
        p = self.params
        if self.plant_name == '6dof' and not p['current_from_force']:
            self.plant.set_current_velocity(rotate_ne(p['current_velocity_ned'], a))
        else:
            self.plant.set_current(rotate_ne(p['current_force_ned'], a))

    def _step(self):
        if self.k % self.substeps == 0:
            self._turn_current()
        u = self._current_command()
        if self.faults is not None and self.faults.has_thruster_faults:
            u = self._apply_thruster_faults(u)
        self._applied_u = u
        self.plant.step(self.dt_ns / NS, u)
        self.steps += 1
        self.k += 1

    def _publish_frame(self, now_ns: int):
        """Ground truth and the due sensors at the frame time, then /clock (the frame tick)."""
        t_ns = self.sim_time_ns
        self.stamp_log.mark(t_ns)  # latency probe (scripts/bench_graph.py); off by default
        stamp = convert.ns_to_stamp(t_ns)
        if self.plant_name == '6dof':  # full attitude and the roll / pitch rates
            q, rates = self.plant.quaternion, self.plant.nu6[3:5]
        else:
            q = rates = None
        # published in its wire form (rov_msgs_py.cdr: no message objects per frame)
        self.pub_gt.publish(
            convert.odometry_to_cdr(t_ns, self.plant.eta, self.plant.nu, None, q, rates)
        )
        if self.pub_applied is not None:  # what the last frame integrated
            self.pub_applied.publish(
                convert.thruster_command_to_cdr(t_ns, self._applied_u, self.get_name())
            )
        self._publish_health()
        self._publish_sensors(frame=True)
        if self.pub_clock is not None:
            self.pub_clock.publish(ClockMsg(clock=stamp))
        self.frames += 1
        self._acked = False
        self._frame_wall_ns = now_ns

    def _publish_sensors(self, frame: bool = False):
        t_ns = self.sim_time_ns
        spoof = frame and self.faults is not None and self.faults.spoof_faults
        if t_ns < self.sensors.next_event_ns and not spoof:
            return
        eta, nu = self.plant.eta, self.plant.nu
        ms = self.sensors.sample(t_ns, eta, nu) if t_ns >= self.sensors.next_event_ns else []
        if self.faults is not None:
            ms = self.faults.apply_sensors(ms)
            if spoof:
                ms = ms + self.faults.spoof_fixes(t_ns, eta)
        if len(ms) > 1:  # in the order a filter fuses same-stamp measurements (contract)
            ms = sorted(ms, key=lambda m: _FUSION_RANK[m.name])
        for m in ms:
            t = m.t_ns / NS  # stamped at the measurement time (latency)
            stamp = convert.ns_to_stamp(m.t_ns)
            if m.name == 'usbl':
                msg = convert.usbl_to_msg(t, m.value, m.sigma[0], m.sigma[2])
                pub = self.pub_usbl
            elif m.name == 'dvl':
                msg = convert.dvl_to_msg(t, m.value, float(np.max(m.sigma)))
                pub = self.pub_dvl
            elif m.name == 'depth':
                msg = convert.pressure_to_msg(t, float(m.value[0]), float(m.sigma[0]))
                pub = self.pub_pressure
            else:
                msg = convert.compass_to_msg(t, float(m.value[0]), float(m.sigma[0]))
                pub = self.pub_compass
            msg.header.stamp = stamp
            pub.publish(msg)

    def _node_health(self):
        return sim_health(
            self._started,
            self.params['paused'],
            self.sim_time_ns / NS,
            self.frames,
            self.timeouts,
            self.rejected_commands,
            self.foreign_commands,
            self.stale_steps,
            0 if self.faults is None else len(self.faults.faults),
            self.plant_name,
        )

    def on_shutdown(self):
        self.stamp_log.flush()
        self.get_logger().info(
            f'sim: stopped at t = {self.sim_time_ns / NS:.2f} s after {self.steps} steps, '
            f'{self.timeouts} lockstep timeouts, {self.rejected_commands} rejected commands, '
            f'{self.foreign_commands} from foreign publishers ignored'
        )


def main(args=None):
    spin_node(SimNode, args=args)


if __name__ == '__main__':
    main()
