"""Recorder node: every topic of the suite into an MCAP file, as rosbag2 records it.

ROS I/O only: discovery, raw subscriptions, the taker thread, diagnostics. What it decides
(topics, QoS, times, status, summary) is `recorder_core.py`, the file format and the receive
order `mcap_record.py`, the parameters `recorder_params.py`.

    ros2 run rov_bringup recorder_node --ros-args -r __ns:=/rov -p output:=run.mcap
"""

import importlib
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.type_support import check_is_valid_msg_type

from rov_bringup import mcap_record, recorder_core
from rov_bringup.recorder_core import SIM_REQUIRED, SYSTEM_STAMPED, TOPIC_ROSOUT  # noqa: F401
from rov_bringup.recorder_params import SPECS, param_schema  # noqa: F401 - the launcher reads it here
from rov_msgs_py import contract as c
from rov_msgs_py.node_utils import LeanNode, ParamSet


def message_class(type_name: str):
    """'nav_msgs/msg/Odometry' -> the generated Python class."""
    pkg, ns, name = mcap_record.split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def _policy_name(p) -> str:
    return p.name.lower()


class RecorderNode(LeanNode):
    def __init__(self, output: str = None, run: dict = None, **kwargs):
        """``output`` overrides the parameter; ``run``: facts of the run for the analysis
        (scenario, metrics_from_s, ...), written as the MCAP metadata ``rov_dp_run`` (JSON
        values)."""
        kwargs.setdefault('start_parameter_services', False)
        super().__init__(c.NODE_RECORDER, **kwargs)
        self.params = ParamSet(self, SPECS)
        mode = recorder_core.log_time_mode(
            self.params['log_time'], self.get_parameter('use_sim_time').value
        )
        self.log_time = mode
        # the node's own clock is not used (log times come from the received /clock), so it
        # needs no /clock subscription on the executor
        self.set_parameters([Parameter('use_sim_time', value=False)])
        self.path = recorder_core.output_path(output, self.params['output'])
        ns = self.get_namespace()
        self.filter = recorder_core.TopicFilter(ns, self.params['include_rosout'])
        self._defs = {}
        self.subs = {}  # topic -> (channel, raw subscription handle, type) or None
        self._takes = ()  # what the taker thread takes from (replaced, never mutated)
        self.rec = mcap_record.McapRecorder(
            self.path,
            queue_size=self.params['queue_size'],
            compression=self.params['compression'],
            chunk_size=self.params['chunk_size'],
            threaded=False,  # the taker thread writes: one thread to wake per batch
            metadata=recorder_core.file_metadata(ns, mode, run),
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
    def _qos(self, topic: str):
        infos = self.get_publishers_info_by_topic(topic)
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
        rel, tl = recorder_core.record_policies(offered)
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
            if topic in self.subs or not self.filter.wanted(topic) or len(types) != 1:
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
        return self.filter.absolute(required) <= set(self.topics())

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
        warn, message = recorder_core.status(s, self.rec.error)
        st = DiagnosticStatus(
            name=f'{self.filter.prefix}{c.NODE_RECORDER}'.lstrip('/'),
            hardware_id=self.path,
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            message=message,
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
        return recorder_core.summary(self.path, self.stats())

    def finish(self, end: dict = None):
        """Close the file and print one line (the launchers, at the end of a run); ``end``:
        facts of the end of the run (``sim_end_s``: the last ground truth the operator
        handled), metadata ``rov_dp_end`` (JSON values)."""
        if not self.rec.closed:
            if end:
                self.rec.add_metadata('rov_dp_end', recorder_core.json_values(end))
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
