"""One campaign run on the machine that executes it: a ``scripts/launch.py`` subprocess on a free
ROS_DOMAIN_ID of this host, with its own work directory, a per-run wall timeout, and the report
and a trace summary returned as a dict.

Standard library only, in an installed package so that a Dask scheduler and its workers started
from the repository's ``.venv`` import it (scripts/campaigns/engine.py submits ``run_launch``);
the repository whose launch.py runs is ``ROV_DP_ROOT``, else the one of the worker's
``<repo>/.venv/bin/python``, else the one this file sits in.

    run_launch(spec, root=None, workdir=None) -> result dict
    spec = {rid, args: [launch.py arguments], files: {name: text}, domain_base, domain_span,
            timeout_s, keep_trace}
``@RUNDIR@`` in args and file texts is replaced by the run's work directory (the parameter files
of a run are written there).
"""

import csv
import fcntl
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

RUNDIR = '@RUNDIR@'
#: the controller's default max_wrench [X, Y, Z, N]: thrust usage is |tau| over it
MAX_WRENCH = (800.0, 800.0, 400.0, 200.0)
TAU_COLUMNS = ('tau_x', 'tau_y', 'tau_z', 'tau_n')
LOCK_DIR = os.path.join(tempfile.gettempdir(), 'rov_campaign_domains')


def repo_root(root=None) -> str:
    """The repository whose scripts/launch.py runs: `root`, $ROV_DP_ROOT, the repository of this
    interpreter's .venv, else the one this file sits in."""
    if root and os.path.exists(os.path.join(root, 'scripts', 'launch.py')):
        return root
    env = os.environ.get('ROV_DP_ROOT')
    if env:
        return env
    exe = os.path.abspath(sys.executable)  # <repo>/.venv/bin/python (not resolved)
    cand = os.path.dirname(os.path.dirname(os.path.dirname(exe)))
    if os.path.exists(os.path.join(cand, 'scripts', 'launch.py')):
        return cand
    here = os.path.abspath(__file__)  # <repo>/ros2_ws/src/rov_bringup/rov_bringup/
    for _ in range(5):
        here = os.path.dirname(here)
    return here


class DomainLock:
    """An exclusive ROS_DOMAIN_ID on this host (flock on a file per domain, released when the
    process holding it ends, even by SIGKILL)."""

    def __init__(self, base: int, span: int, wait_s: float = 3600.0):
        self.base, self.span, self.wait_s = int(base), int(span), wait_s
        self.fd = None
        self.domain = None

    def __enter__(self):
        os.makedirs(LOCK_DIR, exist_ok=True)
        t_end = time.monotonic() + self.wait_s
        while True:
            for d in range(self.base, self.base + self.span):
                fd = os.open(os.path.join(LOCK_DIR, f'{d}.lock'), os.O_CREAT | os.O_RDWR, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    continue
                self.fd, self.domain = fd, d
                return self
            if time.monotonic() > t_end:
                raise RuntimeError(f'no free ROS_DOMAIN_ID in {self.base}..{self.base + self.span}')
            time.sleep(0.2)

    def __exit__(self, *exc):
        if self.fd is not None:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
        self.fd = None


def trace_summary(path: str) -> dict:
    """thrust_usage: mean over the metrics window (t >= metrics_from_s) of the mean |tau_i| /
    max_wrench_i over X, Y, Z, N (0 = no thrust, 1 = every DOF at its clip); trace_rows."""
    out = dict(thrust_usage=None, trace_rows=0)
    if not os.path.exists(path):
        return out
    with open(path, newline='') as f:
        rows = list(csv.reader(f))
    if len(rows) < 2:
        return out
    head = rows[0]
    try:
        it = head.index('t')
        itau = [head.index(k) for k in TAU_COLUMNS]
        imf = head.index('metrics_from_s')
    except ValueError:
        return out
    acc, n = 0.0, 0
    for r in rows[1:]:
        try:
            if float(r[it]) < float(r[imf]):
                continue
            vals = [abs(float(r[i])) / m for i, m in zip(itau, MAX_WRENCH)]
        except (ValueError, IndexError):
            continue
        if all(v == v for v in vals):  # no NaN
            acc += sum(vals) / len(vals)
            n += 1
    out['trace_rows'] = len(rows) - 1
    out['thrust_usage'] = acc / n if n else None
    return out


def _kill_group(p, grace_s=5.0):
    """SIGTERM the run's process group (launch.py writes its report on the way out), then
    SIGKILL what is left after grace_s."""
    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:
            return
        try:
            p.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def run_launch(spec: dict, root=None, workdir=None) -> dict:
    """Run one spec; never raises for a failed run (status 'ok' | 'error' | 'killed' |
    'timeout' | 'no-report')."""
    root = repo_root(root)
    tmp = workdir is None
    wd = tempfile.mkdtemp(prefix=f'camp_{spec["rid"][:40]}_') if tmp else workdir
    os.makedirs(wd, exist_ok=True)
    for name, text in (spec.get('files') or {}).items():
        with open(os.path.join(wd, name), 'w') as f:
            f.write(text.replace(RUNDIR, wd))
    args = [a.replace(RUNDIR, wd) for a in spec['args']]
    rep_p, tr_p, log_p = (os.path.join(wd, n) for n in ('report.json', 'trace.csv', 'launch.log'))
    for p in (rep_p, tr_p):
        if os.path.exists(p):
            os.remove(p)
    timeout_s = spec.get('timeout_s')
    t0 = time.monotonic()
    res = dict(rid=spec['rid'], host=socket.gethostname(), workdir=wd)
    with DomainLock(spec.get('domain_base', 200), spec.get('domain_span', 33)) as lock:
        cmd = [sys.executable, os.path.join(root, 'scripts', 'launch.py'), *args]
        cmd += ['--domain-id', str(lock.domain), '--report', rep_p, '--trace', tr_p]
        env = dict(os.environ, ROS_DOMAIN_ID=str(lock.domain))
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        with open(log_p, 'w') as log:
            p = subprocess.Popen(
                cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )
            with open(os.path.join(wd, 'pid'), 'w') as f:
                f.write(str(p.pid))
            timed_out = False
            try:
                p.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                timed_out = True
                _kill_group(p)
        res['domain_id'] = lock.domain
    rc = p.returncode
    res.update(rc=rc, wall_s=time.monotonic() - t0)
    report = None
    if os.path.exists(rep_p):
        try:
            with open(rep_p) as f:
                report = json.load(f)
        except (OSError, ValueError):
            report = None
    res['report'] = report
    res['trace'] = trace_summary(tr_p)
    if timed_out:
        res['status'] = 'timeout'
    elif rc is not None and rc < 0:
        res['status'] = 'killed'
    elif rc != 0:
        res['status'] = 'error'
    elif report is None:
        res['status'] = 'no-report'
    else:
        res['status'] = 'ok'
    with open(log_p, errors='replace') as f:
        res['log_tail'] = f.read()[-2000:]
    if spec.get('keep_trace') and os.path.exists(tr_p):
        with open(tr_p) as f:
            res['trace_csv'] = f.read()
    if tmp:
        shutil.rmtree(wd, ignore_errors=True)
    return res
