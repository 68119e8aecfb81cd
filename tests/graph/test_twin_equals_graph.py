"""The headless twin (rov_bringup/headless.py) equals the one-process graph: the same report, to
a relative 1e-9 in every field but the wall-clock ones, and the same 10 Hz trace."""

import pytest

from rov_bringup import headless, runs

CASES = {
    'station-keeping': ['--duration', '40'],
    'thruster-fault': ['--duration', '40', '--faults', 'thruster_dead:3@15', '--thruster-health'],
}


def _run(tmp_path, case, engine):
    rep, trace = tmp_path / f'{case}_{engine}.json', tmp_path / f'{case}_{engine}.csv'
    spec = runs.RunSpec(
        args=['--speed', '0', '--quiet'] + CASES[case],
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
