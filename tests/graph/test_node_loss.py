"""Fault drill of the --multiprocess suite (issue "Faults survived"): kill -9 a node process; the
thrust is zero within 0.5 s (sim time, measured on the sim's thrusters/applied), the launcher
respawns the node, and with --on-node-loss hold DP re-engages on the current position."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(ROOT, 'scripts', 'launch.py')


@pytest.mark.parametrize('node', ['thrust_allocator', 'ekf'])
def test_kill_9_zero_thrust_respawn_and_hold(tmp_path, node):
    rep = tmp_path / 'r.json'
    domain = 110 + (os.getpid() + len(node)) % 30
    # --speed 2, not 0: at --speed 0 the sim would race ahead while the node process starts
    cmd = [sys.executable, LAUNCH, '--multiprocess', '--speed', '2', '--duration', '40',
           '--domain-id', str(domain), '--report', str(rep), '--quiet',
           '--kill', f'{node}@12', '--on-node-loss', 'hold']  # fmt: skip
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out[-4000:]
    assert f'node {node} respawned' in out
    loss = json.loads(rep.read_text())['node_loss']
    (kill,) = loss['kills']
    assert kill['node'] == node and kill['t_kill'] >= 12.0
    assert kill['zero_after_s'] is not None and kill['zero_after_s'] <= 0.5, kill
    texts = [e[2] for e in loss['events']]
    assert any(t.startswith('dp hold: holding') for t in texts), texts
    hold_t = next(e[0] for e in loss['events'] if e[2].startswith('dp hold'))
    # respawn (about 3 s wall of imports) + the EKF's first fixes, at twice real time
    assert hold_t < 12.0 + 20.0, loss['events']
    final = json.loads(rep.read_text())
    assert final['ne_mean_m'] < 0.5, final['ne_mean_m']
