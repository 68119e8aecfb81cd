"""A closed loop on the graph (in process, sim time, lockstep, fast): the controller node answers
every odometry message with a wrench of the same stamp, and its law holds station.

Every other law's closed loop runs on the headless twin (tests/unit/test_closed_loop_twin.py,
the same checks): the laws live in the cores and the twin equals the graph
(tests/graph/test_twin_equals_graph.py); what only the graph shows, the node's lockstep answer
on ROS topics, is checked here with the default law."""

import math

import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from rov_bringup import mission, suite
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

CONTROLLERS = ['adaptive-backstepping']  # the default law; the others: on the twin
#: N-E and depth error bounds after 55 s of DP against the 50/50 N current with the field gains
#: (every law's: tests/unit/test_closed_loop_twin.py)
BOUNDS = {'adaptive-backstepping': (0.3, 0.3)}
T_END = 60.0


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_controller_closes_the_loop(controller):
    sc = mission.get_scenario('station-keeping')
    per_node = suite.scenario_overrides(sc, noise='none', seed=2, speed=0.0, controller=controller)
    per_node[c.NODE_CONTROLLER]['odometry_topic'] = c.TOPIC_GROUND_TRUTH
    s = suite.InProcessSuite(sc, per_node)
    node = Node('probe_ctl', parameter_overrides=[])
    odom, wrench, truth = [], {}, []
    node.create_subscription(
        Odometry,
        c.TOPIC_GROUND_TRUTH,
        lambda m: (
            odom.append(cv.stamp_to_time(m.header.stamp)),
            truth.append(cv.odometry_from_msg(m)),
        ),
        c.QOS_ODOM,
    )
    node.create_subscription(
        WrenchStamped,
        c.TOPIC_WRENCH,
        lambda m: wrench.setdefault(cv.stamp_to_time(m.header.stamp), 1),
        c.QOS_COMMAND,
    )
    s.executor.add_node(node)
    try:
        assert s.spin_until_sim_time(T_END, wall_timeout_s=240)
        assert s.operator.dp_state.get('mode') == 'dp'
        assert s.operator.dp_state.get('controller') == controller
        on = [t for t in odom if 6.0 <= t <= T_END - 1.0]
        missing = [t for t in on if t not in wrench]
        assert not missing, f'{len(missing)} odometry stamps without a wrench'
        sp = s.operator.dp_state
        ne = [
            math.hypot(e[0] - sp['setpoint_n'], e[1] - sp['setpoint_e'])
            for tt, e, _, _ in truth
            if tt >= 5.0
        ]
        dd = [abs(e[2] - sp['setpoint_d']) for tt, e, _, _ in truth if tt >= 5.0]
        b_ne, b_d = BOUNDS[controller]
        assert ne[-1] < b_ne, f'{controller}: N-E error {ne[-1]:.3f} m after {T_END - 5} s of DP'
        assert dd[-1] < b_d, f'{controller}: depth error {dd[-1]:.3f} m'
        # converging, not just bounded: the final error is below the peak
        assert ne[-1] <= 0.9 * max(ne) or max(ne) < 0.1
    finally:
        node.destroy_node()
        s.close()
