"""The Dask distributed backend for real: a LocalCluster of 2 worker processes on this machine,
scripts/campaign.py --scheduler on it (its runs: launch.py on the workers, one of them on a
vehicle variation), every run reported with its metrics, the trace back in the store."""

import json
import os
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CAMPAIGN = os.path.join(ROOT, 'scripts', 'campaign.py')


@pytest.fixture
def cluster():
    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                     host='127.0.0.1')  # fmt: skip
    try:
        yield c
    finally:
        c.close()


def test_campaign_on_a_local_dask_cluster(tmp_path, cluster):
    camp = tmp_path / 'c.yaml'
    camp.write_text(
        'name: dask\nscenarios: [station-keeping]\ncontrollers: [adaptive-backstepping]\n'
        'vehicles: [nominal, mass+40]\nseeds: [1, 2]\nduration: 2\ntimeout_s: 120\n'
    )
    out = tmp_path / 'store'
    js = tmp_path / 'c.json'
    r = subprocess.run(
        [sys.executable, CAMPAIGN, str(camp), '--scheduler', cluster.scheduler_address,
         '--out', str(out), '--json', str(js), '--domain-base', '220', '--domain-span', '10',
         '--no-progress'],
        capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(js.read_text())
    assert s['backend'] == 'dask' and s['workers'] == 2
    assert s['runs'] == 4 and s['failed'] == 0 and s['executed'] == 4
    recs = [json.loads((out / 'records' / f).read_text()) for f in os.listdir(out / 'records')]
    assert len(recs) == 4
    for rec in recs:
        assert rec['report']['sim_time_s'] == pytest.approx(2.0)
        assert 220 <= rec['domain_id'] < 230
        assert (out / 'runs' / rec['rid'] / 'trace.csv').exists()
        assert rec['trace']['trace_rows'] > 0
    # the variation reached the simulator on the worker
    assert {rec['axes']['vehicle'] for rec in recs} == {'nominal', 'mass+40'}
