"""rov_bringup.mcap_record: rosbag2's message definitions, the bounded non-blocking writer, the
receive order and its sim-time log times; files read back with mcap and mcap-ros2-support."""

import os
import subprocess
import sys
import time

import pytest
import yaml

from rov_bringup import mcap_record as mr


def _serialize(msg):
    from rclpy.serialization import serialize_message

    return serialize_message(msg)


def test_definition_is_rosbag2s_concatenation():
    text = mr.full_definition('nav_msgs/msg/Odometry')
    parts = text.split('\n' + mr.SEPARATOR)
    odom = open(mr.find_interface_file('nav_msgs/msg/Odometry', '.msg', mr.share_dirs())).read()
    assert parts[0] == odom  # the top-level .msg first, without a delimiter
    names = [p.split('\n', 1)[0] for p in parts[1:]]
    assert all(n.startswith('MSG: ') for n in names)
    deps = [n[5:] for n in names]
    assert len(deps) == len(set(deps))  # each dependency once
    assert set(deps) == {
        'std_msgs/Header',
        'builtin_interfaces/Time',
        'geometry_msgs/PoseWithCovariance',
        'geometry_msgs/Pose',
        'geometry_msgs/Point',
        'geometry_msgs/Quaternion',
        'geometry_msgs/TwistWithCovariance',
        'geometry_msgs/Twist',
        'geometry_msgs/Vector3',
    }
    # depth first, each level in sorted order (rosbag2: a std::set)
    assert deps[:2] == ['geometry_msgs/PoseWithCovariance', 'geometry_msgs/Pose']


def test_one_definition_builder():
    """The recorder's definitions are msgdefs' (the Foxglove bridge's): one builder."""
    from rov_msgs_py import msgdefs

    for t in ('nav_msgs/msg/Odometry', 'diagnostic_msgs/msg/DiagnosticArray'):
        assert mr.full_definition(t) == msgdefs.message_definition(t)
    assert mr.split_type('std_msgs/Header') == ('std_msgs', 'msg', 'Header')
    with pytest.raises(ValueError):
        mr.split_type('Header')
    with pytest.raises(mr.DefinitionNotFound):
        mr.full_definition('nav_msgs/msg/NoSuchType')


def test_first_field_and_stamp():
    d = mr.full_definition('diagnostic_msgs/msg/DiagnosticStatus')
    assert mr.first_field_type('diagnostic_msgs/msg/DiagnosticStatus', d) == 'byte'
    assert mr.first_field_type('nav_msgs/msg/Odometry', mr.full_definition('nav_msgs/msg/Odometry'))
    assert (
        mr.first_field_type(
            'rosgraph_msgs/msg/Clock', mr.full_definition('rosgraph_msgs/msg/Clock')
        )
        == 'builtin_interfaces/Time'
    )
    from rosgraph_msgs.msg import Clock

    m = Clock()
    m.clock.sec, m.clock.nanosec = 12, 340_000_000
    assert mr.stamp_ns(_serialize(m)) == 12_340_000_000
    assert mr.stamp_ns(b'\x00\x01\x00\x00') is None


