"""Runs a campaign's runs on a backend, recording each finished run in the store.

Backends (both: ``submit(spec, workdir) -> future`` with ``done()`` / ``result()``):

* ``LocalBackend(workers)``: local worker processes, no set-up: each run is a launcher
  process (rov_bringup.runs), at most `workers` at once (a thread per slot waits on it);
* ``DaskBackend(address | cluster)``: Dask distributed; each task runs ``worker.run_launch`` on
  a Dask worker (rov_bringup.campaigns.worker: the workers need this package installed),
  the report and trace come back with the result. A lost worker's task is re-run by Dask.

``run(runs, backend, store, ...)``: a run already in the store is never run again; a run whose
process was killed (or whose worker was lost) is re-run up to `retries` times, then recorded as
failed; a run over the per-run wall timeout is killed and recorded as failed ('timeout'); no
failure stops the others.
"""

import concurrent.futures
import os
import sys
import time

from . import store as st
from . import worker

FAILED_RETRIABLE = ('killed', 'worker-lost')


class LocalBackend:
    name = 'local'

    def __init__(self, workers: int):
        self.workers = max(1, int(workers))
        self.pool = concurrent.futures.ThreadPoolExecutor(self.workers)
        self.remote = False

    def submit(self, spec, workdir):
        return self.pool.submit(worker.run_launch, spec, workdir)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskBackend:
    """Dask distributed: `address` (tcp://HOST:8786) of a running scheduler, or a Client /
    LocalCluster given directly (the tests)."""

    name = 'dask'

    def __init__(self, address=None, cluster=None, client=None):
        from distributed import Client

        self._own = client is None
        self.client = client or Client(cluster if cluster is not None else address)
        self.remote = True
        self.address = self.client.scheduler.address

    @property
    def workers(self) -> int:
        info = self.client.scheduler_info()
        return sum(w.get('nthreads', 1) for w in info.get('workers', {}).values()) or 1

    def submit(self, spec, workdir):
        return self.client.submit(worker.run_launch, dict(spec, keep_trace=True), None, pure=False)

    def close(self):
        if self._own:
            self.client.close()


def make_backend(workers=2, scheduler=None):
    if scheduler:
        return DaskBackend(address=scheduler)
    return LocalBackend(workers)


def spec_of(run, timeout_s=None, domain_base=200, domain_span=33):
    return dict(
        rid=run['rid'],
        args=run['args'],
        files=run['files'],
        timeout_s=timeout_s,
        domain_base=domain_base,
        domain_span=domain_span,
        engine=run.get('engine', 'graph'),  # a run made before it had one: the graph's
    )


def run(
    runs,
    backend,
    store,
    timeout_s=None,
    retries=1,
    domain_base=200,
    domain_span=33,
    progress=True,
    on_result=None,
    desc='campaign',
) -> dict:
    """Execute every run not yet in `store`. -> {runs, executed, skipped, failed, workers,
    wall_s, runs_per_hour, backend}. on_result(run, record) is called as each run finishes."""
    t0 = time.monotonic()
    todo = [r for r in runs if not store.done(r['rid'])]
    skipped = len(runs) - len(todo)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(runs), initial=skipped, unit='run', desc=desc, file=sys.stderr, smoothing=0.1
        )
    active = {}
    attempts = {}

    def _submit(r):
        attempts[r['rid']] = attempts.get(r['rid'], 0) + 1
        wd = None if backend.remote else store.workdir(r['rid'])
        spec = spec_of(r, timeout_s, domain_base, domain_span)
        active[r['rid']] = (r, backend.submit(spec, wd))

    for r in todo:
        _submit(r)
    executed = failed_now = 0
    while active:
        finished = [rid for rid, (_, f) in active.items() if f.done()]
        if not finished:
            time.sleep(0.2)
            continue
        for rid in finished:
            r, fut = active.pop(rid)
            try:
                res = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker, a cancelled task
                res = dict(rid=rid, status='worker-lost', log_tail=f'{type(e).__name__}: {e}')
            if res.get('status') in FAILED_RETRIABLE and attempts[rid] <= retries:
                if bar is not None:
                    bar.write(f'[{desc}] {rid}: {res["status"]}, re-run ({attempts[rid]})')
                _submit(r)
                continue
            rec = store.put(r, res, attempts[rid])
            executed += 1
            if rec['status'] != st.OK:
                failed_now += 1
                if bar is not None:
                    bar.write(f'[{desc}] {rid}: FAILED ({rec["status"]}, rc {rec["rc"]})')
            if on_result is not None:
                on_result(r, rec)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(failed=failed_now)
    if bar is not None:
        bar.close()
    wall = time.monotonic() - t0
    recs = store.records([r['rid'] for r in runs])
    return dict(
        runs=len(recs),
        executed=executed,
        skipped=skipped,
        failed=sum(1 for x in recs if x['status'] != st.OK),
        failed_rids=[x['rid'] for x in recs if x['status'] != st.OK],
        workers=backend.workers,
        backend=backend.name,
        wall_s=wall,
        runs_per_hour=(3600.0 * executed / wall) if executed and wall > 0 else None,
        store=os.path.relpath(store.root),
    )


def run_one(r, backend, store, timeout_s=None, retries=1, domain_base=200, domain_span=33):
    """One run, blocking (thread-safe: the tuner calls it from several threads); a run in the
    store is not run again. -> its record."""
    rec = store.get(r['rid'])
    if rec is not None:
        return rec
    attempt = 0
    while True:
        attempt += 1
        wd = None if backend.remote else store.workdir(r['rid'])
        fut = backend.submit(spec_of(r, timeout_s, domain_base, domain_span), wd)
        try:
            res = fut.result()
        except Exception as e:  # noqa: BLE001 - a lost worker, a cancelled task
            res = dict(rid=r['rid'], status='worker-lost', log_tail=f'{type(e).__name__}: {e}')
        if res.get('status') in FAILED_RETRIABLE and attempt <= retries:
            continue
        return store.put(r, res, attempt)
