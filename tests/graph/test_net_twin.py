"""A short net_follow case (the forward DVL's beams -> the EKF node's net-relative estimator ->
net/locked, net/relative -> the controller's net mode) gives the same per-frame log headless as
on the one-process graph: every ground truth with the dp/state it saw (the net fields
included), every dp/wrench, every answer, through a lost lock (rov_bringup.net.runner)."""

import dataclasses

import pytest

from rov_bringup.net import cases, runner

pytestmark = pytest.mark.graph


def _short_case():
    E = cases.E
    base = cases.CASES['lost-lock']
    return dataclasses.replace(
        base,
        name='twin-net-follow',
        duration_s=36.0,
        events=[E(cases.NET_T, 'param', (('net_speed', 0.2), ('mode', 'net_follow')))],
        beam_faults=[(24.0, 28.0)],
    )


def test_net_twin_equals_graph():
    case = _short_case()
    twin, twin_log = runner.run_headless(case, 'paper4dof')
    graph, graph_log = runner.run_graph(case, 'paper4dof')
    assert len(twin_log.truth) == len(graph_log.truth) > 1500
    assert [o[:3] for o in graph['outcomes']] == [o[:3] for o in twin['outcomes']]
    assert all(o[2] for o in twin['outcomes'])
    assert graph_log.modes == twin_log.modes and 'net_follow' in twin_log.modes
    states = set(twin_log.net_states)
    assert {'approach', 'follow', 'lost'} <= states, states
    assert graph_log.net_states == twin_log.net_states
    assert graph_log.wrench == twin_log.wrench
    # from 1 s on (the EKF's first estimate reaches the graph's operator a frame later:
    # tests/graph/test_missions_twin.py)
    assert [r for r in graph_log.truth if r[0] >= 1.0] == [r for r in twin_log.truth if r[0] >= 1.0]
    assert [r for r, t in zip(graph_log.net_rows, graph_log.truth) if t[0] >= 1.0] == [
        r for r, t in zip(twin_log.net_rows, twin_log.truth) if t[0] >= 1.0
    ]
