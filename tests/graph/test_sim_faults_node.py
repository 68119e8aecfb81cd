"""The sim node's fault wiring (faults / publish_thruster_health) on a real SimNode, stepped by
hand: thruster faults reach the plant's thrust, sensor faults the published messages, the truth
health goes out when flagged, and a bad spec list is rejected."""

import numpy as np
from rclpy.parameter import Parameter

from rov_msgs_py import convert, wire
from rov_sim.sim_node import NS, SimNode


def _node(ctx, **over):
    params = dict(wait_for_nodes=[''], publish_clock=False, noise='none', **over)
    return SimNode(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )


def _record(pub):
    out = []
    pub.publish = out.append
    return out


def _run_to(node, t_s):
    while node.sim_time_ns < int(round(t_s * NS)):
        node._publish(node.core.frame(), 0)


def test_thruster_faults_reach_the_plant_and_health_is_flagged(ctx):
    n = _node(
        ctx,
        faults=['thruster_dead:1@1', 'thruster_stuck:2=0.5@1', 'thruster_efficiency:3=0.5@1+1'],
        publish_thruster_health=True,
        command_timeout_s=60.0,  # the hand-set command stays fresh (the default 0.4 s would not)
    )
    try:
        health = _record(n.pub_health)
        u = np.full(6, 0.2)
        n.core.on_command(0, u)
        f_ok = n.core.vehicle.normalized_to_thrust(u)
        _run_to(n, 0.5)
        n.core.on_command(n.sim_time_ns, u)
        np.testing.assert_array_equal(n.plant.thrust, f_ok)
        _run_to(n, 1.5)
        n.core.on_command(n.sim_time_ns, u)
        _run_to(n, 1.52)
        f = n.plant.thrust
        assert f[0] == 0.0
        assert f[1] == n.core.vehicle.normalized_to_thrust(np.full(6, 0.5))[1]
        assert f[2] == 0.5 * f_ok[2]
        np.testing.assert_array_equal(f[3:], f_ok[3:])
        _run_to(n, 2.5)
        n.core.on_command(n.sim_time_ns, u)
        _run_to(n, 2.52)
        assert n.plant.thrust[2] == f_ok[2]  # the efficiency window ended
        got = [convert.thruster_health_from_msg(m) for m in health]
        assert len(got) == 3  # healthy at start, the faults, the end of the efficiency one
        np.testing.assert_array_equal(got[1][1], [0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
        np.testing.assert_array_equal(got[1][2], [0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
        np.testing.assert_array_equal(got[2][1], [0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
        assert got[1][0] == 1.0
    finally:
        n.destroy_node()


def test_sensor_faults_reach_the_messages_and_bad_specs_are_rejected(ctx):
    n = _node(ctx, faults=['usbl_lost@2+2', 'compass_step=10@1', 'clock_offset:dvl=-0.1@0'])
    try:
        usbl, compass, dvl = _record(n.pub_usbl), _record(n.pub_compass), _record(n.pub_dvl)
        _run_to(n, 6.0)
        # the sim publishes its sensors in wire form (rov_msgs_py.wire)
        t_usbl = [wire.usbl_from_cdr(m)[0] for m in usbl]
        assert [round(t) for t in t_usbl] == [0, 1, 4, 5, 6]  # none taken in [2, 4)
        yaws = [wire.compass_from_cdr(m)[1] for m in compass]
        assert abs(np.degrees(yaws[0])) < 1e-9 and abs(np.degrees(yaws[-1]) - 10.0) < 1e-6
        t_dvl = [wire.dvl_from_cdr(m)[0] for m in dvl]
        assert abs(t_dvl[1] - 0.1) < 1e-9  # taken at 0.2 s, stamped 0.1 s
        res = n.set_parameters([Parameter('faults', value=['usbl_lost@2+2', 'dvl_lost'])])[0]
        assert not res.successful and 'not of the form' in res.reason
        assert [f.spec() for f in n.faults.faults][0] == 'usbl_lost@2+2'
        assert n.set_parameters([Parameter('faults', value=[''])])[0].successful
        assert n.faults.faults == []
    finally:
        n.destroy_node()


def test_no_fault_no_injector(ctx):
    n = _node(ctx)
    try:
        assert n.faults is None
        assert n.plant._gain is None
    finally:
        n.destroy_node()


def test_run_time_schedule_change_restores_the_thrusters(ctx):
    n = _node(ctx, faults=['thruster_dead:1@0'])
    try:
        u = np.full(6, 0.2)
        n.core.on_command(0, u)
        _run_to(n, 0.1)
        assert n.plant.thrust[0] == 0.0
        # a sensor fault only: the thruster comes back
        assert n.set_parameters([Parameter('faults', value=['dvl_lost@0'])])[0].successful
        n.core.on_command(n.sim_time_ns, u)
        _run_to(n, 0.2)
        assert n.plant.thrust[0] == n.core.vehicle.normalized_to_thrust(u)[0]
        assert n.plant._gain is None
    finally:
        n.destroy_node()
