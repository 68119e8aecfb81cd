"""A short mission case (scripted flying through the standard interfaces) gives the same per-frame
log headless as on the one-process graph: every ground truth with the dp/state it saw, every
dp/wrench, every answer (rov_bringup.missions.runner, issue 26)."""

import dataclasses

import pytest

from rov_bringup.missions import cases, runner

pytestmark = pytest.mark.graph


def _short_case():
    E = cases.E
    base = cases.CASES['goto-speed-limit']
    return dataclasses.replace(
        base,
        name='twin-goto-assisted',
        duration_s=24.0,
        events=[
            E(8.0, 'param', (('goto_speed', 0.3),)),
            E(9.0, 'goto', (2.0, 0.5, 5.0, 10.0)),
            E(15.0, 'mode', ('assisted', True, False)),
            E(16.0, 'cmd_vel', (0.2, 0.0, 0.0, 0.05, 3.0)),
            E(21.0, 'hold'),
        ],
    )


def test_mission_twin_equals_graph():
    case = _short_case()
    twin, twin_log = runner.run_headless(case, 'paper4dof')
    graph, graph_log = runner.run_graph(case, 'paper4dof')
    assert len(twin_log.truth) == len(graph_log.truth) > 1000
    assert [o[:3] for o in graph['outcomes']] == [o[:3] for o in twin['outcomes']]
    assert all(o[2] for o in twin['outcomes'])  # every action taken
    assert graph_log.modes == twin_log.modes and 'assisted' in twin_log.modes
    assert graph_log.wrench == twin_log.wrench
    # every row from 1 s on: the first dp/state that carries an estimate (the EKF's first
    # output, 0.5 s, DP still off) reaches the graph's operator one frame later than the twin's
    # (its estimate_* columns at 0.52 s; measured, the only difference)
    assert [r for r in graph_log.truth if r[0] >= 1.0] == [r for r in twin_log.truth if r[0] >= 1.0]
    n = sum(r[0] < 1.0 for r in twin_log.truth)
    assert [r[:21] for r in graph_log.truth[:n]] == [r[:21] for r in twin_log.truth[:n]]
