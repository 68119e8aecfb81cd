#!/usr/bin/env python3
"""Campaigns: many seeded scripts/launch.py runs (scenarios x controllers x parameter files x
vehicle variations x seeds), each on its own ROS_DOMAIN_ID, on local worker processes or a Dask
cluster; resumable, with a progress bar, one results table and summary plots.

    scripts/campaign.py [CAMPAIGN.yaml] [--json FILE] [--out DIR] [--workers N]
                        [--scheduler tcp://HOST:8786] [--compare-workers 1,2] [--timeout S]
                        [--retries N] [--domain-base N] [--domain-span N] [--rerun-failed]
                        [--engine headless|graph] [--compare-engines]

The runs go headless (rov_bringup.headless, equal to the graph) unless ``--engine graph`` or
the campaign's ``engine`` key says graph; a run only the graph can show (``--multiprocess``,
``--kill``, ``--record`` in its extra_args) runs on the graph and a line says so.
``--compare-engines`` runs the campaign once headless and once on the graph (fresh stores, same
workers) and gives the runs per hour of each, their ratio and whether the metrics are equal.

Without a campaign file it runs the built-in benchmark (campaigns/spec.BENCHMARK: 8 runs of 60
sim-s). The campaign file format is in rov_bringup/campaigns/spec.py and docs/campaigns.md. Results
go to --out (default docs/results/runs/campaigns/NAME): records/ (one JSON per finished run:
a finished run is never run again), runs/RID/ (report, trace, log), results.csv (+ .parquet),
summary.png, campaign.json (the --json summary too).
"""

import json
import os
import shutil
import sys

import cli_common as cli

from rov_bringup.campaigns import engine, plots
from rov_bringup.campaigns import spec as cs
from rov_bringup.campaigns import store as st

#: report fields that differ between identical runs (wall clock)
WALL_FIELDS = ('wall_time_s', 'startup_wall_s', 'run_wall_s', 'host', 'domain_id', 'attempts')


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    ap.add_argument('campaign', nargs='?', default=None, help='campaign YAML file')
    cli.add_json(ap)
    ap.add_argument('--out', metavar='DIR', default=None, help='result store directory')
    ap.add_argument(
        '--workers', '--jobs', dest='workers', type=int, default=2, help='local workers (2)'
    )
    ap.add_argument(
        '--scheduler',
        metavar='ADDR',
        default=None,
        help='run on this Dask distributed scheduler (tcp://HOST:8786) instead of locally',
    )
    ap.add_argument(
        '--compare-workers',
        metavar='N,M',
        default=None,
        help='run the campaign once per local worker count (fresh stores), compare runs/hour',
    )
    ap.add_argument('--timeout', metavar='S', type=float, default=None, help='per-run wall limit')
    ap.add_argument('--retries', type=int, default=None, help='re-runs of a killed run (1)')
    ap.add_argument('--domain-base', type=int, default=200, help='first ROS_DOMAIN_ID (200)')
    ap.add_argument('--domain-span', type=int, default=33, help='ROS_DOMAIN_IDs used (33)')
    ap.add_argument('--duration', type=float, default=None, help='override the sim-s per run')
    ap.add_argument('--rerun-failed', action='store_true', help='forget failed runs first')
    ap.add_argument('--no-progress', action='store_true', help='no progress bar')
    cli.add_engine(
        ap, default=None, help="the runs' engine (default: the campaign's engine key, headless)"
    )
    ap.add_argument(
        '--compare-engines',
        action='store_true',
        help='run the campaign headless and on the graph (fresh stores), compare runs/hour',
    )
    a = ap.parse_args(argv)
    if a.workers < 1:
        ap.error('--workers must be >= 1')
    if not (0 <= a.domain_base and a.domain_base + a.domain_span - 1 <= 232 and a.domain_span > 0):
        ap.error('ROS_DOMAIN_IDs domain-base .. domain-base + domain-span - 1 must be in 0..232')
    if a.compare_workers:
        try:
            a.compare_workers = [int(x) for x in a.compare_workers.split(',')]
        except ValueError:
            ap.error('--compare-workers N,M,...')
        if a.scheduler:
            ap.error('--compare-workers runs locally')
    if a.compare_engines and (a.compare_workers or a.scheduler or a.engine):
        ap.error('--compare-engines runs locally on both engines (no --compare-workers, '
                 '--scheduler or --engine)')  # fmt: skip
    return a


def load_campaign(a):
    doc = cs.load(a.campaign) if a.campaign else dict(cs.BENCHMARK)
    if a.duration is not None:
        doc['duration'] = a.duration
    if a.engine:
        doc['engine'] = a.engine
    return doc


def finish(store, runs, summary, out, title):
    rows = store.table([r['rid'] for r in runs])
    summary['table'] = store.write_table(rows, os.path.join(out, 'results'))
    try:
        plots.summary(rows, os.path.join(out, 'summary.png'), title)
        summary['plot'] = os.path.join(out, 'summary.png')
    except Exception as e:  # noqa: BLE001 - a plot never loses the results
        print(f'[campaign] summary plot failed: {e}', file=sys.stderr)
    return rows


def metrics_of(rows):
    """rid -> the numeric report fields (without the wall-clock ones)."""
    out = {}
    for r in rows:
        out[r['rid']] = {
            k: v
            for k, v in r.items()
            if k not in WALL_FIELDS and (isinstance(v, (int, float)) or v is None)
        }
    return out


