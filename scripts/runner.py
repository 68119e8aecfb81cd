"""Many ``scripts/launch.py`` runs as subprocesses, N at a time, each on its own ROS_DOMAIN_ID, with
a log, a report and a trace per run (robustness.py, faults.py).

    execute(runs, jobs, outdir, tag)   runs: [(run_id, [launch.py arguments])]
    load_trace(path) -> {column: array} or None
"""

import csv
import os
import subprocess
import sys
import time

import cli_common as cli
import numpy as np

LAUNCH = os.path.join(cli.ROOT, 'scripts', 'launch.py')


def paths(outdir: str, rid: str) -> dict:
    return {k: os.path.join(outdir, rid + ext) for k, ext in
            (('report', '.json'), ('trace', '.csv'), ('log', '.log'))}  # fmt: skip


def execute(runs, jobs: int, outdir: str, tag: str, domain0: int = 150, timeout_s=None):
    """Run every (rid, args) as ``launch.py args --domain-id N --report R --trace T`` with its
    output in outdir/rid.log; at most `jobs` at once. A run over `timeout_s` wall is killed.
    -> {rid: returncode} (None: killed on timeout)."""
    os.makedirs(outdir, exist_ok=True)
    pending = list(runs)
    active = []
    rcs = {}
    dom = domain0
    t0 = time.monotonic()
    while pending or active:
        while pending and len(active) < jobs:
            rid, args = pending.pop(0)
            dom = domain0 + (dom + 1 - domain0) % 80
            pth = paths(outdir, rid)
            cmd = [sys.executable, LAUNCH] + list(args)
            cmd += ['--domain-id', str(dom), '--report', pth['report'], '--trace', pth['trace']]
            log = open(pth['log'], 'w')
            p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
            active.append((rid, p, time.monotonic(), log))
            print(f'[{tag}] start {rid}', flush=True)
        time.sleep(0.5)
        for item in list(active):
            rid, p, ts, log = item
            if timeout_s is not None and p.poll() is None and time.monotonic() - ts > timeout_s:
                p.kill()
                p.wait()
                rcs[rid] = None
            if p.poll() is not None:
                active.remove(item)
                log.close()
                rcs.setdefault(rid, p.returncode)
                print(
                    f'[{tag}] {rid}: exit {rcs[rid]}, {time.monotonic() - ts:.0f} s wall '
                    f'(total {time.monotonic() - t0:.0f} s, {len(pending)} to start)',
                    flush=True,
                )
    return rcs


def load_trace(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return None
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {h: data[:, i] for i, h in enumerate(rows[0])}