def test_qos_yaml_and_type_hash():
    y = yaml.safe_load(
        mr.qos_yaml([dict(history='keep_last', depth=20, reliability='best_effort')])
    )
    assert y[0]['reliability'] == 'best_effort' and y[0]['durability'] == 'volatile'
    assert y[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert mr.qos_yaml([]) == '[]'
    assert mr.type_hash('nav_msgs/msg/Odometry').startswith('RIHS01_')
    assert mr.type_hash('nav_msgs/msg/NoSuchType') == ''


def _odom(i):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = i, 5
    m.header.frame_id = 'map_ned'
    m.pose.pose.position.x = 0.5 * i
    m.pose.covariance = [float(k) for k in range(36)]
    return m


def test_round_trip_through_mcap_ros2(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.reader import read_ros2_messages

    path = str(tmp_path / 'a.mcap')
    rec = mr.McapRecorder(path, compression='zstd', chunk_size=4096)
    cid = rec.add_channel(
        '/rov/odometry/filtered',
        'nav_msgs/msg/Odometry',
        mr.full_definition('nav_msgs/msg/Odometry'),
        {'offered_qos_profiles': mr.qos_yaml([{}])},
    )
    for i in range(200):
        assert rec.push(cid, 1_000_000 + i, _serialize(_odom(i)))
    rec.close()
    rec.close()  # idempotent
    assert rec.stats()['written'] == 200 and rec.stats()['dropped'] == 0
    msgs = list(read_ros2_messages(path))
    assert len(msgs) == 200
    for i, m in enumerate(msgs):
        assert m.ros_msg.pose.pose.position.x == 0.5 * i
        assert list(m.ros_msg.pose.covariance) == [float(k) for k in range(36)]
        assert m.log_time_ns == 1_000_000 + i
        assert m.publish_time_ns == i * 1_000_000_000 + 5  # the header stamp
    with open(path, 'rb') as f:
        s = make_reader(f).get_summary()
    assert s.schemas[1].encoding == 'ros2msg' and s.schemas[1].name == 'nav_msgs/msg/Odometry'
    ch = next(iter(s.channels.values()))
    assert ch.message_encoding == 'cdr' and 'offered_qos_profiles' in ch.metadata
    assert len(s.chunk_indexes) > 1 and {c.compression for c in s.chunk_indexes} == {'zstd'}


def test_full_queue_drops_and_counts_without_blocking(tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    path = str(tmp_path / 'b.mcap')
    rec = mr.McapRecorder(path, queue_size=5, compression='lz4')
    cid = rec.add_channel(
        '/x', 'nav_msgs/msg/Odometry', mr.full_definition('nav_msgs/msg/Odometry')
    )
    data = _serialize(_odom(1))
    with rec._lock:  # the writer thread cannot write meanwhile (a stalled disk)
        t0 = time.perf_counter()
        ok = [rec.push(cid, i, data) for i in range(1000)]
        dt = time.perf_counter() - t0
    assert sum(ok) == 5 and rec.stats()['dropped'] == 995 and rec.stats()['received'] == 1000
    assert dt < 0.5  # never waits for the writer (about 1 us a message)
    rec.close()
    assert len(list(read_ros2_messages(path))) == 5
    assert not rec.push(cid, 0, data) and rec.stats()['dropped'] == 996  # closed: dropped
    with pytest.raises(ValueError):
        mr.McapRecorder(str(tmp_path / 'c.mcap'), compression='bz2')


def test_receive_order_log_times_and_lost():
    from rosgraph_msgs.msg import Clock

    def clock(ns):
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(ns, 10**9)
        return _serialize(m)

    o = mr.ReceiveOrder(clock_channel=0)
    o.single_publisher.add(1)
    # (received, channel, data, publisher sequence number); taken per subscription
    batch = [
        (30, 1, b'a3', 3),  # 2 lost
        (10, 1, b'a1', 1),
        (20, 0, clock(20_000_000), 1),
        (50, 1, b'a6', 6),  # 4 and 5 lost in the history; received after the horizon
        (5, 2, b'x', None),
    ]
    out = o.feed(batch, horizon_ns=40)
    assert [d for _t, _c, d in out] == [b'x', b'a1', clock(20_000_000), b'a3']
    assert [t for t, _c, _d in out] == [0, 0, 20_000_000, 20_000_000]  # the /clock before it
    assert o.feed([], 45) == []  # a6 still waits for its horizon
    rest = o.flush()
    assert [d for _t, _c, d in rest] == [b'a6'] and o.lost == 3
    o2 = mr.ReceiveOrder()  # no clock: the receive time
    assert [t for t, _c, _d in o2.feed([(7, 1, b'q', None)], 10)] == [7]


def test_pure_module_imports_no_ros():
    code = (
        'import sys\nimport rov_bringup.mcap_record\n'
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'std_msgs', 'nav_msgs', 'numpy') or (m.startswith('rov_msgs_py.') "
        "and m != 'rov_msgs_py.msgdefs'))\n"
        'print(bad); sys.exit(1 if bad else 0)\n'
    )
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert os.path.basename(mr.__file__) == 'mcap_record.py'


def test_rosout_log_publish_time_from_the_log_time_when_asked(tmp_path):
    """rcl_interfaces/msg/Log starts with a Time (rcutils' system time of the log call): by
    default it is the publish_time, with ``stamped=False`` (the recorder on sim time) the log
    time is."""
    from mcap_ros2.reader import read_ros2_messages
    from rcl_interfaces.msg import Log

    path = str(tmp_path / 'log.mcap')
    rec = mr.McapRecorder(path, threaded=False)
    d = mr.full_definition('rcl_interfaces/msg/Log')
    assert mr.first_field_type('rcl_interfaces/msg/Log', d) in mr.STAMP_FIELDS
    own = rec.add_channel('/a', 'rcl_interfaces/msg/Log', d)
    log = rec.add_channel('/rosout', 'rcl_interfaces/msg/Log', d, stamped=False)
    m = Log(level=30, name='rov.ekf', msg='usbl at 53.000 rejected')
    m.stamp.sec, m.stamp.nanosec = 1_700_000_000, 7
    for cid in (own, log):
        assert rec.push(cid, 53_500_000_000, _serialize(m))
    rec.close()
    got = {x.channel.topic: x for x in read_ros2_messages(path)}
    assert got['/a'].publish_time_ns == 1_700_000_000 * 10**9 + 7
    assert got['/rosout'].publish_time_ns == got['/rosout'].log_time_ns == 53_500_000_000
    assert got['/rosout'].ros_msg.msg == m.msg and got['/rosout'].ros_msg.level == 30
