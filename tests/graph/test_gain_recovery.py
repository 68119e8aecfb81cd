"""A gain change never leaves the law in a state it cannot recover from.

The whole suite in one process on sim time (field noise, EKF in the loop, the station-keeping
defaults). For each gain the worst value the controller accepts (its upper bound,
controller_params.GAMMA_MAX, K1_MAX, in every entry) is set for 5 sim-s through the
SetParameters service (what `ros2 param set` calls), then the default again: 60 sim-s later the
vehicle holds its setpoint again (N-E error < 0.3 m, heading error < 5 deg over the last 5 s).
Measured before the bounds and the reset on a gain change: gamma 1e12 for 5 s left 128-146 deg of
heading error a minute later (wound-up estimates inside the projection box, the yaw entries
adapting at 0.5), and even gamma 1e4 left 1.3 m and a heading swinging by 15-135 deg.
"""

import math
import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter

from rov_bringup import mission, suite
from rov_bringup.rovctl import call_service
from rov_dp_controller.controller_params import GAMMA_MAX, K1_MAX
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.kinematics import wrap_angle_array

HOLD_NE_M = 0.3
HOLD_YAW_DEG = 5.0
EXCURSION_S = 5.0
RECOVERY_S = 60.0
WINDOW_S = 5.0  # the hold is judged over the last WINDOW_S of the recovery


@pytest.fixture(scope='module')
def graph():
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(sc, suite.scenario_overrides(sc, noise='field', seed=3, speed=0.0))
    probe = Node('gain_probe')
    probe.truth = []
    probe.create_subscription(
        Odometry,
        c.TOPIC_GROUND_TRUTH,
        lambda m: probe.truth.append(cv.odometry_from_msg(m)[:2]),
        c.QOS_ODOM,
    )
    s.executor.add_node(probe)
    probe.cli = probe.create_client(
        SetParameters, f'{c.NODE_CONTROLLER}/set_parameters', qos_profile=c.QOS_SERVICE
    )
    assert s.spin_until_sim_time(20.0, wall_timeout_s=120.0)
    assert s.operator.dp_state.get('mode') == 'dp', s.operator.dp_state
    yield s, probe
    probe.destroy_node()
    s.close()


def _set(s, probe, name, value):
    req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    res, err = call_service(probe, s.executor, probe.cli, req, 10.0)
    assert err is None, err
    return res.results[0]


def _errors(s, probe, t0, t1):
    """Worst N-E (m) and heading (deg) error of the ground truth in [t0, t1] against the
    controller's setpoint."""
    sp = s.nodes[c.NODE_CONTROLLER].sup.eta_r
    ne, yaw = 0.0, 0.0
    n = 0
    for t, eta in probe.truth:
        if t0 <= t <= t1:
            n += 1
            ne = max(ne, math.hypot(eta[0] - sp[0], eta[1] - sp[1]))
            yaw = max(yaw, math.degrees(abs(wrap_angle_array(eta[3] - sp[3]))))
    assert n > 0, 'no ground truth in the window'
    return ne, yaw


#: K2 (K2_MAX) recovers as well (measured: 0.076 m, 0.33 deg after 60 s; 0.03 m, 0.22 deg
#: without the reset), left out to keep the test near 60 s of wall time
@pytest.mark.parametrize('name,worst', [('gamma', GAMMA_MAX), ('K1', K1_MAX)])
def test_worst_accepted_gain_for_5_s_then_default_holds_again(graph, name, worst):
    s, probe = graph
    w0 = time.monotonic()
    ctrl = s.nodes[c.NODE_CONTROLLER]
    t = s.sim_time()
    ne, yaw = _errors(s, probe, t - WINDOW_S, t)
    assert ne < HOLD_NE_M and yaw < HOLD_YAW_DEG, f'not holding before: {ne:.3f} m {yaw:.2f} deg'
    default = list(ctrl.params[name])
    r = _set(s, probe, name, [worst * 10.0] * len(default))
    assert not r.successful and 'above the maximum' in r.reason, r.reason
    r = _set(s, probe, name, [worst] * len(default))  # the worst accepted value
    assert r.successful, r.reason
    assert s.spin_until_sim_time(s.sim_time() + EXCURSION_S, wall_timeout_s=60.0)
    r = _set(s, probe, name, default)
    assert r.successful, r.reason
    t1 = s.sim_time()
    assert s.spin_until_sim_time(t1 + RECOVERY_S, wall_timeout_s=120.0)
    ne, yaw = _errors(s, probe, t1 + RECOVERY_S - WINDOW_S, t1 + RECOVERY_S)
    print(
        f'{name} = {worst:g} for {EXCURSION_S:g} s, then the default: after {RECOVERY_S:g} s '
        f'N-E error {ne:.3f} m, heading error {yaw:.2f} deg (wall {time.monotonic() - w0:.1f} s)'
    )
    assert ne < HOLD_NE_M, f'{name}: N-E error {ne:.3f} m {RECOVERY_S:g} s after the restore'
    assert yaw < HOLD_YAW_DEG, f'{name}: heading error {yaw:.2f} deg after the restore'
    assert np.all(np.isfinite(ctrl.sup.law.estimates))
