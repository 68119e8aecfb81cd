"""The headless twin (rov_bringup/headless.py) equals the one-process graph: the same report, to
a relative 1e-9 in every field but the wall-clock ones, and the same 10 Hz trace; with the net
and the forward DVL (issue 28) also the report's net section (the beams through the EKF node's
estimator: locks, losses, the estimates against the truth), a lost lock included."""

import pytest

from rov_bringup import headless, runs

CASES = {
    'station-keeping': ['--duration', '40'],
    'thruster-fault': ['--duration', '40', '--faults', 'thruster_dead:3@15', '--thruster-health'],
    'forward-dvl': ['--duration', '40', '--plant', '6dof', '--faults', 'dvlf_lost@20+5'],
}
#: the forward DVL case's sim parameters: the net on, the vehicle 2.5 m from it
NET_PARAMS = """/**/sim:
  ros__parameters:
    dvl_forward: true
    initial_pose: [22.5, 0.0, 5.0, 0.0]
"""


def _run(tmp_path, case, engine):
    rep, trace = tmp_path / f'{case}_{engine}.json', tmp_path / f'{case}_{engine}.csv'
    extra = []
    if case == 'forward-dvl':
        p = tmp_path / 'net.yaml'
        p.write_text(NET_PARAMS)
        extra = ['--params', str(p)]
    spec = runs.RunSpec(
        args=['--speed', '0', '--quiet'] + CASES[case] + extra,
        engine=engine,
        report=str(rep),
        trace=str(trace),
        timeout_s=600,
    )
    res = runs.run(spec, capture=True)
    assert res.status == 'ok', res.stdout[-3000:] + res.stderr[-3000:]
    return res.report, trace.read_text()


@pytest.mark.parametrize('case', list(CASES))
def test_twin_equals_graph(tmp_path, case):
    graph, graph_trace = _run(tmp_path, case, 'graph')
    twin, twin_trace = _run(tmp_path, case, 'headless')
    assert graph['samples'] == 751 and graph['ne_mean_m'] is not None  # 25 .. 40 s at 50 Hz
    assert headless.differences(graph, twin) == []
    assert twin_trace == graph_trace
    if case == 'forward-dvl':  # the net section is there and shows the lost lock
        n = graph['net']
        assert (n['locks'], n['losses'], n['contacts']) == (2, 1, 0)
        assert n['estimates'] > 100 and n['distance_err_rms_m'] < 0.02
    else:
        assert 'net' not in graph
