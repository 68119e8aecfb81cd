"""One closed loop per controller on the graph (in process, sim time, lockstep, fast): every law
holds station and answers every odometry message with a wrench of the same stamp."""

import math

import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from rov_bringup import mission, suite
from rov_dp_controller.laws import law_names
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

CONTROLLERS = law_names()
#: N-E and depth error bounds after 55 s of DP against the 50/50 N current with the field gains.
#: The integral law integrates the 98 N buoyancy and the current slowly (K_I), and pd-bias is the
#: vehicle's soft PD whose bias estimate has a 100 s time constant (the paper: "the Down degree
#: of freedom takes a long time to converge"): bounded and converging, not yet on station.
BOUNDS = {
    'adaptive-backstepping': (0.3, 0.3),
    'disturbance-adaptive': (0.3, 0.3),
    'sliding-mode': (0.5, 0.5),
    'integral-backstepping': (1.0, 1.0),
    'pd-bias': (2.5, 2.5),
}
T_END = 60.0


@pytest.mark.parametrize('controller', CONTROLLERS)
def test_controller_closes_the_loop(controller):
    sc = mission.get_scenario('station-keeping')
    extra = {}
    if controller == 'disturbance-adaptive':
        extra = {c.NODE_CONTROLLER: {'psi_hat_initial': list(mission.NOMINAL_PSI)}}
    if controller == 'integral-backstepping':
        # eq. 44 is the paper's Sec. 4.3.2 comparison law: it runs with its own gains (with the
        # field-trial yaw gain K2 = 0.5 its integral action winds the heading off)
        extra = {
            c.NODE_CONTROLLER: dict(
                K1=[5.0, 5.0, 5.0, 1.0], K2=[30.0] * 4, K_I=[50.0, 50.0, 20.0, 50.0]
            )
        }
    per_node = suite.scenario_overrides(
        sc, noise='none', seed=2, speed=0.0, controller=controller, extra=extra
    )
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
