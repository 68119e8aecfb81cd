"""The operator console node: the suite's ROS interfaces <-> the web page (console_server.py).

It subscribes to what rovctl and the launcher's status lines read (``odometry/filtered``,
``dp/state``, ``/diagnostics``, ``sensors/usbl``, ``thrusters/command``, ``dp/enabled``,
``thrusters/enabled``, ``ground_truth/odometry`` when a sim runs, the net's topics: console_net)
and sends the page a state message (``console_state.ConsoleState.snapshot``) on the arrival of
an estimate, at most ``state_rate_hz``. The console's memory (``console_history.ConsoleMemory``:
the last 5 minutes of the vehicle at 5 Hz of sim time and the last 200 events) is kept whether
or not a page is open and sent to each page when it connects; events (mode, DP on / off,
thrusters armed / disarmed, alarms, setpoints, the page's commands and refusals, and the
warnings and errors that the nodes of the namespace log on ``/rosout``) go to the pages as they
happen.

Commands from the page (validated by ``commands.parse``, the checks of rovctl) are the same
service calls as rovctl's (``commands.request``), made asynchronously: the web thread queues
them; a 20 ms wall-clock timer of the node drains the queue on the executor thread (the
EventsExecutor has no guard conditions) and sends them, and the answer goes back to the page
(and to the event log) when the future completes. Nothing here blocks the executor, so the
console can share the suite's single-threaded executor (``scripts/run --console``).

Flying (docs/console.md): the mode and the survey are the controller's parameters (as
``rovctl mode`` / ``survey``); a go-to and a path set their speed parameter, then go out on
``dp/goto`` / ``dp/path`` and are answered by ``dp/state`` (the plan runs) or the controller's
``<what> refused: <reason>`` log; the keyboard jog is ``dp/cmd_vel`` and the gamepad ``joy``
(sensor_msgs/Joy, the stock joy node's layout), streams without an answer. Jog deadman: a jog
stream from the page that stops for JOG_DEADMAN_S (released keys, a lost focus, a closed page)
gets one zero velocity (the controller releases a silent stick after its own 0.5 s too). The
cage is the site file's (``site_file``), the one the controller's geofence reads; the active
plan (console_plan.PlanWatch) is read off dp/goto, dp/path and /parameter_events.

Parameters: ``port`` (8080; 0 = any free port), ``bind`` (127.0.0.1), ``token`` (needed for a
non-loopback bind; default from ROV_CONSOLE_TOKEN), ``state_rate_hz`` (25), ``site_file`` ('' =
the packaged config/site.yaml), ``command_timeout_s`` (5).

    ros2 run rov_bringup console_node --ros-args -r __ns:=/rov -p port:=8080
"""

import os
import queue
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry, Path
from rcl_interfaces.msg import Log, ParameterDescriptor, ParameterEvent
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64

from rov_bringup import commands
from rov_bringup.console_history import ConsoleMemory
from rov_bringup.console_net import NetView
from rov_bringup.console_plan import parameter_values
from rov_bringup.console_server import TOKEN_ENV, ConsoleServer
from rov_bringup.console_state import PROTOCOL_VERSION, ConsoleState, cage_json
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.site import load_site

PARAMS = (
    ('port', 8080, 'TCP port of the console web page (0 = any free port)'),
    ('bind', '127.0.0.1', 'bind address; anything but the loopback needs a token'),
    ('token', '', f'access token (?token=...); default from the environment {TOKEN_ENV}'),
    ('state_rate_hz', 25.0, 'state messages to the page per second (at most)'),
    ('site_file', '', "the site's net cage (rov_msgs_py/site.py; '' = config/site.yaml)"),
    ('command_timeout_s', 5.0, 'a command without an answer for this long (wall) fails'),
)


