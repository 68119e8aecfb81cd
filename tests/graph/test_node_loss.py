"""Fault drill of the --multiprocess suite (issue "Faults survived"): kill -9 a node process; the
thrust is zero within 0.5 s (sim time, measured on the sim's thrusters/applied), the launcher
respawns the node, and with --on-node-loss hold DP re-engages on the current position."""

import json

import numpy as np
import pytest

from rov_bringup import runs


@pytest.mark.parametrize('node', ['thrust_allocator', 'ekf'])
def test_kill_9_zero_thrust_respawn_and_hold(tmp_path, node):
    rep = tmp_path / 'r.json'
    trace = tmp_path / 'trace.csv'
    # --speed 2, not 0: at --speed 0 the sim would race ahead while the node process starts
    args = ['--multiprocess', '--speed', '2', '--duration', '100', '--quiet',
            '--kill', f'{node}@12', '--on-node-loss', 'hold']  # fmt: skip
    spec = runs.RunSpec(args, report=str(rep), trace=str(trace), timeout_s=300)
    p = runs.run(spec, capture=True)
    out = p.stdout + p.stderr
    assert p.rc == 0, out[-4000:]
    assert f'node {node} respawned' in out
    loss = json.loads(rep.read_text())['node_loss']
    (kill,) = loss['kills']
    assert kill['node'] == node and kill['t_kill'] >= 12.0
    assert kill['zero_after_s'] is not None and kill['zero_after_s'] <= 0.5, kill
    texts = [e[2] for e in loss['events']]
    assert any(t.startswith('dp hold: holding') for t in texts), texts
    i_hold = next(i for i, t in enumerate(texts) if t.startswith('dp hold: holding'))
    hold = loss['events'][i_hold]
    # DP re-engages only after the plant has integrated zero thrust (a respawned allocator can be
    # back within the sim's command timeout: the interlock in NodeLossResponse)
    i_zero = next(i for i, t in enumerate(texts) if t.startswith('thrust zero'))
    assert i_zero < i_hold, loss['events']
    back = next(e for e in loss['events'] if e[2] == f'node {node} respawned')
    # the respawned process imports, warms its kernels and (the EKF) waits for its first fixes:
    # real seconds, more on a loaded machine, so the bound is on the wall clock, and the sim
    # (at twice real time) drifts meanwhile: 73 sim-s (36 wall-s) allowed, then the hold checked
    assert hold[0] > back[0]
    wall = hold[1] - back[1]
    assert hold[0] < 85.0, (
        f'DP holding at {hold[0]} s of 100, {wall:.1f} s wall after the respawn',
        loss['events'],
    )
    tr = np.genfromtxt(trace, delimiter=',', names=True)
    m = tr['t'] >= hold[0] + 10.0  # the brake from the drift, then station keeping
    err = np.hypot(tr['n'][m] - tr['sp_n'][m], tr['e'][m] - tr['sp_e'][m])
    assert len(err) > 20 and float(np.mean(err)) < 0.5, float(np.mean(err))
