"""Service bursts: every request of a burst of unawaited calls is answered.

rclpy's default services QoS keeps the last 10 requests (and responses): of 50 unawaited
``dp/enable`` calls only 10 used to be answered, the rest waited forever. The contract's
QOS_SERVICE (depth 100) is used by every service and client of the suite."""

import time

import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from rov_dp_controller.allocator_node import AllocatorNode
from rov_dp_controller.controller_node import ControllerNode
from rov_msgs_py import contract as c

NS = '/burst_test'
BURST = 50


@pytest.fixture(scope='module')
def nodes(ctx):
    ctrl = ControllerNode(namespace=NS, context=ctx)
    alloc = AllocatorNode(namespace=NS, context=ctx)
    probe = Node('burst_probe', namespace=NS, context=ctx, start_parameter_services=False)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (ctrl, alloc, probe):
        ex.add_node(n)
    yield ex, probe
    ex.shutdown()
    for n in (probe, alloc, ctrl):
        n.destroy_node()


def _burst(ex, probe, srv_type, name, request, n=BURST, timeout_s=20.0):
    """n unawaited calls on one client, then spin until all are answered -> answered count."""
    cli = probe.create_client(srv_type, name, qos_profile=c.QOS_SERVICE)
    try:
        t_end = time.monotonic() + 10.0
        while not cli.service_is_ready() and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        assert cli.service_is_ready(), f'{name} not available'
        futures = [cli.call_async(request) for _ in range(n)]
        t_end = time.monotonic() + timeout_s
        while not all(f.done() for f in futures) and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        return sum(1 for f in futures if f.done() and f.result() is not None)
    finally:
        probe.destroy_client(cli)


def test_burst_of_dp_enable_calls_all_answered(nodes):
    ex, probe = nodes
    assert _burst(ex, probe, SetBool, c.SRV_DP_ENABLE, SetBool.Request(data=False)) == BURST
    # dp/enable true without odometry: refused, but answered, every one
    assert _burst(ex, probe, SetBool, c.SRV_DP_ENABLE, SetBool.Request(data=True)) == BURST


def test_burst_of_dp_hold_and_thruster_gate_calls_all_answered(nodes):
    ex, probe = nodes
    assert _burst(ex, probe, Trigger, c.SRV_DP_HOLD, Trigger.Request()) == BURST
    req = SetBool.Request(data=True)
    assert _burst(ex, probe, SetBool, c.SRV_THRUSTERS_ENABLE, req) == BURST