#: how often the executor thread takes the page's commands off the queue (wall s)
DRAIN_PERIOD_S = 0.02
#: /rosout (rcl_interfaces/Log): the nodes' log; the console keeps their warnings and errors
TOPIC_ROSOUT = '/rosout'
QOS_ROSOUT = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LOG_LEVELS = {Log.WARN: 'warn', Log.ERROR: 'error', Log.FATAL: 'error'}
#: a jog stream silent this long (wall s) gets one zero velocity (the page sends at 10 Hz)
JOG_DEADMAN_S = 0.3


class ConsoleNode(Node):
    def __init__(self, **kwargs):
        super().__init__('console', start_parameter_services=False, **kwargs)
        for name, default, desc in PARAMS:
            self.declare_parameter(name, default, ParameterDescriptor(description=desc))
        p = {name: self.get_parameter(name).value for name, _d, _s in PARAMS}
        self.params = p
        ns = self.get_namespace().rstrip('/')
        self.site = load_site(p['site_file'])  # ValueError with the reason: refused
        self.state = ConsoleState(self.site.cage, ekf_name=f'{ns}/{c.NODE_EKF}')
        self._controller_logger = f'{ns.lstrip("/").replace("/", ".")}.{c.NODE_CONTROLLER}'
        self.memory = ConsoleMemory(on_event=self._on_event)
        self._log_prefix = ns.lstrip('/').replace('/', '.') + '.'  # loggers of the namespace
        self._own_logger = self.get_logger().name
        self._period = 1.0 / max(float(p['state_rate_hz']), 0.1)
        self._last_sent = 0.0
        self._commands = queue.SimpleQueue()
        self._pending = []  # (deadline, future, cmd, reply)
        self._plans = []  # [deadline, cmd, reply]: a goto / path waiting for dp/state
        self._jog = None  # wall time of the last non-zero jog
        self._pubs = {}
        for kind, (typ, topic, qos) in commands.TOPICS.items():
            self._pubs[kind] = self.create_publisher(typ, topic, getattr(c, qos))
        self._srv_clients = {}
        for kind, (typ, name) in commands.SERVICES.items():
            self._srv_clients[kind] = self.create_client(typ, name, qos_profile=c.QOS_SERVICE)
        # the queue is drained on the executor thread (EventsExecutor: no guard conditions)
        self.create_timer(DRAIN_PERIOD_S, self._drain_commands, clock=_wall_clock())
        st = self.state
        self.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_odom, c.QOS_ODOM)
        self.create_subscription(Odometry, c.TOPIC_GROUND_TRUTH, st.on_truth, c.QOS_TRUTH)
        self.create_subscription(
            DiagnosticStatus, c.TOPIC_DP_STATE, self._watching(st.on_dp_state), c.QOS_LATCHED
        )
        self.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, st.on_diagnostics, c.QOS_DIAGNOSTICS
        )
        self.create_subscription(PoseWithCovarianceStamped, c.TOPIC_USBL, st.on_usbl, c.QOS_SENSOR)
        self.create_subscription(JointState, c.TOPIC_THRUSTER_CMD, st.on_thrusters, c.QOS_COMMAND)
        self.create_subscription(
            Bool, c.TOPIC_DP_ENABLED, self._watching(st.on_dp_enabled), c.QOS_LATCHED
        )
        self.create_subscription(
            Bool,
            c.TOPIC_THRUSTERS_ENABLED,
            self._watching(st.on_thrusters_enabled),
            c.QOS_LATCHED,
        )
        self.create_subscription(Log, TOPIC_ROSOUT, self._on_rosout, QOS_ROSOUT)
        self.net = NetView(self.site.cage.radius_m)  # the net (issue 28): console_net.py
        for typ, topic, cb, qos in (
            (Bool, c.TOPIC_NET_LOCKED, self.net.on_locked, c.QOS_LATCHED),
            (PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, self.net.on_relative, c.QOS_ODOM),
            (Float64, c.TOPIC_NET_COVERAGE_FRACTION, self.net.on_fraction, c.QOS_LATCHED),
            (OccupancyGrid, c.TOPIC_NET_COVERAGE, self._on_coverage, c.QOS_LATCHED),
        ):
            self.create_subscription(typ, topic, cb, qos)
        subscribe_plans(self, self.state.plans)
        self.create_timer(0.5, self._expire, clock=_wall_clock())
        token = p['token'] or os.environ.get(TOKEN_ENV) or None
        self.server = ConsoleServer(
            host=p['bind'],
            port=int(p['port']),
            token=token,
            on_command=self._on_command,
            hello=self._hello,
            history=self.memory.history_message,
            on_refused=self._on_refused,
        ).start()
        self.get_logger().info(f'operator console at {self.server.url}')

    # ------------------------------------------------------------------ to the page
    def _hello(self) -> dict:  # web thread: constant data only (the map: replaced, never changed)
        cov = self.net.map_message()
        return ({'coverage': cov} if cov else {}) | {
            'version': PROTOCOL_VERSION,
            'namespace': self.get_namespace(),
            'cage': cage_json(self.state.cage, self.site.path),
            'jog_deadman_s': JOG_DEADMAN_S,
            'thrusters': list(c.THRUSTER_NAMES),
            'state_rate_hz': 1.0 / self._period,
        }

    def _on_odom(self, m):
        t_rx = time.time()
        if not self.state.on_odometry(m):
            return
        self.memory.sample(self.state, t_rx)  # 5 Hz of sim time, with or without a page
        if self.server.n_clients == 0:
            return
        if t_rx - self._last_sent < self._period * 0.9:
            return
        self._last_sent = t_rx
        snap, net = self.state.snapshot(t_rx), self.net.snapshot()
        if net is not None:
            snap['net'] = net
        self.server.publish(snap)

    def _on_coverage(self, m):  # a new map goes to the pages in order (never replaced)
        if self.net.on_coverage(m):
            self.server.publish_ordered(self.net.map_message())

    def _watching(self, callback):  # an input whose changes are events
        def cb(m):
            callback(m)
            self.memory.observe(self.state, time.time(), with_alarms=False)
            st = self.state.dp_state
            for entry in [e for e in self._plans if commands.plan_accepted(e[1], st)]:
                self._plans.remove(entry)
                entry[2](True, f'{entry[1].kind} accepted')

        return cb

    def _on_event(self, ev):  # executor or web thread
        server = getattr(self, 'server', None)
        if server is not None:
            server.publish_event(ev)

    def _sim_t(self):
        return self.state.est[0] if self.state.est else None

    def _on_rosout(self, m):
        level = LOG_LEVELS.get(m.level)
        if level is None or m.name == self._own_logger:
            return
        if m.name == self._controller_logger:  # '<what> refused: <reason>' of a plan sent
            for entry in [e for e in self._plans if f'{e[1].kind} refused: ' in m.msg]:
                self._plans.remove(entry)
                entry[2](False, m.msg[m.msg.index(f'{entry[1].kind} refused: ') :])
        if not m.name.startswith(self._log_prefix):
            return
        self.memory.log_message(m.name[len(self._log_prefix) :], level, m.msg, self._sim_t())

    def _on_refused(self, what, why):  # web thread: refused before any request
        self.memory.command(what, False, why, self._sim_t())

    # ------------------------------------------------------------------ from the page
    def _on_command(self, cmd, reply):  # web thread: queue (drained by the executor's timer)
        self._commands.put((cmd, reply))

    def _drain_commands(self):  # executor thread
        if self._jog is not None and time.monotonic() - self._jog > JOG_DEADMAN_S:
            self._stream(commands.Command('jog', velocity=(0.0,) * 4))  # deadman: stop
            self.memory.command('jog', True, 'stopped: no key from the page', self._sim_t())
        while True:
            try:
                cmd, reply = self._commands.get_nowait()
            except queue.Empty:
                return
            if cmd.kind in commands.STREAM_KINDS:
                self._stream(cmd)
                continue
            reply = self._logged(cmd, reply)
            self.get_logger().info(f'console: {cmd.describe()}')
            if cmd.kind in commands.PLAN_KINDS:
                publish = self._publisher_of(cmd, reply)
                if cmd.params:  # the speed first, then the plan
                    self._call(commands.Command('params', params=cmd.params), reply, publish)
                else:
                    publish()
                continue
            self._call(cmd, reply)

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _stream(self, cmd):  # dp/cmd_vel, joy: as they come, no answer
        self._pubs[cmd.kind].publish(commands.topic_message(cmd, self._now()))
        if cmd.kind == 'jog':
            self._jog = time.monotonic() if any(cmd.velocity) else None

    def _publisher_of(self, cmd, reply):
        def publish():
            deadline = time.monotonic() + float(self.params['command_timeout_s'])
            self._plans.append([deadline, cmd, reply])
            self._pubs[cmd.kind].publish(commands.topic_message(cmd, self._now()))

        return publish

    def _call(self, cmd, reply, then=None):  # a service request; then(): instead of the reply
        cli = self._srv_clients[cmd.kind]
        if not cli.service_is_ready():
            reply(False, f'service {cli.srv_name} not available')
            return
        fut = cli.call_async(commands.request(cmd))
        deadline = time.monotonic() + float(self.params['command_timeout_s'])
        entry = [deadline, fut, cmd, reply, then]
        self._pending.append(entry)
        fut.add_done_callback(lambda f, e=entry: self._done(e))

    def _logged(self, cmd, reply):  # the answer to a command goes to the event log too
        def logged(ok, msg):
            self.memory.command(cmd.describe(), ok, msg, self._sim_t())
            reply(ok, msg)

        return logged

    def _done(self, entry):
        if entry in self._pending:
            self._pending.remove(entry)
        _dl, fut, cmd, reply, then = entry
        try:
            ok, msg = commands.outcome(cmd, fut.result())
        except Exception as err:  # noqa: BLE001 - the page gets the reason
            ok, msg = False, f'{cmd.describe()} failed: {err}'
        if not ok:
            self.get_logger().warn(f'console: {cmd.describe()}: {msg}')
        if ok and then is not None:
            then()
        else:
            reply(ok, msg)

    def _expire(self):
        now = time.monotonic()
        for entry in [e for e in self._pending if e[0] < now]:
            self._pending.remove(entry)
            _dl, fut, cmd, reply, _then = entry
            fut.cancel()
            reply(False, f'no answer from {self._srv_clients[cmd.kind].srv_name}')
        for entry in [e for e in self._plans if e[0] < now]:
            self._plans.remove(entry)
            entry[2](False, f'no answer to {entry[1].kind}: dp/state did not show it running')

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def subscribe_plans(node, plans):
    """What is sent to the controller, by anybody (console_plan.PlanWatch): dp/goto, dp/path
    and its parameters on /parameter_events (a message the controller cannot read is left out:
    it refuses it with the reason)."""

    def reading(conv, add):
        def cb(m):
            try:
                add(conv(m))
            except cv.MessageError:
                pass

        return cb

    node.create_subscription(
        PoseStamped, c.TOPIC_GOTO, reading(cv.setpoint_from_msg, plans.on_goto), c.QOS_COMMAND
    )
    node.create_subscription(
        Path, c.TOPIC_PATH, reading(cv.path_from_msg, plans.on_path), c.QOS_COMMAND
    )
    node.create_subscription(
        ParameterEvent,
        '/parameter_events',
        lambda m: plans.on_parameters(m.node, parameter_values(m)),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
    )


def _wall_clock():
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def main(args=None):
    from rov_msgs_py.node_utils import spin_node

    spin_node(ConsoleNode, args=args)
