"""One campaign run on the machine that executes it: a launcher run (rov_bringup.runs) on a free
ROS_DOMAIN_ID of this host, with its own work directory, a per-run wall timeout, and the report
and a trace summary returned as a dict.

Standard library only, in an installed package so that a Dask scheduler and its workers started
from the repository's ``.venv`` import it (rov_bringup.campaigns.engine submits ``run_launch``).

    run_launch(spec, workdir=None) -> result dict
    spec = {rid, args: [launcher arguments], files: {name: text}, domain_base, domain_span,
            timeout_s, keep_trace, engine}
``@RUNDIR@`` in args and file texts is replaced by the run's work directory (the parameter files
of a run are written there).
"""

import csv
import os
import shutil
import socket
import tempfile

from rov_bringup import runs

RUNDIR = '@RUNDIR@'
#: the controller's default max_wrench [X, Y, Z, N]: thrust usage is |tau| over it
MAX_WRENCH = (800.0, 800.0, 400.0, 200.0)
TAU_COLUMNS = ('tau_x', 'tau_y', 'tau_z', 'tau_n')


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


def run_launch(spec: dict, workdir=None) -> dict:
    """Run one spec; never raises for a failed run (status 'ok' | 'error' | 'killed' |
    'timeout' | 'no-report')."""
    tmp = workdir is None
    wd = tempfile.mkdtemp(prefix=f'camp_{spec["rid"][:40]}_') if tmp else workdir
    os.makedirs(wd, exist_ok=True)
    for name, text in (spec.get('files') or {}).items():
        with open(os.path.join(wd, name), 'w') as f:
            f.write(text.replace(RUNDIR, wd))
    rep_p, tr_p, log_p = (os.path.join(wd, n) for n in ('report.json', 'trace.csv', 'launch.log'))
    if os.path.exists(tr_p):
        os.remove(tr_p)
    run = runs.RunSpec(
        args=[a.replace(RUNDIR, wd) for a in spec['args']],
        engine=spec.get('engine', 'graph'),
        report=rep_p,
        trace=tr_p,
        log=log_p,
        domain_base=spec.get('domain_base', 200),
        domain_span=spec.get('domain_span', 33),
        timeout_s=spec.get('timeout_s'),
        pid_file=os.path.join(wd, 'pid'),
    )
    r = runs.run(run, start_new_session=True)  # a timeout stops the run's whole group
    res = dict(rid=spec['rid'], host=socket.gethostname(), workdir=wd, domain_id=r.domain_id)
    res.update(rc=r.rc, wall_s=r.wall_s, report=r.report, trace=trace_summary(tr_p))
    res['status'] = r.status
    with open(log_p, errors='replace') as f:
        res['log_tail'] = f.read()[-2000:]
    if spec.get('keep_trace') and os.path.exists(tr_p):
        with open(tr_p) as f:
            res['trace_csv'] = f.read()
    if tmp:
        shutil.rmtree(wd, ignore_errors=True)
    return res
