"""The headless twin (rov_bringup/headless.py) equals the one-process graph: the same report, to
a relative 1e-9 in every field but the wall-clock ones, and the same 10 Hz trace."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.py')


def _run(tmp_path, name, args, engine):
    rep, trace = tmp_path / f'{name}_{engine}.json', tmp_path / f'{name}_{engine}.csv'
    domain = 150 + os.getpid() % 50
    cmd = [sys.executable, LAUNCH, '--speed', '0', '--quiet', '--report', str(rep)]
    cmd += ['--trace', str(trace), '--domain-id', str(domain), '--engine', engine] + args
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return json.loads(rep.read_text()), trace.read_text()


CASES = {
    'station-keeping': ['--duration', '40'],
    'thruster-fault': ['--duration', '40', '--faults', 'thruster_dead:3@15', '--thruster-health'],
}


@pytest.mark.parametrize('case', list(CASES))
def test_twin_equals_graph(tmp_path, case):
    from rov_bringup import headless

    graph, graph_trace = _run(tmp_path, case, CASES[case], 'graph')
    twin, twin_trace = _run(tmp_path, case, CASES[case], 'headless')
    assert graph['samples'] > 700 and graph['ne_mean_m'] is not None
    assert headless.differences(graph, twin) == []
    assert twin_trace == graph_trace
