"""A dead thruster, flagged on thrusters/health: the whole suite in one process on sim time.

Thruster 2 (horizontal) dies at t = 5 s (the sim's ``faults`` parameter) and the sim flags it on
``thrusters/health`` (``publish_thruster_health``): the allocator re-allocates over the other
five and commands 0 to thruster 2. Then the allocator's and the sim's input checks: a malformed
health message and a bad fault spec are rejected and change nothing.

That the vehicle keeps station on the five (60 s in the 50/50 N current) runs on the headless
twin (tests/unit/test_closed_loop_twin.py, the same checks): the re-allocation lives in the cores
and the twin equals the graph, also with a thruster fault (tests/graph/test_twin_equals_graph.py).
"""

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from rov_bringup import mission, suite
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv


@pytest.fixture
def graph():
    sc = mission.get_scenario('station-keeping')
    per_node = suite.scenario_overrides(
        sc,
        noise='field',
        seed=1,
        speed=0.0,
        extra={c.NODE_SIM: {'faults': ['thruster_dead:2@5'], 'publish_thruster_health': True}},
    )
    s = suite.InProcessSuite(sc, per_node, duration_s=0.0)
    probe = Node('fault_probe', namespace=c.DEFAULT_NAMESPACE, start_parameter_services=False)
    cmds = []
    probe.create_subscription(
        JointState,
        c.TOPIC_THRUSTER_CMD,
        lambda m: cmds.append(cv.thruster_command_from_msg(m)),
        c.QOS_COMMAND,
    )
    s.add_node(probe)
    yield s, probe, cmds
    probe.destroy_node()
    s.close()


def test_dead_thruster_flagged_and_bad_inputs_rejected(graph):
    s, probe, cmds = graph
    sim = s.nodes[c.NODE_SIM]
    alloc = s.nodes[c.NODE_ALLOCATOR]
    assert s.spin_until_sim_time(10.0, wall_timeout_s=120)
    assert alloc.health == 'thruster_2 dead'
    late = [u for t, u in cmds if t >= 5.1]
    assert len(late) > 200 and all(u[1] == 0.0 for u in late)  # 0 to the dead thruster
    assert any(np.any(u != 0.0) for u in late)  # DP on (from 5 s) on the other five
    assert sim.plant.thrust[1] == 0.0

    # a malformed health message: rejected, the previous health stays
    pub = probe.create_publisher(JointState, c.TOPIC_THRUSTER_HEALTH, c.QOS_LATCHED)
    bad = cv.thruster_health_to_msg(0.0, np.ones(6))
    bad.effort[3] = float('nan')
    pub.publish(bad)
    assert s.spin_until(lambda: alloc.rejected_health == 1, wall_timeout_s=10)
    assert alloc.health == 'thruster_2 dead'
    assert alloc.pipe.alloc.unavailable[1]

    # a bad fault spec: rejected with its reason, the schedule stays
    res = sim.set_parameters([Parameter('faults', value=['thruster_dead:9@5'])])[0]
    assert not res.successful and 'thruster 1..6' in res.reason
    assert sim.params['faults'] == ['thruster_dead:2@5']
    assert [f.spec() for f in sim.faults.faults] == ['thruster_dead:2@5']
