"""rov_bringup.runs without a run: the domain lock, the launcher's command line of a RunSpec, the
report and trace loaders (that it is the one module that starts the launcher and assigns
ROS_DOMAIN_ID: test_layout.py)."""

import os
import subprocess
import sys

import pytest

from rov_bringup import engines, runs

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_a_locked_domain_is_not_given_twice_even_across_processes(tmp_path, monkeypatch):
    monkeypatch.setattr(runs, 'LOCK_DIR', str(tmp_path))
    with runs.DomainLock(220, 2) as a, runs.DomainLock(220, 2) as b:
        assert {a.domain, b.domain} == {220, 221}
        with pytest.raises(RuntimeError, match='no free ROS_DOMAIN_ID'):
            runs.DomainLock(220, 2, wait_s=0.0).__enter__()
        # another process sees the same locks
        code = (
            'import sys; from rov_bringup import runs; runs.LOCK_DIR = sys.argv[1]\n'
            'with runs.DomainLock(220, 3, wait_s=0.0) as c: print(c.domain)'
        )
        out = subprocess.run([sys.executable, '-c', code, str(tmp_path)], capture_output=True,
                             text=True, check=True).stdout  # fmt: skip
        assert out.strip() == '222'
    with runs.DomainLock(220, 2) as c:  # released on exit
        assert c.domain == 220
    # the span never reaches past the last ROS 2 domain id of a host (232)
    with runs.DomainLock(232, 10) as d:
        assert d.domain == 232 and d.span == 1


def test_domain_env_and_use_domain():
    env = runs.domain_env(7, {'ROS_DOMAIN_ID': '3', 'PATH': '/bin'}, EXTRA='x')
    assert env == {'ROS_DOMAIN_ID': '7', 'PATH': '/bin', 'EXTRA': 'x',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}  # fmt: skip
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    runs.use_domain(None, env)
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    runs.use_domain(12, env)
    assert env['ROS_DOMAIN_ID'] == '12'


def test_command_of_a_spec(tmp_path):
    spec = runs.RunSpec(['--scenario', 'paper-4.1'], report='r.json', trace='t.csv')
    assert runs.command(spec, 150) == [
        sys.executable, '-m', 'rov_bringup.launcher', '--scenario', 'paper-4.1',
        '--domain-id', '150', '--report', 'r.json', '--trace', 't.csv',
    ]  # fmt: skip
    spec = runs.RunSpec(['--quiet'], engine='headless', python='/py')
    assert runs.command(spec, 9) == ['/py', '-m', 'rov_bringup.launcher', '--quiet',
                                     '--engine', 'headless', '--domain-id', '9']  # fmt: skip
    cmd = runs.command(runs.RunSpec(prelude='X = 1'), 9)
    assert cmd[1] == '-c' and cmd[2].startswith('X = 1\n') and 'launcher import main' in cmd[2]
    # another checkout: its .venv; from before rov_bringup.launcher, its scripts/launch.py
    old = tmp_path / 'old'
    cmd = runs.command(runs.RunSpec(tree=str(old)), 9)
    assert cmd[:2] == [str(old / '.venv/bin/python'), str(old / 'scripts/launch.py')]
    new = tmp_path / 'new'
    (new / 'ros2_ws/src/rov_bringup/rov_bringup').mkdir(parents=True)
    (new / 'ros2_ws/src/rov_bringup/rov_bringup/launcher.py').write_text('')
    cmd = runs.command(runs.RunSpec(tree=str(new)), 9)
    assert cmd[:3] == [str(new / '.venv/bin/python'), '-m', 'rov_bringup.launcher']
    cmd = runs.command(runs.RunSpec(launcher='/inst/lib/rov_bringup/launch'), 9)
    assert cmd[:2] == [sys.executable, '/inst/lib/rov_bringup/launch']


def test_status_of_a_run():
    assert runs.status_of(0, False, {'a': 1}, True) == 'ok'
    assert runs.status_of(0, False, None, False) == 'ok'
    assert runs.status_of(0, False, None, True) == 'no-report'
    assert runs.status_of(2, False, None, True) == 'error'
    assert runs.status_of(-9, False, None, True) == 'killed'
    assert runs.status_of(-15, True, {'a': 1}, True) == 'timeout'


def test_load_report_and_trace(tmp_path):
    assert runs.load_report(tmp_path / 'none.json') is None
    (tmp_path / 'bad.json').write_text('{')
    assert runs.load_report(tmp_path / 'bad.json') is None
    (tmp_path / 'r.json').write_text('{"ne_mean_m": 0.05}')
    assert runs.load_report(tmp_path / 'r.json') == {'ne_mean_m': 0.05}
    (tmp_path / 't.csv').write_text('t,n\n0.0,1.5\n0.1,2.5\n')
    tr = runs.load_trace(str(tmp_path / 't.csv'))
    assert list(tr) == ['t', 'n'] and list(tr['n']) == [1.5, 2.5]
    (tmp_path / 'h.csv').write_text('t,n\n')
    assert runs.load_trace(str(tmp_path / 'h.csv')) is None


def test_the_engine_a_run_logged(tmp_path):
    assert runs.logged_engine(tmp_path / 'none.log') is None
    (tmp_path / 'h.log').write_text(
        '[launch] report written to r.json: ne_mean_m=0.04 heading_rms_deg=0.5 sim 30.0 s in '
        '4.3 s wall (headless)\n'
    )
    assert runs.logged_engine(tmp_path / 'h.log') == 'headless'
    (tmp_path / 'g.log').write_text('[launch] 0 lockstep timeouts\n')
    assert runs.logged_engine(tmp_path / 'g.log') == 'graph'


def test_a_batch_runs_on_its_engine_or_on_the_one_an_item_names(tmp_path, monkeypatch):
    seen = []

    def fake_run_many(specs, jobs, on_start, on_done):
        seen.extend((s.args[0], s.engine) for s in specs)
        return [runs.RunResult(0, 'ok', {}, 0.0, 0, []) for _ in specs]

    monkeypatch.setattr(runs, 'run_many', fake_run_many)
    rcs = runs.execute([('a', ['x']), ('b', ['y'], 'graph')], 1, str(tmp_path), 't',
                       engine='headless')  # fmt: skip
    assert seen == [('x', 'headless'), ('y', 'graph')] and rcs == {'a': 0, 'b': 0}


def test_the_twin_runs_a_case_unless_only_the_graph_can_show_it():

    base = ['--duration', '30', '--faults', 'thruster_dead:3@6', '--thruster-health']
    assert engines.case_engine('headless', base) == ('headless', None)
    assert engines.case_engine('graph', base) == ('graph', None)
    for extra, opt in (
        (['--multiprocess', '--kill', 'ekf@6'], '--multiprocess'),
        (['--record', 'r.mcap'], '--record'),
        (['--vehicle', 'bridge', '--bridge-config', 'b.yaml'], '--vehicle bridge'),
    ):
        eng, why = engines.case_engine('headless', base + extra)
        assert eng == 'graph' and opt in why, (extra, why)
    # a scenario without a length: the twin needs one
    assert engines.case_engine('headless', ['--scenario', 'station-keeping'])[0] == 'graph'
