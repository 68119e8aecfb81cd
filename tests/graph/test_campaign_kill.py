"""A 40-run campaign (scripts/campaign.py, local workers) in which one worker process (a
launch.py run) is killed mid-run: the campaign finishes and reports 40 results, the interrupted
run re-run (or recorded as failed), none lost; run again, it runs nothing (resumable)."""

import json
import os
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAMPAIGN = os.path.join(ROOT, 'scripts', 'campaign.py')
N = 40


def _cmd(tmp_path, out):
    camp = tmp_path / 'c.yaml'
    camp.write_text(
        f'name: kill40\nscenarios: [station-keeping]\nseeds: {{first: 1, count: {N}}}\n'
        'duration: 1\ntimeout_s: 120\n'
    )
    return [sys.executable, CAMPAIGN, str(camp), '--out', str(out), '--workers', '2',
            '--domain-base', '210', '--domain-span', '10', '--no-progress']  # fmt: skip


def _alive(pid):
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:  # a zombie is not a running run
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except OSError:
        return False


def test_killed_worker_loses_no_run(tmp_path):
    out = tmp_path / 'store'
    js = tmp_path / 'c.json'
    p = subprocess.Popen(_cmd(tmp_path, out) + ['--json', str(js)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)  # fmt: skip
    killed = None
    t_end = time.monotonic() + 300
    try:
        while killed is None and time.monotonic() < t_end and p.poll() is None:
            time.sleep(0.2)
            recs = set(os.listdir(out / 'records')) if (out / 'records').exists() else set()
            if len(recs) < 3:
                continue
            for rid in sorted(os.listdir(out / 'runs')):
                pidf = out / 'runs' / rid / 'pid'
                if rid + '.json' in recs or not pidf.exists():
                    continue
                try:
                    pid = int(pidf.read_text())
                except ValueError:
                    continue
                if _alive(pid):
                    os.kill(pid, signal.SIGKILL)
                    # a run that wrote its record between the listing and the kill had finished
                    # (a headless run of 1 sim-s is quick): not caught in flight, try another
                    if not (out / 'records' / f'{rid}.json').exists():
                        killed = rid
                    break
        _, err = p.communicate(timeout=max(1.0, t_end - time.monotonic()))
    finally:
        if p.poll() is None:
            p.kill()
    assert killed is not None, 'no run was caught in flight'
    s = json.loads(js.read_text())
    assert s['runs'] == N, err[-2000:]
    assert len(os.listdir(out / 'records')) == N
    rec = json.loads((out / 'records' / f'{killed}.json').read_text())
    # re-run (attempts 2, ok) or, if the re-run failed too, recorded as failed: never lost
    assert rec['attempts'] == 2 or rec['status'] != 'ok', rec
    assert s['failed'] == sum(
        json.loads((out / 'records' / f).read_text())['status'] != 'ok'
        for f in os.listdir(out / 'records')
    )
    assert (out / 'results.csv').exists() and (out / 'summary.png').exists()
    with open(out / 'results.csv') as f:
        assert len(f.read().strip().splitlines()) == N + 1
    # resumable: a second invocation runs nothing
    r = subprocess.run(_cmd(tmp_path, out) + ['--json', str(js)], capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    s2 = json.loads(js.read_text())
    assert s2['executed'] == 0 and s2['skipped'] == N and s2['runs'] == N, r.stderr[-2000:]
