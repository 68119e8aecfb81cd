"""The simulator's slowly turning current (current_turn_rate_deg_s, issue 13) on a real SimNode."""

import math

import numpy as np
from rclpy.parameter import Parameter

from rov_sim.sim_node import NS, SimNode


def _node(ctx, plant, **over):
    params = dict(
        plant=plant,
        current_turn_rate_deg_s=1.0,
        current_gm_sigma=0.0,
        wait_for_nodes=[''],
        publish_clock=False,
        **over,
    )
    return SimNode(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )


def _at(node, t_s):
    node.core.k = int(round(t_s * NS / node.core.dt_ns))
    node.core._turn_current()


def test_turning_current_velocity_6dof(ctx):
    n = _node(ctx, '6dof', current_from_force=False, current_velocity_ned=[0.2, 0.0, 0.0])
    try:
        _at(n, 90.0)  # 90 deg: North -> East
        np.testing.assert_allclose(n.plant.current_velocity_ned, [0.0, 0.2, 0.0], atol=1e-9)
        _at(n, 45.0)
        c = 0.2 / math.sqrt(2.0)
        np.testing.assert_allclose(n.plant.current_velocity_ned, [c, c, 0.0], atol=1e-9)
    finally:
        n.destroy_node()


def test_turning_current_force_paper4dof(ctx):
    n = _node(ctx, 'paper4dof', current_force_ned=[50.0, 0.0, 0.0, 0.0])
    try:
        _at(n, 180.0)
        np.testing.assert_allclose(n.plant._tau_c, [-50.0, 0.0, 0.0, 0.0], atol=1e-9)
    finally:
        n.destroy_node()
