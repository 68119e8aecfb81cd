"""A USBL spoofer on the live graph (issue "Faults survived, nothing lost").

The in-process suite on sim time (station keeping, field noise) and a second publisher on
sensors/usbl: on every /clock tick (50 Hz) for 10 s a plausible fix 30 m off the true position,
stamped on the clock (so it takes every genuine fix's stamp first), interleaved with the sim's
genuine 1 Hz fixes. The EKF must not follow it (estimate error < 1 m), must raise its position
alarm on /diagnostics (WARN) and the controller must forward it into dp/state; both clear after
the spoofer stops.
"""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

OFFSET = np.array([21.2, -21.2, 0.0])  # 30 m
T_SPOOF, SPOOF_S = 12.0, 10.0


class Spoofer:
    """Test-side node: ground truth, estimate, /diagnostics, and the spoofing publisher."""

    def __init__(self, s):
        n = self.node = Node('spoofer', namespace=c.DEFAULT_NAMESPACE)
        self.truth = {}  # stamp ns -> [N, E]
        self.est = []  # (t, [N, E])
        self.diag = []  # (t, level, message, keys)
        self.sent = 0
        self.pub = n.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR)
        n.create_subscription(Odometry, c.TOPIC_GROUND_TRUTH, self._on_truth, c.QOS_ODOM)
        n.create_subscription(Odometry, c.TOPIC_ODOM_FILTERED, self._on_est, c.QOS_ODOM)
        n.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diag, c.QOS_DIAGNOSTICS
        )
        n.create_subscription(Clock, c.TOPIC_CLOCK, self._on_clock, c.QOS_CLOCK)
        self.last_truth = None
        s.add_node(n)

    def _on_truth(self, m):
        t, eta, _, _ = cv.odometry_from_msg(m)
        self.last_truth = eta[:3]
        self.truth[round(t * 1e3)] = eta[:2]

    def _on_est(self, m):
        t, eta, _, _ = cv.odometry_from_msg(m)
        self.est.append((t, eta[:2]))

    def _on_diag(self, arr):
        for st in arr.status:
            if st.name.endswith('/' + c.NODE_EKF):
                kv = {v.key: v.value for v in st.values}
                lvl = st.level if isinstance(st.level, int) else st.level[0]
                self.diag.append((float(kv.get('filter_time', 'nan')), lvl, st.message, kv))

    def _on_clock(self, m):
        t = m.clock.sec + m.clock.nanosec * 1e-9
        if T_SPOOF <= t < T_SPOOF + SPOOF_S and self.last_truth is not None:
            self.pub.publish(cv.usbl_to_msg(t, self.last_truth + OFFSET, 0.15, 0.3))
            self.sent += 1


@pytest.fixture
def graph(station_keeping):
    return station_keeping(Spoofer)


def test_usbl_spoof_is_not_followed_and_raises_the_alarm(graph):
    s, sp = graph
    states = []  # (sim t, dp/state dict)
    seen = {}

    def watch():
        st = s.operator.dp_state
        t = st.get('time')
        if isinstance(t, float) and seen.get('t') != t:
            seen['t'] = t
            states.append((t, dict(st)))
        return False

    def spin_to(t_end, wall):
        return s.spin_until(lambda: watch() or s.sim_time() >= t_end, wall_timeout_s=wall)

    assert spin_to(T_SPOOF, 90)
    assert s.operator.dp_state.get('mode') == 'dp'
    assert spin_to(T_SPOOF + SPOOF_S + 1.0, 120)
    assert sp.sent >= 0.9 * 50 * SPOOF_S, sp.sent
    # the estimate during (and just after) the spoof
    errs = [
        float(np.hypot(*(e - sp.truth[round(t * 1e3)])))
        for t, e in sp.est
        if T_SPOOF <= t <= T_SPOOF + SPOOF_S + 1.0 and round(t * 1e3) in sp.truth
    ]
    assert len(errs) > 400
    print(f'\nspoof: {sp.sent} fixes sent, estimate error max {max(errs):.3f} m')
    assert max(errs) < 1.0
    # the alarm: /diagnostics WARN with the reason, and forwarded into dp/state
    d = [x for x in sp.diag if T_SPOOF + 1.0 <= x[0] <= T_SPOOF + SPOOF_S]
    assert d and all(x[3]['position_alarm'] == 'True' for x in d), [x[:3] for x in d]
    assert all(x[1] >= 1 and 'position alarm' in x[2] for x in d), [x[:3] for x in d]
    assert int(d[-1][3]['usbl_recoveries']) == 0
    st = [x for x in states if T_SPOOF + 2.0 <= x[0] <= T_SPOOF + SPOOF_S]
    assert st and all(x[1].get('position_alarm') == 1.0 for x in st), st[:2]
    assert 'USBL rejected' in st[-1][1].get('position_alarm_reason', '')
    assert all(x[1].get('mode') == 'dp' for x in st)  # DP holds on dead reckoning
    # both clear once the spoofer is gone (alarm_hold_s 10 s after the last rejected fix)
    assert spin_to(T_SPOOF + SPOOF_S + 13.0, 120)
    assert sp.diag[-1][3]['position_alarm'] == 'False', sp.diag[-1][:3]
    assert s.operator.dp_state.get('position_alarm') == 0.0
    assert s.operator.dp_state.get('error_ne', 9.0) < 0.5
