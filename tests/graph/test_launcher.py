"""The launcher as a user runs it: one process and many, report contract, clean signals."""

import importlib.machinery
import json
import math
import signal
import subprocess
import sys
import time
import types

import pytest

import rov_bringup
from rov_bringup import launcher, runs

REPORT_KEYS = {
    'controller',
    'scenario',
    'sim_time_s',
    'wall_time_s',
    'metrics_from_s',
    'ne_mean_m',
    'ne_std_m',
    'ne_max_m',
    'down_rms_m',
    'heading_rms_deg',
    'psi_hat',
    'thrust_saturation_fraction',
}


def _launch(rep, *args, timeout_s=240):
    """A fast run (--speed 0) with its report, on a DDS domain of its own."""
    return runs.RunSpec(['--speed', '0', *args], report=str(rep), timeout_s=timeout_s)


@pytest.mark.parametrize('multiprocess', [False, True], ids=['one-process', 'multiprocess'])
def test_run_writes_report(tmp_path, multiprocess):
    rep = tmp_path / 'r.json'
    trace = tmp_path / 't.csv'
    spec = _launch(rep, '--duration', '30', *(['--multiprocess'] if multiprocess else []))
    spec.trace = str(trace)
    p = runs.run(spec, capture=True)
    assert p.rc == 0, p.stdout[-3000:] + p.stderr[-3000:]
    # one status line per sim second
    assert sum(1 for ln in p.stdout.splitlines() if ln.startswith('t=')) >= 29
    r = json.loads(rep.read_text())
    assert REPORT_KEYS <= set(r)
    assert r['controller'] == 'adaptive-backstepping' and r['scenario'] == 'station-keeping'
    assert r['metrics_from_s'] == 25.0 and r['sim_time_s'] >= 30.0 - 1e-6
    assert len(r['psi_hat']) == 15
    assert 0.0 < r['ne_mean_m'] < 0.3
    assert 'shutdown: zero thrust commanded' in p.stderr
    # the allocator's first commands (before DDS discovery has its node name) are obeyed
    assert 'foreign publisher(s) on' not in p.stderr and 'ignored a ' not in p.stderr
    # the --trace CSV (written as the run goes) has every 10 Hz row and the controller's wrench
    rows = [ln.split(',') for ln in trace.read_text().splitlines()]
    head, rows = rows[0], rows[1:]
    assert len(rows) >= 295
    tau = [head.index(k) for k in ('tau_x', 'tau_y', 'tau_z', 'tau_n')]
    finite = [all(math.isfinite(float(r[i])) for i in tau) for r in rows]
    # the wrench from the engage (t = 5 s) on: at --speed 0 across processes the sim does not
    # wait for the enable service, so under CPU load the engage lands later in sim time
    first = finite.index(True) if True in finite else None
    assert first is not None and 5.0 <= float(rows[first][0]) <= (6.0 if not multiprocess else 15.0)
    assert all(finite[first:])


