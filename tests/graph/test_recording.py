"""--record: the recorder node on the running suite (real rclpy, in-process executor), the MCAP
file it writes (read back with mcap-ros2-support), the nodes' log records (/rosout) in it,
scripts/plot.py on it (PNGs, and the same metrics as the operator's --report), the
dropped-message counter in /diagnostics, and a recording of the bridge suite on system time."""

import json
import math
import os
import subprocess
import sys
import time

import pytest

from rov_bringup import mission, plots, recorder_node, suite
from rov_bringup.recording_check import METRIC_KEYS
from rov_msgs_py import contract as c

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLOT = os.path.join(ROOT, 'scripts', 'plot.py')

METRICS_FROM_S = 3.0
DURATION_S = 8.0


class _Short(mission.Scenario):
    """Station keeping engaged at 1 s, metrics from 3 s: a run of 8 sim-seconds has them all."""

    @property
    def metrics_from_s(self) -> float:
        return METRICS_FROM_S


def _close(a, b, tol=1e-6):
    if isinstance(a, dict):
        return set(a) == set(b) and all(_close(a[k], b[k], tol) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y, tol) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, (int, float)):
        return abs(a - b) <= tol
    return a == b


def _suite_topics(node):
    """Every topic of the running suite that has a publisher (its namespace, /clock,
    /diagnostics)."""
    out = set()
    for t, _types in node.get_topic_names_and_types():
        if (t.startswith('/rov/') or t in (c.TOPIC_CLOCK, c.TOPIC_DIAGNOSTICS)) and (
            node.get_publishers_info_by_topic(t)
        ):
            out.add(t)
    return out


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """An 8 s station-keeping run of the whole suite with the recorder, as launch.py runs it."""
    tmp = tmp_path_factory.mktemp('recording')
    path = str(tmp / 'run.mcap')
    sc = _Short(
        name='short',
        description='test',
        duration_s=DURATION_S,
        engage_at_s=1.0,
        checkpoints_s=[6.0],
    )
    per_node = suite.scenario_overrides(
        sc, noise='field', seed=3, speed=0.0, extra={c.NODE_SIM: {'paused': True}}
    )
    s = suite.InProcessSuite(sc, per_node, duration_s=DURATION_S)
    try:
        rec = recorder_node.attach(
            s, path, run=dict(metrics_from_s=METRICS_FROM_S, checkpoints_s=[6.0])
        )
        op = s.operator
        assert s.spin_until(lambda: op.connected() and rec.ready(), 30.0)
        fut = op.set_sim_parameter('paused', False)
        assert s.spin_until(fut.done, 10.0)
        t0 = time.monotonic()
        assert s.spin_until(lambda: op.done, 90.0)
        wall = time.monotonic() - t0
        report, sim_end_s = op.report('adaptive-backstepping'), op.sim_time
        # the recorder's diagnostics run on wall time (1 Hz): a run faster than that must still
        # have one of them in the file (published, then taken by the recorder's poll); the frames
        # of the wait lie after sim_end_s, which bounds the analysis as in launch.py
        assert s.spin_until(lambda: rec.diagnostics_published >= 1, 10.0)
        s.spin_until(lambda: False, 2 * rec.params['poll_period_s'])
        topics = _suite_topics(rec)
        rec.finish(end=dict(sim_end_s=sim_end_s))  # as launch.py
        stats = rec.stats()
    finally:
        s.close()
    return dict(path=path, report=report, topics=topics, stats=stats, wall=wall, tmp=tmp)


