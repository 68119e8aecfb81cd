"""Recorder node: every topic of the suite into an MCAP file, as rosbag2 records it.

ROS I/O only; the file format (definitions, channels, the writer thread and its bounded queue)
and the receive-order / sim-time mapping live in `mcap_record.py`. The node discovers the
topics of its namespace plus ``/clock``, ``/diagnostics`` and ``/rosout`` (the nodes' log
records, ``rcl_interfaces/msg/Log``; ``include_rosout: false`` leaves it out) from the graph
(every ``discovery_period_s`` of wall time, and whenever :meth:`discover` is called) and
subscribes to each with a *raw* subscription, depth
``QOS_RECORD`` and the reliability / durability its publishers offer (reliable only if every
publisher is, transient local only if every publisher is: what rosbag2 does).

The subscriptions are not on any executor: a taker thread takes the serialized CDR bytes from
all of them every ``poll_period_s`` (nothing is deserialized, no callback runs on the control
loop's executor), puts the batch in receive order (the middleware's receive timestamps) and
pushes it into the writer's bounded queue, which the same thread then writes (one thread
woken per batch: each wake-up takes the GIL from the loop, and on a loaded machine waiting for
the woken thread to be scheduled costs the loop more than its work); a full queue drops and
counts (``dropped``), and a
gap in a single-publisher topic's publication sequence numbers (the subscription's history
overran) is counted as ``lost``.

Times: ``log_time`` is the receive time: with ``log_time: clock`` (the default in a simulated
run, ``use_sim_time`` true) the sim time of the receipt, i.e. the newest ``/clock`` received
before the message (what a node's clock showed when it got it), so that a recording lines up
with the stamps and the --report; with ``receive`` (the default on system time, the vehicle)
the system receive time, as rosbag2. ``publish_time`` is the header stamp when the type starts
with one, else ``log_time``. ``/rosout``: a Log's ``stamp`` is the system time of the log call
(rcutils, whatever ``use_sim_time``), so with ``log_time: clock`` its publish_time is the log
time (the file keeps one time basis; the system time stays in the message).

``/rosout`` and the recorder's own log: the recorder logs at start (one line), when a topic
cannot be recorded (once per topic) and at shutdown, never per message or batch, so recording
its own records feeds nothing back (tests/graph/test_recording.py counts them).

Diagnostics: one ``DiagnosticStatus`` named ``<namespace>/recorder`` on ``/diagnostics`` every
``diagnostics_period_s`` (wall): received, written, dropped and lost (WARN when > 0), queue
depth and high-water mark, topics, bytes.

    ros2 run rov_bringup recorder_node --ros-args -r __ns:=/rov -p output:=run.mcap
"""

import importlib
import json
import os
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.type_support import check_is_valid_msg_type

from rov_bringup import mcap_record
from rov_msgs_py import contract as c
from rov_msgs_py.node_utils import LeanNode, Param, ParamSet

#: topics a simulated run must have before the launcher releases the sim (``ready()``)
SIM_REQUIRED = (
    c.TOPIC_CLOCK,
    c.TOPIC_GROUND_TRUTH,
    c.TOPIC_ODOM_FILTERED,
    c.TOPIC_WRENCH,
    c.TOPIC_THRUSTER_CMD,
    c.TOPIC_DP_STATE,
    c.TOPIC_DP_ESTIMATES,
)


#: the nodes' log records (rcl_interfaces/msg/Log), recorded unless ``include_rosout`` is false
TOPIC_ROSOUT = '/rosout'
#: types whose first-field stamp is system time even in a simulated run (rcutils' log stamp)
SYSTEM_STAMPED = ('rcl_interfaces/msg/Log',)


def message_class(type_name: str):
    """'nav_msgs/msg/Odometry' -> the generated Python class."""
    pkg, ns, name = mcap_record.split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def _policy_name(p) -> str:
    return p.name.lower()


SPECS = [
    Param('output', '', "MCAP file ('' = rov_<date>_<time>.mcap)", read_only=True),
    Param(
        'compression',
        'zstd',
        'chunk compression',
        choices=('zstd', 'lz4', 'none'),
        read_only=True,
    ),
    Param(
        'queue_size',
        20000,
        'messages waiting for the writer thread; beyond: dropped, counted',
        lo=1,
        hi=10_000_000,
        read_only=True,
    ),
    Param(
        'chunk_size',
        1 << 20,
        'MCAP chunk size (bytes)',
        lo=1024,
        hi=1 << 30,
        read_only=True,
    ),
    Param(
        'include_rosout',
        True,
        "record /rosout (rcl_interfaces/msg/Log: every node's log records)",
        read_only=True,
    ),
    Param(
        'log_time',
        'auto',
        'log time: clock (the /clock at receipt: sim time), receive (system '
        'receive time, as rosbag2), auto (clock with use_sim_time, else receive)',
        choices=('auto', 'clock', 'receive'),
        read_only=True,
    ),
    Param(
        'poll_period_s',
        0.25,
        'wall s between two takes of the subscriptions by the taker thread',
        lo=0.001,
        hi=1.0,
        read_only=True,
    ),
    Param(
        'discovery_period_s',
        1.0,
        'wall s between topic discoveries',
        lo=0.05,
        hi=60.0,
        read_only=True,
    ),
    Param(
        'diagnostics_period_s',
        1.0,
        'wall s between the recorder diagnostics',
        lo=0.1,
        hi=60.0,
        read_only=True,
    ),
]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, []