def test_sigterm_stops_cleanly(tmp_path):
    rep = tmp_path / 'r.json'
    with runs.start(
        _launch(rep, '--speed', '1'), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as h:
        p = h.proc
        # stop it once it runs (the first status lines), however long the start-up takes
        t_end = time.monotonic() + 120.0
        seen = 0
        while seen < 2 and time.monotonic() < t_end:
            line = p.stdout.readline()
            if not line:
                break
            seen += line.startswith('t=')
        assert seen == 2, 'no status lines'
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err[-3000:]
    assert json.loads(rep.read_text())['sim_time_s'] > 0
    assert 'Traceback' not in err


def test_bad_arguments_exit_with_usage():
    p = runs.run(runs.RunSpec(['--speed', '-2'], timeout_s=60), capture=True)
    assert p.rc == 2 and 'speed' in p.stderr
    p = runs.run(runs.RunSpec(['--scenario', 'nope'], timeout_s=60), capture=True)
    assert p.rc == 2
    p = runs.run(runs.RunSpec(['--engine', 'nope'], timeout_s=60), capture=True)
    assert p.rc == 2 and 'engine' in p.stderr


def test_the_command_line_is_a_launch_config(monkeypatch):
    """parse_args gives a LaunchConfig under the option names, with the defaults of a
    LaunchConfig(); --engine headless hands that config to rov_bringup.headless.run."""
    cfg = launcher.parse_args([])
    assert cfg == launcher.LaunchConfig() and cfg.engine == 'graph'
    argv = ['--scenario', 'paper-4.1', '--plant', '6dof', '--duration', '12', '--speed', '0',
            '--noise', 'field', '--seed', '4', '--faults', 'thruster_dead:3@60',
            'usbl_lost@100+30', '--thruster-health', '--params', 'a.yaml', '--report', 'r.json',
            '--trace', 't.csv', '--quiet', '--namespace', '/x', '--engine', 'headless']  # fmt: skip
    cfg = launcher.parse_args(argv)
    assert (cfg.scenario, cfg.plant, cfg.duration, cfg.speed, cfg.noise, cfg.seed) == (
        'paper-4.1',
        '6dof',
        12.0,
        0.0,
        'field',
        4,
    )
    assert cfg.faults == ['thruster_dead:3@60', 'usbl_lost@100+30'] and cfg.thruster_health
    assert (cfg.params, cfg.report, cfg.trace, cfg.quiet) == (['a.yaml'], 'r.json', 't.csv', True)
    assert (cfg.namespace, cfg.engine, cfg.controller) == ('/x', 'headless', None)
    seen = []
    fake = types.ModuleType('rov_bringup.headless')
    fake.__spec__ = importlib.machinery.ModuleSpec('rov_bringup.headless', None)
    fake.run = lambda c: seen.append(c) or 0
    monkeypatch.setitem(sys.modules, 'rov_bringup.headless', fake)
    # `from rov_bringup import headless` takes the package's attribute once it is imported
    # (another test in this process may have): the fake goes there too
    monkeypatch.setattr(rov_bringup, 'headless', fake, raising=False)
    assert launcher.run(cfg) == 0 and seen == [cfg]
    # a config the command line would refuse: exit 2 (one line), nothing run
    bad = launcher.LaunchConfig(engine='headless', kill=['ekf@5'])
    assert launcher.run(bad) == 2 and len(seen) == 1
    assert launcher.run(launcher.LaunchConfig(engine='headless', plant='nope')) == 2
    assert len(seen) == 1


BAD_PARAMS = {
    'out-of-range': 'max_wrench: [1.0e6, 1.0e6, 1.0e6, 1.0e6]',
    'yaml-syntax': 'K1: [0.5, 0.5',
    'wrong-type': 'K1: "fast"',
    'unknown-parameter': 'K11: [1.0, 1.0, 1.0, 1.0]',
}


@pytest.mark.parametrize('case', [*BAD_PARAMS, 'unknown-node'])
@pytest.mark.parametrize('multiprocess', [False, True], ids=['one-process', 'multiprocess'])
def test_a_bad_params_file_stops_the_launch(tmp_path, case, multiprocess):
    """--params with a value that cannot be used: exit 2, one line on stderr naming the file,
    the key and why, and no node started (nothing on stdout, no report)."""
    node = 'dp_controler' if case == 'unknown-node' else 'dp_controller'
    line = BAD_PARAMS.get(case, 'K1: [1.0, 1.0, 1.0, 1.0]')
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'/**/{node}:\n  ros__parameters:\n    {line}\n')
    rep = tmp_path / 'r.json'
    mp = ['--multiprocess'] if multiprocess else []
    p = runs.run(_launch(rep, '--duration', '5', '--params', str(bad), *mp, timeout_s=120), True)
    assert p.rc == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0], p.stderr
    assert p.stdout == '' and not rep.exists()


def test_integer_lists_are_accepted(tmp_path):
    """K1: [1, 1, 1, 10], as a ROS user writes it: the run starts and uses it."""
    ok = tmp_path / 'ints.yaml'
    ok.write_text('/**/dp_controller:\n  ros__parameters:\n    K1: [1, 1, 1, 10]\n')
    rep = tmp_path / 'r.json'
    p = runs.run(_launch(rep, '--duration', '8', '--quiet', '--params', str(ok)), capture=True)
    assert p.rc == 0, p.stdout[-2000:] + p.stderr[-2000:]
    assert '[ERROR]' not in p.stdout + p.stderr
    assert json.loads(rep.read_text())['sim_time_s'] >= 8.0 - 1e-6


