"""The resumable result store of a campaign: one JSON record per finished run (written
atomically when the run ends, so a campaign killed at any moment loses only the runs in flight),
the run's report, trace and log next to it, and the results table (CSV, plus Parquet when
pyarrow is installed) with every report field and the run's arguments. Pure: the standard
library (pyarrow optional).

    store = Store(dir); store.done(rid) -> bool; store.put(run, result, attempts)
    store.table(rids=None) -> [flat row]; store.write_table(rows, stem)
"""

import csv
import json
import math
import os

#: statuses of a finished run; 'ok' only when launch.py exited 0 and wrote its report
OK = 'ok'
#: report fields left out of the table (long histories; the record keeps them)
SKIP = {'psi_hat_history', 'psi_labels', 'node_loss', 'note'}


def atomic_write(path: str, text: str):
    tmp = f'{path}.tmp{os.getpid()}'
    with open(tmp, 'w') as f:
        f.write(text)
    os.replace(tmp, path)


class Store:
    def __init__(self, root: str):
        self.root = os.path.abspath(root)
        self.rec_dir = os.path.join(self.root, 'records')
        self.run_dir = os.path.join(self.root, 'runs')
        os.makedirs(self.rec_dir, exist_ok=True)
        os.makedirs(self.run_dir, exist_ok=True)

    def rec_path(self, rid: str) -> str:
        return os.path.join(self.rec_dir, rid + '.json')

    def workdir(self, rid: str) -> str:
        return os.path.join(self.run_dir, rid)

    def done(self, rid: str) -> bool:
        return os.path.exists(self.rec_path(rid))

    def get(self, rid: str):
        try:
            with open(self.rec_path(rid)) as f:
                return json.load(f)
        except (OSError, ValueError):
            return None

    def forget(self, rid: str):
        if self.done(rid):
            os.remove(self.rec_path(rid))

    def put(self, run: dict, result: dict, attempts: int = 1) -> dict:
        """Record a finished run (its result from worker.run_launch)."""
        rec = dict(
            rid=run['rid'],
            status=result.get('status', 'error'),
            attempts=int(attempts),
            axes=run['axes'],
            args=run['args'],
            engine=run.get('engine', 'graph'),
            rc=result.get('rc'),
            wall_s=result.get('wall_s'),
            host=result.get('host'),
            domain_id=result.get('domain_id'),
            report=result.get('report'),
            trace=result.get('trace') or {},
            log_tail=result.get('log_tail', '') if result.get('status') != OK else '',
        )
        wd = self.workdir(run['rid'])
        if result.get('trace_csv') is not None:  # from a remote worker
            os.makedirs(wd, exist_ok=True)
            atomic_write(os.path.join(wd, 'trace.csv'), result['trace_csv'])
        if rec['report'] is not None and not os.path.exists(os.path.join(wd, 'report.json')):
            os.makedirs(wd, exist_ok=True)
            atomic_write(os.path.join(wd, 'report.json'), json.dumps(rec['report'], indent=1))
        atomic_write(self.rec_path(run['rid']), json.dumps(rec, indent=1))
        return rec

    def records(self, rids=None) -> list:
        if rids is None:
            rids = sorted(f[:-5] for f in os.listdir(self.rec_dir) if f.endswith('.json'))
        return [r for r in (self.get(rid) for rid in rids) if r is not None]

    def table(self, rids=None) -> list:
        return [flatten(r) for r in self.records(rids)]

    def write_table(self, rows: list, stem: str) -> list:
        """stem.csv (and stem.parquet with pyarrow) -> the paths written."""
        keys = columns(rows)
        out = [stem + '.csv']
        with open(stem + '.csv', 'w', newline='') as f:
            w = csv.DictWriter(f, fieldnames=keys)
            w.writeheader()
            for r in rows:
                w.writerow({k: r.get(k) for k in keys})
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            return out
        cols = {}
        for k in keys:
            vals = [r.get(k) for r in rows]
            kinds = {type(v) for v in vals if v is not None}
            if kinds <= {int, float, bool} and kinds != {bool} and kinds:
                vals = [None if v is None else float(v) for v in vals]
            elif kinds and not kinds <= {bool}:
                vals = [None if v is None else str(v) for v in vals]
            cols[k] = vals
        pq.write_table(pa.table(cols), stem + '.parquet')
        out.append(stem + '.parquet')
        return out


def flatten(rec: dict) -> dict:
    """One table row: rid, status, attempts, wall_s, host, domain_id, the axes (arg_*), the
    launch arguments (args), every report field (lists as field_0 ..., dicts as field.key) and
    the trace summary."""
    row = dict(
        rid=rec['rid'],
        status=rec['status'],
        attempts=rec.get('attempts'),
        run_wall_s=rec.get('wall_s'),
        host=rec.get('host'),
        domain_id=rec.get('domain_id'),
        rc=rec.get('rc'),
    )
    for k, v in (rec.get('axes') or {}).items():
        row[f'arg_{k}'] = v
    row['args'] = ' '.join(rec.get('args') or [])
    for k, v in (rec.get('report') or {}).items():
        if k in SKIP:
            continue
        if isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                row[f'{k}_{i}'] = x
        elif isinstance(v, dict):
            for kk, x in v.items():
                row[f'{k}.{kk}'] = x if not isinstance(x, (list, dict)) else json.dumps(x)
        else:
            row[k] = v
    for k, v in (rec.get('trace') or {}).items():
        row[k] = v
    return row


def columns(rows) -> list:
    keys = []
    seen = set()
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                keys.append(k)
    return keys


def finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
