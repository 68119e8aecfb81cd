"""Live view in Foxglove: a Foxglove WebSocket server (foxglove-sdk, subprotocol
``foxglove.sdk.v1``) with every topic of the suite and a 3D scene.

Every topic in the graph (``/rosout`` and ``/parameter_events`` aside) is advertised as a
channel of encoding ``cdr`` with its ``ros2msg`` schema (``rov_msgs_py.msgdefs``, the message
definition as rosbag2 writes it); new topics are picked up every ``discovery_period_s``. The ROS
subscription of a channel is a raw one (``raw=True``: the CDR bytes are forwarded untouched) and
exists only while a Foxglove client is subscribed to it, so the server costs the suite nothing
while nobody watches (the server thread's subscribe / unsubscribe callbacks are queued and
applied on the executor thread by a 20 ms wall-clock timer). Its QoS matches the publishers':
best effort if any publisher is, transient local if all are (latched state arrives at once).

The scene (``<ns>/scene``, foxglove.SceneUpdate, and ``<ns>/scene_tf``, the z-up display frame
``world``) is built by ``foxglove_scene.py`` from the estimate, ground truth, dp/state and the
USBL fixes at ``scene_rate_hz`` (wall). Message log times are the node's clock (sim time in the
simulated suite).

Parameters: ``port`` (8765; 0 = any), ``bind`` (127.0.0.1), ``scene_rate_hz`` (10),
``discovery_period_s`` (1), ``site_file`` ('' = the packaged config/site.yaml: the net cage the
controller's geofence reads). The scene has the cage (net and the margin's ring), the active
plan (goto goal, path or survey, read off dp/goto, dp/path and /parameter_events as the
console does) and the stop point (the setpoint DP holds in station); with the forward DVL the
net plane (net/relative, net/locked) and the coverage band (net/coverage; foxglove_scene).

    ros2 run rov_bringup foxglove_node --ros-args -r __ns:=/rov -p port:=8765
"""

import importlib
import queue
from collections import deque

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

from rov_bringup.console_net import NetView
from rov_bringup.console_node import subscribe_plans
from rov_bringup.console_state import ConsoleState
from rov_msgs_py import contract as c
from rov_msgs_py import msgdefs
from rov_msgs_py.site import load_site

HIDDEN = {'/rosout', '/parameter_events'}

PARAMS = (
    ('port', 8765, 'TCP port of the Foxglove WebSocket server (0 = any free port)'),
    ('bind', '127.0.0.1', 'bind address of the server'),
    ('scene_rate_hz', 10.0, '3D scene updates per second (wall)'),
    ('discovery_period_s', 1.0, 'look for new topics this often (wall s)'),
    ('site_file', '', "the site's net cage (rov_msgs_py/site.py; '' = config/site.yaml)"),
)


def message_class(type_name: str):
    pkg, name = msgdefs.split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


class _Listener:
    """foxglove ServerListener: subscribe / unsubscribe on the server's thread -> the queue."""

    def __init__(self, node):
        self.node = node

    def on_subscribe(self, client, channel):
        self.node._events.put(('sub', channel.topic))

    def on_unsubscribe(self, client, channel):
        self.node._events.put(('unsub', channel.topic))