def test_a_node_process_refuses_a_bad_value(tmp_path):
    """What `ros2 run rov_dp_controller controller_node --ros-args --params-file F` does with
    a value outside its declaration, and with a file rcl cannot parse: exit 2, one line."""
    for text in ('max_wrench: [1.0e6, 1.0e6, 1.0e6, 1.0e6]', 'K1: [0.5, 1]\n    K2: [1, 2.0]'):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(f'/**/dp_controller:\n  ros__parameters:\n    {text}\n')
        cmd = [sys.executable, '-c', 'from rov_dp_controller.controller_node import main; main()']
        cmd += ['--ros-args', '-r', '__ns:=/refuse', '--params-file', str(bad)]
        with runs.DomainLock() as lock:
            env = runs.domain_env(lock.domain)
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
        assert p.returncode == 2, p.stdout + p.stderr
        # one line of ours (rcl logs its own "[rcl]: Failed to parse" before it)
        errors = [
            ln for ln in p.stderr.splitlines() if ln.startswith('[ERROR] ') and '[rcl]' not in ln
        ]
        assert len(errors) == 1, p.stderr
        assert 'max_wrench' in errors[0] or 'Sequence should be of same type' in errors[0]


#: lockstep timeouts: the sim waited 0.25 s of wall time for an ack, which a loaded machine
#: (another process descheduling the graph) causes, not the suite; scripts/quiet_runs.py counts
#: them on the three nominal runs as well
LOAD_LINES = ('stepping anyway',)


@pytest.mark.parametrize(
    'args',
    [[], ['--scenario', 'paper-4.1'], ['--multiprocess']],
    ids=['station-keeping', 'paper-4.1', 'multiprocess'],
)
def test_a_nominal_run_is_quiet(tmp_path, args):
    """A nominal run prints no [WARN] or [ERROR] line: single gate rejections of the field
    profile's outliers are INFO (counted in diagnostics), one held frame of a wrench that crossed
    a frame boundary between processes is not logged, the first frame waits for the graph's
    first callbacks without a lockstep warning."""
    rep = tmp_path / 'r.json'
    p = runs.run(_launch(rep, '--duration', '30', '--quiet', *args, timeout_s=300), capture=True)
    assert p.rc == 0, p.stdout[-2000:] + p.stderr[-2000:]
    noisy = [
        ln
        for ln in (p.stdout + p.stderr).splitlines()
        if ('[WARN]' in ln or '[ERROR]' in ln) and not any(m in ln for m in LOAD_LINES)
    ]
    assert noisy == [], noisy


#: each scenario's own length (sim-s; docs/results: table1 and pe for the paper runs, table2 /
#: reproduce for the field ones); station-keeping: until Ctrl-C (0)
SCENARIO_LENGTH_S = {
    'station-keeping': 0.0,
    'paper-4.1': 300.0,
    'paper-4.2-pe': 900.0,
    'field-1': 300.0,
    'field-2': 200.0,
    'field-3-pe': 300.0,
    'saturation': 180.0,
    'dvl-gate': 150.0,
}


def test_default_duration_is_the_scenarios():
    from rov_bringup import mission

    assert {k: mission.run_duration(s) for k, s in mission.SCENARIOS.items()} == SCENARIO_LENGTH_S
    sc = mission.get_scenario('paper-4.1')
    assert mission.run_duration(sc, 12.5) == 12.5  # --duration S overrides
    assert mission.run_duration(sc, 0.0) == 0.0  # --duration 0: until Ctrl-C
    p = runs.run(runs.RunSpec(['--help'], timeout_s=60), capture=True)
    assert p.rc == 0 and 'paper-4.1 [300 s]' in p.stdout
    assert 'station-keeping [until Ctrl-C]' in p.stdout


def test_scenario_ends_by_itself(tmp_path):
    """No --duration: the run stops at the scenario's end (here paper-4.1 shortened to 6 s in the
    launcher's process) and exits 0 with the report."""
    rep = tmp_path / 'r.json'
    spec = runs.RunSpec(
        ['--scenario', 'paper-4.1', '--speed', '0', '--quiet'],
        report=str(rep),
        timeout_s=120,
        prelude='from rov_bringup import mission\n'
        'mission.get_scenario("paper-4.1").duration_s = 6.0',
    )
    p = runs.run(spec, capture=True)
    assert p.rc == 0, p.stdout[-3000:] + p.stderr[-3000:]
    r = json.loads(rep.read_text())
    assert r['scenario'] == 'paper-4.1' and r['duration_requested_s'] == 6.0
    assert 6.0 - 1e-6 <= r['sim_time_s'] < 7.0
    assert 'paper-4.1 (6 sim-s)' in p.stdout
