"""The controller's fault heading on a bare dp_controller node: thrusters/health (the node's
health callback), the setpoint paths while degraded, the parameters, health restored."""

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter

from rov_dp_controller.controller_node import ControllerNode
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv

pytestmark = pytest.mark.usefixtures('rclpy_default')


@pytest.fixture
def node():
    n = ControllerNode(namespace=c.DEFAULT_NAMESPACE)
    n.sup.env_force.force = np.array([50.0, 50.0])  # as estimated while DP held on 6 thrusters
    yield n
    n.destroy_node()


def _health(dead=None, effort=1.0):
    e = np.ones(6)
    if dead is not None:
        e[dead - 1] = effort
    return cv.thruster_health_to_msg(0.0, e)


def _yaw(n):
    return math.degrees(n.sup.eta_r[3])


def test_fault_turns_the_setpoint_heading(node):
    assert node.sup.degraded is None and _yaw(node) == 0.0
    node._on_health(_health(2, 0.0))  # holdable at heading 0: nothing moves
    assert node.sup.health == 'thruster_2 dead' and _yaw(node) == 0.0
    assert node.sup.fault_heading_deg == 0.0
    node._on_health(_health(1, 0.0))
    assert node.sup.health == 'thruster_1 dead'
    assert _yaw(node) == pytest.approx(64.0)
    assert list(node.sup.eta_r[:3]) == [0.0, 0.0, 5.0]  # position unchanged
    assert node.params['setpoint'] == pytest.approx([0.0, 0.0, 5.0, 64.0])
    assert node.sup.fault_heading_deg == pytest.approx(64.0)
    assert node.sup.env_force.frozen
    # an operator setpoint with an unholdable heading: adjusted (topic and parameter)
    node._on_setpoint_msg(cv.setpoint_to_msg(0.0, [1.0, 2.0, 6.0, math.radians(10.0)]))
    assert list(node.sup.eta_r[:3]) == [1.0, 2.0, 6.0] and _yaw(node) == pytest.approx(64.0)
    res = node.set_parameters([Parameter('setpoint', value=[3.0, 4.0, 7.0, 120.0])])[0]
    assert res.successful
    assert list(node.sup.eta_r[:3]) == [3.0, 4.0, 7.0] and _yaw(node) == pytest.approx(83.0)
    assert node.params['setpoint'] == pytest.approx([3.0, 4.0, 7.0, 83.0])
    # a holdable one stays as given
    node._on_setpoint_msg(cv.setpoint_to_msg(0.0, [1.0, 2.0, 6.0, math.radians(75.0)]))
    assert _yaw(node) == pytest.approx(75.0)
    # a bad health message: rejected, the health stays
    bad = _health(1, 0.0)
    bad.effort[2] = 2.0
    node._on_health(bad)
    assert node.sup.rejected_health == 1 and node.sup.health == 'thruster_1 dead'
    # health restored: nothing is restored automatically
    node._on_health(_health())
    assert node.sup.degraded is None and node.sup.health == 'healthy'
    assert _yaw(node) == pytest.approx(75.0) and not node.sup.env_force.frozen
    node._on_setpoint_msg(cv.setpoint_to_msg(0.0, [1.0, 2.0, 6.0, 0.0]))
    assert _yaw(node) == 0.0


def test_fault_heading_off_and_margin(node):
    assert node.set_parameters([Parameter('fault_heading', value=False)])[0].successful
    node._on_health(_health(1, 0.0))
    assert _yaw(node) == 0.0 and node.sup.fault_heading_deg is None
    node._on_setpoint_msg(cv.setpoint_to_msg(0.0, [1.0, 2.0, 6.0, math.radians(10.0)]))
    assert _yaw(node) == pytest.approx(10.0)
    # switched on while degraded: applied at once
    assert node.set_parameters([Parameter('fault_heading', value=True)])[0].successful
    assert _yaw(node) == pytest.approx(64.0)
    assert node.set_parameters([Parameter('fault_heading_margin_deg', value=30.0)])[0].successful
    assert _yaw(node) == pytest.approx(73.5)  # the sector 49..98 is narrower than 60: centre
    r = node.set_parameters([Parameter('fault_heading_margin_deg', value=120.0)])[0]
    assert not r.successful
    assert node.params['fault_heading_margin_deg'] == 30.0


def test_no_estimate_keeps_the_heading():
    n = ControllerNode(namespace=c.DEFAULT_NAMESPACE)
    try:
        n._on_health(_health(1, 0.0))
        assert (
            n.sup.health == 'thruster_1 dead' and _yaw(n) == 0.0 and n.sup.fault_heading_deg is None
        )
    finally:
        n.destroy_node()