class FoxgloveNode(Node):
    def __init__(self, **kwargs):
        super().__init__('foxglove', start_parameter_services=False, **kwargs)
        import foxglove

        from rov_bringup import foxglove_scene

        self._scene = foxglove_scene
        for name, default, desc in PARAMS:
            self.declare_parameter(name, default, ParameterDescriptor(description=desc))
        p = {name: self.get_parameter(name).value for name, _d, _s in PARAMS}
        self.params = p
        ns = self.get_namespace().rstrip('/')
        self.ns = ns
        self.state = ConsoleState(load_site(p['site_file']).cage, ekf_name=f'{ns}/{c.NODE_EKF}')
        self.track = deque(maxlen=1200)
        self._last_track_t = -1.0
        self._events = queue.SimpleQueue()
        self.ctx = foxglove.Context()
        self.channels = {}  # topic -> (foxglove Channel, message class)
        self.subs = {}  # topic -> rclpy subscription (raw)
        self.n_clients = {}  # topic -> subscribed clients
        self.forwarded = 0
        self.server = foxglove.start_server(
            name=f'rov-dp {ns or "/"}',
            host=p['bind'],
            port=int(p['port']),
            server_listener=_Listener(self),
            context=self.ctx,
        )
        self.port = self.server.port
        self.scene_channel = foxglove.channels.SceneUpdateChannel(f'{ns}/scene', context=self.ctx)
        self.tf_channel = foxglove.channels.FrameTransformsChannel(
            f'{ns}/scene_tf', context=self.ctx
        )
        st = self.state
        self.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_odom, c.QOS_ODOM)
        self.create_subscription(Odometry, c.TOPIC_GROUND_TRUTH, st.on_truth, c.QOS_TRUTH)
        self.create_subscription(DiagnosticStatus, c.TOPIC_DP_STATE, st.on_dp_state, c.QOS_LATCHED)
        self.create_subscription(PoseWithCovarianceStamped, c.TOPIC_USBL, st.on_usbl, c.QOS_SENSOR)
        subscribe_plans(self, st.plans)
        # the forward DVL's beams (issue 28; no messages without it)
        from sensor_msgs.msg import Range

        from rov_bringup.foxglove_net import BeamView

        self.beams = bv = BeamView()
        for topic in c.DVL_FORWARD_RANGE_TOPICS:
            self.create_subscription(Range, topic, bv.on_range, c.QOS_SENSOR)
        self.net = NetView(st.cage.radius_m)  # the fitted net plane, the coverage
        self._cov_seq = 0
        for typ, topic, cb, qos in (
            (Bool, c.TOPIC_NET_LOCKED, self.net.on_locked, c.QOS_LATCHED),
            (PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, self.net.on_relative, c.QOS_ODOM),
            (OccupancyGrid, c.TOPIC_NET_COVERAGE, self.net.on_coverage, c.QOS_LATCHED),
        ):
            self.create_subscription(typ, topic, cb, qos)
        steady = _steady_clock()
        # the server thread's events are applied on the executor thread by a 20 ms wall timer
        # (the EventsExecutor has no guard conditions)
        self.create_timer(0.02, self._apply_events, clock=steady)
        self.create_timer(float(p['discovery_period_s']), self.discover, clock=steady)
        self.create_timer(
            1.0 / max(float(p['scene_rate_hz']), 0.1), self._publish_scene, clock=steady
        )
        self.discover()
        self.get_logger().info(
            f'Foxglove WebSocket server at ws://{p["bind"]}:{self.port} '
            '(Foxglove: Open connection -> Foxglove WebSocket)'
        )

    # ------------------------------------------------------------------ channels
    def discover(self):
        """Advertise a channel for every topic of the graph not seen yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in HIDDEN or topic in self.channels or len(types) != 1:
                continue
            try:
                cls = message_class(types[0])
                text = msgdefs.message_definition(types[0])
            except (ImportError, AttributeError, msgdefs.MsgDefError) as err:
                self.get_logger().warn(f'foxglove: {topic} ({types[0]}) not bridged: {err}')
                self.channels[topic] = None
                continue
            import foxglove

            schema = foxglove.Schema(
                name=msgdefs.schema_name(types[0]), encoding='ros2msg', data=text.encode()
            )
            ch = foxglove.Channel(topic, schema=schema, message_encoding='cdr', context=self.ctx)
            self.channels[topic] = (ch, cls)

    def _qos(self, topic: str) -> QoSProfile:
        infos = self.get_publishers_info_by_topic(topic)
        best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
        latched = bool(infos) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos
        )
        return QoSProfile(
            depth=10 if not latched else 1,
            reliability=ReliabilityPolicy.BEST_EFFORT
            if best_effort
            else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def _apply_events(self):  # executor thread
        while True:
            try:
                kind, topic = self._events.get_nowait()
            except queue.Empty:
                return
            entry = self.channels.get(topic)
            if entry is None:
                continue
            n = self.n_clients.get(topic, 0) + (1 if kind == 'sub' else -1)
            self.n_clients[topic] = max(n, 0)
            if n > 0 and topic not in self.subs:
                ch, cls = entry
                self.subs[topic] = self.create_subscription(
                    cls,
                    topic,
                    lambda data, ch=ch: self._forward(ch, data),
                    self._qos(topic),
                    raw=True,
                )
            elif n <= 0 and topic in self.subs:
                self.destroy_subscription(self.subs.pop(topic))

    def _forward(self, ch, data: bytes):
        ch.log(data, log_time=self._now_ns())
        self.forwarded += 1

    def _now_ns(self) -> int:
        return max(int(self.get_clock().now().nanoseconds), 0)

    # ------------------------------------------------------------------ scene
    def _on_odom(self, m):
        if self.state.on_odometry(m):
            t, eta, _P = self.state.est
            if t - self._last_track_t >= 0.5:
                self._last_track_t = t
                self.track.append((float(eta[0]), float(eta[1]), float(eta[2])))

    def _publish_scene(self):
        if not (self.scene_channel.has_sinks() or self.tf_channel.has_sinks()):
            return
        t_ns = self._now_ns()
        t = t_ns * 1e-9
        self.tf_channel.log(self._scene.frame_transforms(t), log_time=t_ns)
        est = self.state.est
        extra = self.beams.entities(None if est is None else est[1], t)
        extra += self._scene.net_entities(self.net, self.state, t)
        if self.net.seq != self._cov_seq:  # a new coverage map: its band (kept until replaced)
            self._cov_seq = self.net.seq
            extra.append(self._scene.coverage_entity(self.net, self.state.cage, t))
        self.scene_channel.log(
            self._scene.scene_update(self.state, list(self.track), t, extra), log_time=t_ns
        )

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def _steady_clock():
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)


def main(args=None):
    from rov_msgs_py.node_utils import spin_node

    spin_node(FoxgloveNode, args=args)
