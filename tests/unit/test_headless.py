"""The headless twin (rov_bringup/headless.py) without ROS: a short station keeping run imports no
rclpy and gives a sane report and trace; the report comparison names what differs."""

import json
import os
import subprocess
import sys

import pytest

SCRIPT = """
import json, sys
from types import SimpleNamespace
from rov_bringup import headless
cfg = SimpleNamespace(scenario='station-keeping', plant=None, controller=None, duration=30.0,
                      speed=0.0, noise=None, seed=1, faults=[], thruster_health=False, params=[],
                      report=sys.argv[1], trace=sys.argv[2], quiet=True, namespace='/rov')
assert headless.run(cfg) == 0
print(json.dumps(sorted(m for m in sys.modules if m.startswith('rclpy'))))
"""


@pytest.fixture(scope='module')
def short_run(tmp_path_factory):
    d = tmp_path_factory.mktemp('headless')
    rep, trace = d / 'r.json', d / 't.csv'
    p = subprocess.run(
        [sys.executable, '-c', SCRIPT, str(rep), str(trace)],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, PYTHONWARNINGS='ignore'),
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    return json.loads(p.stdout.splitlines()[-1]), json.loads(rep.read_text()), trace.read_text()


def test_imports_no_rclpy(short_run):
    assert short_run[0] == []


def test_a_sane_report(short_run):
    rep = short_run[1]
    assert rep['scenario'] == 'station-keeping' and rep['controller'] == 'adaptive-backstepping'
    assert rep['sim_time_s'] == pytest.approx(30.0) and rep['metrics_from_s'] == 25.0
    assert rep['samples'] == 251  # 25.00 .. 30.00 s at 50 Hz
    assert 0.0 < rep['ne_mean_m'] < 0.3 and rep['heading_rms_deg'] < 3.0
    assert 0.0 < rep['thrust_absmax'] < 1.0 and len(rep['psi_hat']) == 15
    assert rep['ekf_sensors']['usbl']['accepted'] >= 25  # 1 Hz fixes, the last one delayed
    assert rep['multiprocess'] is False and rep['duration_requested_s'] == 30.0


def test_a_trace_at_10_hz(short_run):
    lines = short_run[2].splitlines()
    assert lines[0].startswith('t,n,e,d,psi,') and lines[0].endswith(',metrics_from_s')
    assert len(lines) == 1 + 301
    assert lines[-1].startswith('30,')


def test_differences_names_fields_and_skips_the_wall_clock():
    from rov_bringup import headless

    a = {'ne_mean_m': 0.05, 'wall_time_s': 3.0, 'l2': [1.0, 2.0], 'ekf': {'n': 3}, 'c': 'x'}
    b = {'ne_mean_m': 0.05 * (1 + 1e-12), 'wall_time_s': 9.0, 'l2': [1.0, 2.1], 'ekf': {'n': 4}}
    assert headless.differences(a, b) == [
        ('c', 'x', '<missing>'),
        ('ekf.n', 3, 4),
        ('l2[1]', 2.0, 2.1),
    ]


def test_graph_only_options_are_refused():
    from types import SimpleNamespace

    from rov_bringup import headless

    cfg = SimpleNamespace(scenario='station-keeping', duration=None, multiprocess=False)
    assert 'needs a length' in headless.problem(cfg)
    cfg = SimpleNamespace(scenario='paper-4.1', duration=None, multiprocess=True)
    assert '--multiprocess needs the graph' in headless.problem(cfg)