def test_every_topic_is_recorded_and_decodes(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    path = recorded['path']
    with open(path, 'rb') as f:
        summ = make_reader(f).get_summary()
    channels = {ch.topic: ch for ch in summ.channels.values()}
    assert recorded['topics'] <= set(channels), recorded['topics'] - set(channels)
    assert {c.TOPIC_CLOCK, '/rov/odometry/filtered', '/rov/sensors/usbl'} <= set(channels)
    assert all(ch.message_encoding == 'cdr' for ch in channels.values())
    assert all('offered_qos_profiles' in ch.metadata for ch in channels.values())
    assert {s.encoding for s in summ.schemas.values()} == {'ros2msg'}
    assert {ci.compression for ci in summ.chunk_indexes} == {'zstd'}
    counts, odom = {}, []
    for m in read_ros2_messages(path):  # every message through the file's schema text
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        if m.channel.topic == '/rov/odometry/filtered':
            odom.append(m)
    assert sum(counts.values()) == recorded['stats']['written']
    assert recorded['stats']['dropped'] == 0 and recorded['stats']['lost'] == 0
    assert len(odom) >= 0.9 * (DURATION_S - 0.5) * 50  # 50 Hz from the EKF's first fix
    assert counts['/rov/ground_truth/odometry'] >= DURATION_S * 50 - 1
    # sim-time log times: the receive time on the sim clock, within a frame of the stamp
    for m in odom:
        assert m.ros_msg.header.frame_id == c.WORLD_FRAME
        st = m.ros_msg.header.stamp.sec * 10**9 + m.ros_msg.header.stamp.nanosec
        assert m.publish_time_ns == st
        assert abs(m.log_time_ns - st) <= 20_000_000


def test_recorder_diagnostics_are_recorded(recorded):
    from mcap_ros2.reader import read_ros2_messages

    found = []
    for m in read_ros2_messages(recorded['path'], topics=[c.TOPIC_DIAGNOSTICS]):
        for st in m.ros_msg.status:
            if st.name == f'rov/{c.NODE_RECORDER}':
                found.append({kv.key: kv.value for kv in st.values})
    assert found and all(f['dropped'] == '0' for f in found)  # 1 Hz of wall time


def test_rosout_is_recorded_with_the_nodes_log_records(recorded):
    """The default recording has /rosout: the nodes' records, on the recording's sim time basis;
    the recorder's own records are a handful, not one per message (no feedback loop). Records
    logged before the recorder subscribed come too while rcl's /rosout keeps them (transient
    local, lifespan 10 s): on a loaded machine the allocator's start-up line, the first one of
    the suite, can be older than that, so only the nodes that log after the recording started
    are required (the sim's start line, the recorder's own) and at least three nodes in all."""
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    with open(recorded['path'], 'rb') as f:
        summ = make_reader(f).get_summary()
    ch = {ch.topic: ch for ch in summ.channels.values()}
    assert recorder_node.TOPIC_ROSOUT in ch
    assert summ.schemas[ch['/rosout'].schema_id].name == 'rcl_interfaces/msg/Log'
    logs = list(read_ros2_messages(recorded['path'], topics=['/rosout']))
    names = {}
    for m in logs:
        names[m.ros_msg.name] = names.get(m.ros_msg.name, 0) + 1
        assert m.publish_time_ns == m.log_time_ns <= (DURATION_S + 1.0) * 1e9  # sim time
        assert m.ros_msg.stamp.sec > 1e9  # the system time of the log call, kept
    for node in (c.NODE_SIM, c.NODE_RECORDER):
        assert names.get(f'rov.{node}', 0) >= 1, (node, names)
    suite_nodes = (c.NODE_SIM, c.NODE_EKF, c.NODE_CONTROLLER, c.NODE_ALLOCATOR)
    assert sum(names.get(f'rov.{n}', 0) >= 1 for n in suite_nodes) >= 3, names
    own = names[f'rov.{c.NODE_RECORDER}']
    assert own <= 3 and recorded['stats']['written'] > 100 * own, (own, names)
    text = [m.ros_msg.msg for m in logs if m.ros_msg.name == f'rov.{c.NODE_RECORDER}']
    assert any(recorded['path'] in t for t in text)  # its 'recording to ...' line


def test_plot_makes_the_figures_and_the_report_metrics(recorded):
    out = recorded['tmp'] / 'plots'
    js = recorded['tmp'] / 'metrics.json'
    p = subprocess.run(
        [sys.executable, PLOT, recorded['path'], '--out', str(out), '--json', str(js)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert {'footprint', 'pose', 'errors', 'estimates', 'thrust', 'ekf'} <= set(plots.FIGURES)
    for name in plots.FIGURES:
        f = out / f'{name}.png'
        assert f.exists() and f.stat().st_size > 10_000, name
    got = json.loads(js.read_text())
    # beyond the --report: the footprint's 95 % radius, the cage, the /rosout summary
    assert got['ne_mean_m'] < got['ne_p95_m'] <= got['ne_max_m']
    assert got['net_cage']['radius_m'] == plots.NET_CAGE['radius_m']
    assert got['net_cage']['min_margin_m'] < plots.NET_CAGE['radius_m']
    assert got['rosout']['records'] == got['messages']['/rosout'] > 0
    assert f'rov.{c.NODE_EKF}' in got['rosout']['by_node']
    rep = recorded['report']
    assert rep['samples'] > 200 and rep['ne_mean_m'] is not None
    assert got['metrics_from_s'] == METRICS_FROM_S == rep['metrics_from_s']
    for k in METRIC_KEYS:
        assert _close(rep[k], got[k]), (k, rep[k], got[k])
    assert got['pose_source'] == 'ground_truth'


def test_a_full_queue_drops_counts_and_warns(tmp_path):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    rclpy.init()
    try:
        pub_node = Node('flood', namespace='/rov')
        pub = pub_node.create_publisher(Odometry, 'odometry/filtered', c.QOS_ODOM)
        rec = recorder_node.RecorderNode(
            output=str(tmp_path / 'tiny.mcap'),
            namespace='/rov',
            parameter_overrides=[
                Parameter('queue_size', value=2),
                Parameter('poll_period_s', value=0.3),
                # only the flood: the counts below are the 300 odometry messages
                Parameter('include_rosout', value=False),
            ],
        )
        got = []
        pub_node.create_subscription(
            DiagnosticArray,
            c.TOPIC_DIAGNOSTICS,
            lambda m: got.extend(s for s in m.status if s.name == 'rov/recorder'),
            c.QOS_DIAGNOSTICS,
        )
        ex = SingleThreadedExecutor()
        ex.add_node(pub_node)
        ex.add_node(rec)
        t_end = time.monotonic() + 10.0
        while '/rov/odometry/filtered' not in rec.topics() and time.monotonic() < t_end:
            rec.discover()
            ex.spin_once(timeout_sec=0.05)
        assert '/rov/odometry/filtered' in rec.topics()
        time.sleep(0.5)  # let the subscription match
        t0 = time.perf_counter()
        for i in range(300):
            m = Odometry()
            m.header.stamp.sec = i
            pub.publish(m)
        assert time.perf_counter() - t0 < 2.0
        t_end = time.monotonic() + 5.0
        while rec.stats()['received'] < 300 and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        rec.publish_diagnostics()
        t_end = time.monotonic() + 5.0
        while not got and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        s = rec.stats()
        assert s['received'] == 300 and s['dropped'] >= 250  # a batch of ~300 into a queue of 2
        assert s['written'] + s['queued'] == s['received'] - s['dropped']
        assert got and got[-1].level == b'\x01'  # WARN
        v = {kv.key: kv.value for kv in got[-1].values}
        assert int(v['dropped']) == s['dropped'] and v['queue_size'] == '2'
        rec.close()
        f = rec.stats()  # (+ the recorder's own /diagnostics message)
        assert f['written'] == f['received'] - f['dropped'] and f['queued'] == 0
        rec.destroy_node()
        pub_node.destroy_node()
    finally:
        rclpy.shutdown()


def test_bridge_recording_on_system_time(tmp_path, bench_kit):
    from mcap_ros2.reader import read_ros2_messages

    b = bench_kit.Bench(tmp_path)
    path = str(tmp_path / 'bridge.mcap')
    try:
        rec = recorder_node.attach(b.suite, path, run=dict(vehicle='bridge'))
        assert rec.log_time == 'receive'
        w0 = time.time_ns()
        b.arm_and_engage()
        b.spin_for(3.0)
        rec.finish()
        w1 = time.time_ns()
    finally:
        b.close()
    counts = {}
    for m in read_ros2_messages(path):
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        assert w0 - 5 * 10**9 <= m.log_time_ns <= w1  # system receive time, as rosbag2
    for t in (c.TOPIC_DVL, c.TOPIC_USBL, c.TOPIC_COMPASS, c.TOPIC_ODOM_FILTERED, 'dp/state'):
        assert counts.get(f'/rov/{t}', 0) > 0, t
    assert c.TOPIC_CLOCK not in counts
    # the same analysis without ground truth: the metrics on the EKF estimate
    js = tmp_path / 'm.json'
    p = subprocess.run(
        [sys.executable, PLOT, path, '--no-figures', '--json', str(js), '--metrics-from', '0'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    got = json.loads(js.read_text())
    assert got['pose_source'].startswith('odometry/filtered')
    assert got['samples'] > 0 and math.isfinite(got['ne_mean_m'])
