"""The launcher as a user runs it: one process and many, report contract, clean signals."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.py')
REPORT_KEYS = {'controller', 'scenario', 'sim_time_s', 'wall_time_s', 'metrics_from_s',
               'ne_mean_m', 'ne_std_m', 'ne_max_m', 'down_rms_m', 'heading_rms_deg', 'psi_hat',
               'thrust_saturation_fraction'}


def _env(domain):
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    return env


@pytest.mark.parametrize('multiprocess', [False, True], ids=['one-process', 'multiprocess'])
def test_run_writes_report(tmp_path, multiprocess):
    rep = tmp_path / 'r.json'
    domain = 150 + (os.getpid() + int(multiprocess)) % 50
    cmd = [sys.executable, LAUNCH, '--duration', '30', '--speed', '0', '--report', str(rep),
           '--domain-id', str(domain)] + (['--multiprocess'] if multiprocess else [])
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=240, env=_env(domain))
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    # one status line per sim second
    assert sum(1 for ln in p.stdout.splitlines() if ln.startswith('t=')) >= 29
    r = json.loads(rep.read_text())
    assert REPORT_KEYS <= set(r)
    assert r['controller'] == 'adaptive-backstepping' and r['scenario'] == 'station-keeping'
    assert r['metrics_from_s'] == 25.0 and r['sim_time_s'] >= 30.0 - 1e-6
    assert len(r['psi_hat']) == 15
    assert 0.0 < r['ne_mean_m'] < 0.3
    assert 'shutdown: zero thrust commanded' in p.stderr


def test_sigterm_stops_cleanly(tmp_path):
    rep = tmp_path / 'r.json'
    domain = 200 + os.getpid() % 30
    p = subprocess.Popen([sys.executable, LAUNCH, '--speed', '0', '--report', str(rep),
                          '--domain-id', str(domain), '--quiet'],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=_env(domain))
    time.sleep(6.0)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err[-3000:]
    assert json.loads(rep.read_text())['sim_time_s'] > 0
    assert 'Traceback' not in err


def test_bad_arguments_exit_with_usage():
    p = subprocess.run([sys.executable, LAUNCH, '--speed', '-2'], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2 and 'speed' in p.stderr
    p = subprocess.run([sys.executable, LAUNCH, '--scenario', 'nope'], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 2
