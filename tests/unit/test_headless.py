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


def test_parameters_as_the_nodes_get_them(tmp_path):
    from rov_bringup import headless, mission, suite

    per_node = suite.run_overrides(mission.get_scenario('paper-4.1'), seed=7, plant='6dof')
    mine = tmp_path / 'mine.yaml'
    mine.write_text('/**/dp_controller:\n  ros__parameters:\n    K2: [1, 2, 3, 4]\n')
    v = headless.resolve(per_node, [str(mine)])
    assert v['sim']['seed'] == 7 and v['sim']['plant'] == '6dof' and v['sim']['paused'] is True
    assert v['sim']['noise'] == 'none'  # the scenario's
    assert v['thrust_allocator']['thrust_curve'] == 'vehicle'  # the 6-DOF plant's extras
    ctl = v['dp_controller']
    assert ctl['K1'] == [5.0, 5.0, 5.0, 1.0]  # the scenario's gains over controller.yaml
    assert ctl['K2'] == [1.0, 2.0, 3.0, 4.0] and all(isinstance(x, float) for x in ctl['K2'])
    assert ctl['odometry_topic'] == 'ground_truth/odometry'
    assert v['ekf']['usbl.gate'] == 16.266  # ekf.yaml
    assert v['operator']['status_period_s'] == 1.0  # the default: no file sets it
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/dp_controller:\n  ros__parameters:\n    K1: [0.5, 0.5, 1, 1000.0]\n')
    with pytest.raises(headless.ParameterProblems, match='K1: 1000.0 is above the maximum'):
        headless.resolve(per_node, [str(bad)])
