"""The operator console node: the suite's ROS interfaces <-> the web page (console_server.py).

It subscribes to what rovctl and the launcher's status lines read (``odometry/filtered``,
``dp/state``, ``/diagnostics``, ``sensors/usbl``, ``thrusters/command``, ``dp/enabled``,
``thrusters/enabled``, and ``ground_truth/odometry`` when a sim runs) and sends the page a state
message (``console_state.ConsoleState.snapshot``) on the arrival of an estimate, at most
``state_rate_hz``. The console's memory (``console_history.ConsoleMemory``: the last 5 minutes of
the vehicle at 5 Hz of sim time and the last 200 events) is kept whether or not a page is open
and sent to each page when it connects; events (mode, DP on / off, thrusters armed / disarmed,
alarms, setpoints, the page's commands and refusals, and the warnings and errors that the nodes
of the namespace log on ``/rosout``) go to the pages as they happen.

Commands from the page (validated by ``commands.parse``, the checks of rovctl) are the same
service calls as rovctl's (``commands.request``), made asynchronously: the web thread queues
them; a 20 ms wall-clock timer of the node drains the queue on the executor thread (the
EventsExecutor has no guard conditions) and sends them, and the answer goes back to the page
(and to the event log) when the future completes. Nothing here blocks the executor, so the
console can share the suite's single-threaded executor (``scripts/run --console``).

Parameters: ``port`` (8080; 0 = any free port), ``bind`` (127.0.0.1), ``token`` (needed for a
non-loopback bind; default from ROV_CONSOLE_TOKEN), ``state_rate_hz`` (25), ``cage_radius_m``
(25), ``cage_depth_m`` (20), ``command_timeout_s`` (5).

    ros2 run rov_bringup console_node --ros-args -r __ns:=/rov -p port:=8080
"""

import os
import queue
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from rov_bringup import commands
from rov_bringup.console_history import ConsoleMemory
from rov_bringup.console_server import TOKEN_ENV, ConsoleServer
from rov_bringup.console_state import PROTOCOL_VERSION, Cage, ConsoleState
from rov_msgs_py import contract as c

PARAMS = (
    ('port', 8080, 'TCP port of the console web page (0 = any free port)'),
    ('bind', '127.0.0.1', 'bind address; anything but the loopback needs a token'),
    ('token', '', f'access token (?token=...); default from the environment {TOKEN_ENV}'),
    ('state_rate_hz', 25.0, 'state messages to the page per second (at most)'),
    ('cage_radius_m', 25.0, 'net cage radius (m) around the map_ned origin'),
    ('cage_depth_m', 20.0, 'net cage depth (m)'),
    ('command_timeout_s', 5.0, 'a command without an answer for this long (wall) fails'),
)


#: how often the executor thread takes the page's commands off the queue (wall s)
DRAIN_PERIOD_S = 0.02
#: /rosout (rcl_interfaces/Log): the nodes' log; the console keeps their warnings and errors
TOPIC_ROSOUT = '/rosout'
QOS_ROSOUT = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LOG_LEVELS = {Log.WARN: 'warn', Log.ERROR: 'error', Log.FATAL: 'error'}


class ConsoleNode(Node):
    def __init__(self, **kwargs):
        super().__init__('console', start_parameter_services=False, **kwargs)
        for name, default, desc in PARAMS:
            self.declare_parameter(name, default, ParameterDescriptor(description=desc))
        p = {name: self.get_parameter(name).value for name, _d, _s in PARAMS}
        self.params = p
        ns = self.get_namespace().rstrip('/')
        self.state = ConsoleState(
            Cage(radius_m=float(p['cage_radius_m']), depth_m=float(p['cage_depth_m'])),
            ekf_name=f'{ns}/{c.NODE_EKF}',
        )
        self.memory = ConsoleMemory(on_event=self._on_event)
        self._log_prefix = ns.lstrip('/').replace('/', '.') + '.'  # loggers of the namespace
        self._own_logger = self.get_logger().name
        self._period = 1.0 / max(float(p['state_rate_hz']), 0.1)
        self._last_sent = 0.0
        self._commands = queue.SimpleQueue()
        self._pending = []  # (deadline, future, cmd, reply)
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
    def _hello(self) -> dict:  # web thread: constant data only
        return {
            'version': PROTOCOL_VERSION,
            'namespace': self.get_namespace(),
            'cage': self.state.cage.to_json(),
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
        self.server.publish(self.state.snapshot(t_rx))

    def _watching(self, callback):  # an input whose changes are events
        def cb(m):
            callback(m)
            self.memory.observe(self.state, time.time(), with_alarms=False)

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
        if not m.name.startswith(self._log_prefix):
            return
        self.memory.log_message(m.name[len(self._log_prefix) :], level, m.msg, self._sim_t())

    def _on_refused(self, what, why):  # web thread: refused before any request
        self.memory.command(what, False, why, self._sim_t())

    # ------------------------------------------------------------------ from the page
    def _on_command(self, cmd, reply):  # web thread: queue (drained by the executor's timer)
        self._commands.put((cmd, reply))

    def _drain_commands(self):  # executor thread
        while True:
            try:
                cmd, reply = self._commands.get_nowait()
            except queue.Empty:
                return
            cli = self._srv_clients[cmd.kind]
            reply = self._logged(cmd, reply)
            if not cli.service_is_ready():
                reply(False, f'service {cli.srv_name} not available')
                continue
            fut = cli.call_async(commands.request(cmd))
            deadline = time.monotonic() + float(self.params['command_timeout_s'])
            entry = [deadline, fut, cmd, reply]
            self._pending.append(entry)
            fut.add_done_callback(lambda f, e=entry: self._done(e))
            self.get_logger().info(f'console: {cmd.describe()}')

    def _logged(self, cmd, reply):  # the answer to a command goes to the event log too
        def logged(ok, msg):
            self.memory.command(cmd.describe(), ok, msg, self._sim_t())
            reply(ok, msg)

        return logged

    def _done(self, entry):
        if entry in self._pending:
            self._pending.remove(entry)
        _dl, fut, cmd, reply = entry
        try:
            ok, msg = commands.outcome(cmd, fut.result())
        except Exception as err:  # noqa: BLE001 - the page gets the reason
            ok, msg = False, f'{cmd.describe()} failed: {err}'
        if not ok:
            self.get_logger().warn(f'console: {cmd.describe()}: {msg}')
        reply(ok, msg)

    def _expire(self):
        now = time.monotonic()
        for entry in [e for e in self._pending if e[0] < now]:
            self._pending.remove(entry)
            _dl, fut, cmd, reply = entry
            fut.cancel()
            reply(False, f'no answer from {self._srv_clients[cmd.kind].srv_name}')

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def _wall_clock():
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def main(args=None):
    from rov_msgs_py.node_utils import spin_node

    spin_node(ConsoleNode, args=args)