class RecorderNode(LeanNode):
    def __init__(self, output: str = None, run: dict = None, **kwargs):
        """``output`` overrides the parameter; ``run``: facts of the run for the analysis
        (scenario, metrics_from_s, ...), written as the MCAP metadata ``rov_dp_run`` (JSON
        values)."""
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(c.NODE_RECORDER, **kwargs)
        self.params = ParamSet(self, SPECS)
        mode = self.params['log_time']
        if mode == 'auto':
            mode = 'clock' if self.get_parameter('use_sim_time').value else 'receive'
        self.log_time = mode
        # the node's own clock is not used (log times come from the received /clock), so it
        # needs no /clock subscription on the executor
        self.set_parameters([Parameter('use_sim_time', value=False)])
        path = output or self.params['output'] or time.strftime('rov_%Y%m%d_%H%M%S.mcap')
        self.path = os.path.abspath(path)
        ns = self.get_namespace()
        self._prefix = ns.rstrip('/') + '/'
        self._extra = {c.TOPIC_CLOCK, c.TOPIC_DIAGNOSTICS} | (
            {TOPIC_ROSOUT} if self.params['include_rosout'] else set()
        )
        self._defs = {}
        self.subs = {}  # topic -> (channel, raw subscription handle, type) or None
        self._takes = ()  # what the taker thread takes from (replaced, never mutated)
        self.rec = mcap_record.McapRecorder(
            self.path,
            queue_size=self.params['queue_size'],
            compression=self.params['compression'],
            chunk_size=self.params['chunk_size'],
            threaded=False,  # the taker thread writes: one thread to wake per batch
            metadata={
                'rov_dp': dict(
                    namespace=ns,
                    log_time='sim time of the receipt (newest /clock received before it)'
                    if mode == 'clock'
                    else 'system receive time',
                    publish_time='header stamp, else log_time',
                    recorder='rov_bringup.recorder_node',
                ),
                **({'rov_dp_run': {k: json.dumps(v) for k, v in run.items()}} if run else {}),
            },
        )
        self.order = mcap_record.ReceiveOrder()
        self._diag_pub = self.create_publisher(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, c.QOS_DIAGNOSTICS
        )
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.params['discovery_period_s'], self.discover, clock=wall)
        self.create_timer(self.params['diagnostics_period_s'], self.publish_diagnostics, clock=wall)
        self.taker_cpu_s = 0.0  # CPU time of the taker thread (time.thread_time)
        self.diagnostics_published = 0
        self._stop = threading.Event()
        self._taker = threading.Thread(target=self._take_loop, name='mcap-take', daemon=True)
        self.discover()
        self._taker.start()
        self.get_logger().info(
            f'recording to {self.path} ({self.params["compression"]}, log time {mode})'
        )

    # ---------------------------------------------------------------- discovery
    def _wanted(self, topic: str) -> bool:
        return topic.startswith(self._prefix) or topic in self._extra

    def _qos(self, topic: str):
        infos = self.get_publishers_info_by_topic(topic)
        rel = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        tl = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        offered = [
            dict(
                history=_policy_name(i.qos_profile.history),
                depth=i.qos_profile.depth,
                reliability=_policy_name(i.qos_profile.reliability),
                durability=_policy_name(i.qos_profile.durability),
                liveliness=_policy_name(i.qos_profile.liveliness),
            )
            for i in infos
        ]
        q = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=c.QOS_SPECS['QOS_RECORD'][0],
            reliability=ReliabilityPolicy.RELIABLE if rel else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if tl else DurabilityPolicy.VOLATILE,
        )
        return q, offered, len(infos)

    def discover(self) -> int:
        """Subscribe to every wanted topic that has a publisher and no subscription yet;
        returns how many were added."""
        added = []
        # a second publisher interleaves its sequence numbers: no gap counting on that topic
        for topic, sub in self.subs.items():
            if sub is not None and sub[0] in self.order.single_publisher:
                if self.count_publishers(topic) > 1:
                    self.order.single_publisher.discard(sub[0])
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not self._wanted(topic) or len(types) != 1:
                continue
            q, offered, n_pub = self._qos(topic)
            if not n_pub:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                if type_name not in self._defs:
                    self._defs[type_name] = mcap_record.full_definition(type_name)
            except (ImportError, AttributeError, LookupError, ValueError) as e:
                self.get_logger().warn(f'{topic} ({type_name}) not recorded: {e}')
                self.subs[topic] = None
                continue
            meta = {
                'offered_qos_profiles': mcap_record.qos_yaml(offered),
                'topic_type_hash': mcap_record.type_hash(type_name),
            }
            stamped = False if type_name in SYSTEM_STAMPED and self.log_time == 'clock' else None
            cid = self.rec.add_channel(topic, type_name, self._defs[type_name], meta, stamped)
            check_is_valid_msg_type(cls)  # imports the type support (as create_subscription)
            with self.handle:
                h = _rclpy.Subscription(self.handle, cls, topic, q.get_c_qos_profile())
            if topic == c.TOPIC_CLOCK and self.log_time == 'clock':
                self.order.clock_channel = cid
            if n_pub == 1 and topic != c.TOPIC_DIAGNOSTICS:
                self.order.single_publisher.add(cid)
            self.subs[topic] = (cid, h, cls)
            added.append((cid, h, cls))
        if added:
            self._takes = self._takes + tuple(added)
        return len(added)

    def topics(self):
        return sorted(t for t, s in self.subs.items() if s is not None)

    def ready(self, required=SIM_REQUIRED) -> bool:
        """Discover, then True when every ``required`` topic (contract names, relative ones in
        the namespace) is subscribed."""
        self.discover()
        want = {t if t.startswith('/') else self._prefix + t for t in required}
        return want <= set(self.topics())

    # ---------------------------------------------------------------- taker thread
    def _take_all(self):
        horizon = time.time_ns()
        items = []
        for cid, h, cls in self._takes:
            while True:
                r = h.take_message(cls, True)
                if r is None:
                    break
                data, info = r
                items.append(
                    (info['received_timestamp'], cid, data, info['publication_sequence_number'])
                )
        return items, horizon

    def _take_loop(self):
        period = self.params['poll_period_s']
        push = self.rec.push
        while not self._stop.wait(period):
            items, horizon = self._take_all()
            batch = self.order.feed(items, horizon)
            for log_t, cid, data in batch:
                push(cid, log_t, data)
            if batch and not self.rec.closed:
                self.rec.write_queued()
            self.taker_cpu_s = time.thread_time()

    # ---------------------------------------------------------------- diagnostics
    def stats(self) -> dict:
        return dict(
            self.rec.stats(),
            lost=self.order.lost,
            topics=len(self.topics()),
            taker_cpu_s=round(self.taker_cpu_s, 4),
        )

    def publish_diagnostics(self):
        s = self.stats()
        bad = s['dropped'] or s['lost'] or self.rec.error
        st = DiagnosticStatus(
            name=f'{self._prefix}{c.NODE_RECORDER}'.lstrip('/'),
            hardware_id=self.path,
            level=DiagnosticStatus.WARN if bad else DiagnosticStatus.OK,
            message=(
                f'writer failed: {self.rec.error}'
                if self.rec.error
                else f'{s["dropped"]} dropped, {s["lost"]} lost'
                if bad
                else 'recording'
            ),
            values=[KeyValue(key=k, value=str(v)) for k, v in s.items()],
        )
        arr = DiagnosticArray(status=[st])
        self.diagnostics_published += 1
        if self.log_time == 'clock':
            arr.header.stamp.sec, arr.header.stamp.nanosec = divmod(self.order.sim_ns, 10**9)
        else:
            arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    # ---------------------------------------------------------------- end
    def close(self):
        """Take what is left, drain the queue, finish the file (idempotent)."""
        if self.rec.closed:
            return
        self._stop.set()
        if self._taker.is_alive():
            self._taker.join(5.0)
        items, horizon = self._take_all()
        for log_t, cid, data in self.order.feed(items, horizon) + self.order.flush():
            self.rec.push(cid, log_t, data)
        self.rec.close()
        for _cid, h, _cls in self._takes:
            h.destroy_when_not_in_use()
        self._takes = ()

    def summary(self) -> str:
        s = self.stats()
        return (
            f'{self.path}: {s["written"]} messages on {s["channels"]} topics, {s["dropped"]} '
            f'dropped, {s["lost"]} lost, queue high-water {s["queue_max"]} of {s["queue_size"]}, '
            f'threads cpu {s["taker_cpu_s"] + s["writer_cpu_s"]:.2f} s'
        )

    def finish(self, end: dict = None):
        """Close the file and print one line (the launchers, at the end of a run); ``end``:
        facts of the end of the run (``sim_end_s``: the last ground truth the operator
        handled), metadata ``rov_dp_end`` (JSON values)."""
        if not self.rec.closed:
            if end:
                self.rec.add_metadata('rov_dp_end', {k: json.dumps(v) for k, v in end.items()})
            self.close()
            print(f'[launch] recording written: {self.summary()}', flush=True)

    def on_shutdown(self):
        if not self.rec.closed:
            self.close()
            self.get_logger().info(self.summary())


def attach(suite, path: str, run: dict = None) -> RecorderNode:
    """A recorder on the executor of an in-process suite (rov_bringup.suite.SuiteBase):
    ``suite.close()`` finishes the file if ``finish()`` did not."""
    node = RecorderNode(output=path, run=run)
    suite.nodes[c.NODE_RECORDER] = node
    suite.add_node(node)
    return node


def main(args=None):
    from rov_msgs_py.node_utils import spin_node

    spin_node(RecorderNode, args=args)


if __name__ == '__main__':
    main()
