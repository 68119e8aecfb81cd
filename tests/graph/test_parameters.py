"""Run-time parameter validation through the remote SetParameters service (what `ros2 param set`
calls): a bad value is rejected with a reason and the old value stays; a good one applies."""
import re

import pytest
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter

from rov_dp_controller import mission, suite
from rov_dp_controller.rovctl import _call
from rov_msgs_py import contract as c


@pytest.fixture(scope='module')
def graph():
    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(sc, suite.scenario_overrides(sc, noise='none', speed=0.0),
                             with_operator=False)
    probe = Node('param_probe')
    s.executor.add_node(probe)
    yield s, probe
    probe.destroy_node()
    s.close()


def _set(s, probe, node, name, value):
    cli = probe.create_client(SetParameters, f'{node}/set_parameters')
    try:
        res, err = _call(probe, s.executor, cli, SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]), 10.0)
    finally:
        probe.destroy_client(cli)
    assert err is None, err
    return res.results[0]


def _get(s, probe, node, name):
    cli = probe.create_client(GetParameters, f'{node}/get_parameters')
    try:
        res, err = _call(probe, s.executor, cli, GetParameters.Request(names=[name]), 10.0)
    finally:
        probe.destroy_client(cli)
    assert err is None, err
    return Parameter.from_parameter_msg(
        type('P', (), {'name': name, 'value': res.values[0]})()).value


BAD = [
    (c.NODE_CONTROLLER, 'K1', [-1.0, 0.5, 0.5, 10.0], 'below the minimum'),
    (c.NODE_CONTROLLER, 'K2', [30.0, 30.0], 'needs 4 values'),
    (c.NODE_CONTROLLER, 'gamma', [float('nan')] * 15, 'finite'),
    (c.NODE_CONTROLLER, 'controller', 'pid-from-the-internet', 'one of'),
    (c.NODE_CONTROLLER, 'setpoint', [0.0, 0.0, -3.0, 0.0], 'workspace|outside|below'),
    (c.NODE_CONTROLLER, 'odom_timeout_s', 0.0, 'out of range|below'),
    (c.NODE_ALLOCATOR, 'slew_rate', -1.5, 'out of range|below'),
    (c.NODE_ALLOCATOR, 'watchdog_timeout_s', 1e9, 'out of range|above'),
    (c.NODE_EKF, 'publish_rate_hz', 0.0, 'out of range|below'),
    (c.NODE_EKF, 'gate_usbl', -4.0, 'out of range|below'),
    (c.NODE_SIM, 'dt', 0.02, 'read-only'),
    (c.NODE_SIM, 'current_force_ned', [1.0, 2.0], 'needs 4 values'),
    (c.NODE_SIM, 'speed', -1.0, 'out of range|below'),
]


@pytest.mark.parametrize('node,name,value,why', BAD, ids=[f'{b[0]}.{b[1]}' for b in BAD])
def test_bad_value_rejected_with_reason_old_kept(graph, node, name, value, why):
    s, probe = graph
    before = _get(s, probe, node, name)
    r = _set(s, probe, node, name, value)
    assert not r.successful
    assert r.reason and re.search(why, r.reason), r.reason
    after = _get(s, probe, node, name)
    assert (list(after) == list(before)) if isinstance(before, (list, tuple)) or hasattr(before, 'tolist') else after == before


def test_good_values_apply(graph):
    s, probe = graph
    assert _set(s, probe, c.NODE_CONTROLLER, 'setpoint', [1.0, 2.0, 6.0, 30.0]).successful
    assert list(_get(s, probe, c.NODE_CONTROLLER, 'setpoint')) == [1.0, 2.0, 6.0, 30.0]
    assert _set(s, probe, c.NODE_SIM, 'current_force_ned', [20.0, -10.0, 0.0, 0.0]).successful
    assert list(s.nodes[c.NODE_SIM].plant.tau_c_ned) == [20.0, -10.0, 0.0, 0.0]
    assert _set(s, probe, c.NODE_ALLOCATOR, 'slew_rate', 1.0).successful