def execute(doc, a, out, workers=None, scheduler=None, fresh=False):
    runs = cs.expand(doc)
    for r in runs:
        if r.get('engine_note'):
            print(f'[campaign] {r["rid"]}: on the graph ({r["engine_note"]})', file=sys.stderr)
    if fresh and os.path.exists(out):
        shutil.rmtree(out)
    store = st.Store(out)
    if a.rerun_failed:
        for r in runs:
            rec = store.get(r['rid'])
            if rec is not None and rec['status'] != st.OK:
                store.forget(r['rid'])
    backend = engine.make_backend(workers or a.workers, scheduler)
    retries = a.retries if a.retries is not None else int(doc.get('retries', 1))
    try:
        summary = engine.run(
            runs,
            backend,
            store,
            timeout_s=a.timeout or doc.get('timeout_s'),
            retries=retries,
            domain_base=a.domain_base,
            domain_span=a.domain_span,
            progress=not a.no_progress,
            desc=doc.get('name', 'campaign'),
        )
    finally:
        backend.close()
    rows = finish(store, runs, summary, out, doc.get('name', 'campaign'))
    return summary, rows


def compare_engines(doc, a, out) -> dict:
    """The campaign headless, then on the graph (fresh stores under out/compare-ENGINE) ->
    the summary: per engine runs, failed, wall_s, runs_per_hour; the ratio headless / graph of
    runs per hour, and whether every run's metrics are equal (to a relative 1e-9)."""
    from rov_bringup.headless import differences

    load0 = list(os.getloadavg())
    compare, per = {}, {}
    for eng in ('headless', 'graph'):
        s, rows = execute(dict(doc, engine=eng), a, os.path.join(out, f'compare-{eng}'),
                          fresh=True)  # fmt: skip
        compare[eng] = {k: s[k] for k in ('runs', 'failed', 'workers', 'wall_s', 'runs_per_hour')}
        per[eng] = metrics_of(rows)
        print(f'[campaign] {eng}: {s["runs_per_hour"]:.0f} runs/h', file=sys.stderr)
    rh, rg = compare['headless']['runs_per_hour'], compare['graph']['runs_per_hour']
    mism = [
        rid
        for rid, m in per['graph'].items()
        if per['headless'].get(rid) is None or differences(per['headless'][rid], m)
    ]
    ratio = (rh / rg) if rh and rg else None
    print(
        f'[campaign] runs per hour: headless {rh:.0f}, graph {rg:.0f}, ratio {ratio:.1f}'
        if ratio
        else '[campaign] runs per hour: a run failed',
        file=sys.stderr,
    )
    return dict(
        runs=compare['headless']['runs'],
        failed=compare['headless']['failed'] + compare['graph']['failed'],
        workers=compare['headless']['workers'],
        wall_s=sum(v['wall_s'] for v in compare.values()),
        runs_per_hour=rh,
        compare_engines=compare,
        ratio_headless_to_graph=ratio,
        identical_metrics=not mism,
        metric_mismatches=mism[:20],
        cores=os.cpu_count(),
        load_avg_start=load0,
        load_avg_end=list(os.getloadavg()),
    )


def main(argv=None) -> int:
    a = parse_args(argv)
    doc = load_campaign(a)
    name = doc.get('name') or 'campaign'
    out = a.out or os.path.join(cli.RESULTS, 'runs', 'campaigns', name)
    if a.compare_engines:
        summary = compare_engines(doc, a, out)
    elif a.compare_workers:
        compare = {}
        per = {}
        for n in a.compare_workers:
            s, rows = execute(doc, a, os.path.join(out, f'compare-w{n}'), workers=n, fresh=True)
            compare[str(n)] = {k: s[k] for k in ('runs', 'failed', 'workers', 'wall_s')}
            compare[str(n)]['runs_per_hour'] = s['runs_per_hour']
            per[n] = metrics_of(rows)
            print(f'[campaign] {n} worker(s): {s["runs_per_hour"]:.0f} runs/h', file=sys.stderr)
        ref = per[a.compare_workers[0]]
        mism = [
            f'{n}:{rid}'
            for n, m in per.items()
            for rid in ref
            if m.get(rid) != ref[rid]
        ]  # fmt: skip
        n0 = str(a.compare_workers[0])
        for v in compare.values():
            r0, r1 = compare[n0]['runs_per_hour'], v['runs_per_hour']
            v['speedup'] = (r1 / r0) if r0 and r1 else None
        last = compare[str(a.compare_workers[-1])]
        summary = dict(
            runs=last['runs'],
            failed=last['failed'],
            workers=last['workers'],
            wall_s=sum(v['wall_s'] for v in compare.values()),
            runs_per_hour=last['runs_per_hour'],
            compare=compare,
            identical_metrics=not mism,
            metric_mismatches=mism[:20],
            cores=os.cpu_count(),
            load_avg_end=list(os.getloadavg()),
        )
    else:
        summary, _ = execute(doc, a, out, scheduler=a.scheduler)
    summary['campaign'] = name
    text = json.dumps(summary, indent=2)
    with open(os.path.join(out, 'campaign.json'), 'w') as f:
        f.write(text)
    if a.json:
        with open(a.json, 'w') as f:
            f.write(text)
    print(text)
    return 0 if summary['failed'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
