"""A forward-mounted Water Linked A50 through the bridge node (issue 28): the protocol page's
genuine JSON velocity report (../shared/protocol-samples, four valid transducers) sent as UDP
datagrams comes out as the four sensors/dvl_forward/range_<i> (frame per beam, ULTRASOUND, the
transducers' distances), the twist in the dvl_forward frame, and, through the EKF node's
estimator on the same topics as in simulation, net/locked and net/relative."""

import json
import math
import os
import socket

import pytest
import yaml

from rov_bringup.launch_bridge import NODES, BridgeSuite
from rov_msgs_py import contract as c
from rov_msgs_py import net_convert as nc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOCS = os.path.join(
    os.path.dirname(ROOT), 'shared', 'protocol-samples', 'waterlinked_docs_dvl_protocol.txt'
)
DISTANCES = [0.5568000078201294, 0.5663999915122986, 0.537600040435791, 0.5472000241279602]


def _genuine_line():
    text = open(DOCS, encoding='utf-8').read()
    block = text.split('## sample json_velocity_v3_1 ')[1].split('\n## sample')[0]
    body = '\n'.join(ln for ln in block.splitlines()[1:] if not ln.startswith('## '))
    return json.dumps(json.loads(body))  # one line, as the unit sends it on TCP


def _free_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.skipif(not os.path.exists(DOCS), reason='no ../shared samples')
def test_forward_a50_to_the_net_topics(tmp_path):
    from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
    from rclpy.node import Node
    from sensor_msgs.msg import Range
    from std_msgs.msg import Bool

    port = _free_udp_port()
    cfg = tmp_path / 'bridge_forward.yaml'
    cfg.write_text(
        yaml.safe_dump(
            {
                '/**/bridge': {
                    'ros__parameters': {'dvl_forward': {'transport': f'udp://127.0.0.1:{port}'}}
                }
            }
        )
    )
    s = BridgeSuite(
        str(cfg), skip_nodes=[n for n, _, _ in NODES if n not in ('bridge', c.NODE_EKF)]
    )
    try:
        node = Node('forward_probe', namespace=c.DEFAULT_NAMESPACE, start_parameter_services=False)
        s.executor.add_node(node)
        got = {t: [] for t in c.DVL_FORWARD_RANGE_TOPICS}
        for t in c.DVL_FORWARD_RANGE_TOPICS:
            node.create_subscription(Range, t, lambda m, t=t: got[t].append(m), c.QOS_SENSOR)
        twist, rel, locked = [], [], []
        node.create_subscription(
            TwistWithCovarianceStamped, c.TOPIC_DVL_FORWARD_TWIST, twist.append, c.QOS_SENSOR
        )
        node.create_subscription(
            PoseWithCovarianceStamped, c.TOPIC_NET_RELATIVE, rel.append, c.QOS_ODOM
        )
        node.create_subscription(Bool, c.TOPIC_NET_LOCKED, locked.append, c.QOS_LATCHED)
        s.spin_for(1.0)  # discovery
        line = (_genuine_line() + '\n').encode()
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(5):
            tx.sendto(line, ('127.0.0.1', port))
            s.spin_for(0.3)
        tx.close()
        s.spin_until(lambda: len(rel) >= 3, 10.0)
    finally:
        s.executor.remove_node(node)
        node.destroy_node()
        s.close()
    for i, t in enumerate(c.DVL_FORWARD_RANGE_TOPICS):
        assert len(got[t]) == 5, (t, len(got[t]))
        m = got[t][0]
        assert m.header.frame_id == f'dvl_forward_beam_{i}' and m.radiation_type == Range.ULTRASOUND
        assert m.range == pytest.approx(DISTANCES[i], abs=1e-6)  # float32
        assert (m.min_range, m.max_range) == (pytest.approx(0.05), 50.0)
    assert len(twist) == 5 and twist[0].header.frame_id == c.DVL_FORWARD_FRAME
    assert twist[0].twist.twist.linear.x == -3.713480691658333e-05
    # the estimator locks after 3 samples, then publishes the plane: the vehicle file's mount
    # puts the sensor 0.35 m ahead of the origin, and the unit saw its plane 0.509 m away
    assert [m.data for m in locked] == [True]
    assert len(rel) == 3
    t, d, r, cov = nc.net_relative_from_msg(rel[-1])
    assert d == pytest.approx(0.35 + 0.509, abs=0.01) and math.isfinite(r) and cov[0, 0] > 0.0
