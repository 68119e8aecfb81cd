#!/usr/bin/env python3
"""What `--record` costs and what the recording holds: one script run measures it all.

Runs the same suite (`scripts/launch.py --duration S --speed 0`, one process) with and without
`--record F.mcap`, alternately, `--repeat` times each; then checks the last recording:

* it decodes with `mcap-ros2-support` (`mcap_ros2.reader.read_ros2_messages`: every message
  through the schema text of the file), every topic of the suite and `/rosout` is there,
  message counts;
* `scripts/plot.py`'s metrics of the recording equal the --report of the same run (1e-6);
* overhead = wall time with recording / without - 1, for the simulation loop (the report's
  `wall_time_s`, first to last ground truth) and the whole process; from the fastest run of
  each kind (the least disturbed on a shared machine) and as the median of the pairs.

    .venv/bin/python scripts/bench_recording.py [--duration 60] [--repeat 3] [--json FILE]
"""

import json
import os
import re
import resource
import statistics
import sys
import tempfile
import time

import cli_common as cli

from rov_bringup import runs
from rov_bringup.recording_check import METRIC_KEYS, check_recording, compare_metrics, full_topic
from rov_msgs_py import contract as c

ROOT = cli.ROOT


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_duration(ap, 60.0, help='sim seconds per run')
    ap.add_argument('--repeat', type=int, default=3, help='runs of each kind (default 3)')
    ap.add_argument('--domain-id', type=int, default=63, help='ROS_DOMAIN_ID (default 63)')
    cli.add_json(ap, os.path.join(cli.RESULTS, 'recording.json'))
    ap.add_argument('--keep', metavar='FILE.mcap', default=None, help='keep the last recording')
    a = ap.parse_args(argv)
    cli.check_duration(ap, a, allow_zero=False)
    if a.repeat < 1:
        ap.error('--repeat must be >= 1')
    return a


def run_once(a, tmp, record: bool, i: int) -> dict:
    rep = os.path.join(tmp, f'r{int(record)}_{i}.json')
    mcap = os.path.join(tmp, f'run_{i}.mcap')
    args = ['--duration', f'{a.duration:g}', '--speed', '0', '--quiet']
    args += ['--record', mcap] if record else []
    spec = runs.RunSpec(args=args, report=rep, domain=a.domain_id, timeout_s=1800)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = runs.run(spec, capture=True)
    wall = time.monotonic() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.rc != 0:
        raise RuntimeError(f'{" ".join(p.cmd)} failed:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}')
    out = dict(
        record=record,
        process_wall_s=wall,
        cpu_s=(r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
        report=p.report,
        mcap=mcap if record else None,
        line=next((ln for ln in p.stdout.splitlines() if 'recording written' in ln), ''),
    )
    out['loop_wall_s'] = out['report']['wall_time_s']
    m = re.search(r'threads cpu ([0-9.]+) s', out['line'])
    out['recorder_threads_cpu_s'] = float(m.group(1)) if m else None
    return out


def main(argv=None) -> int:
    a = parse_args(argv)
    import plot

    runs = []
    with tempfile.TemporaryDirectory(prefix='rov_bench_rec_') as tmp:
        for i in range(a.repeat):
            for record in (False, True):
                r = run_once(a, tmp, record, i)
                runs.append(r)
                print(
                    f'[bench] run {i + 1}/{a.repeat} {"with" if record else "without"} '
                    f'recording: loop {r["loop_wall_s"]:.2f} s, process {r["process_wall_s"]:.2f}'
                    f' s, cpu {r["cpu_s"]:.2f} s {r["line"]}',
                    flush=True,
                )
        last = runs[-1]
        rec = check_recording(last['mcap'])
        run = plot.read_run(last['mcap'])
        plotted = plot.report(run, plot.metrics_from(run))
        run['metrics'].close()
        match = compare_metrics(last['report'], plotted)
        if a.keep:
            os.replace(last['mcap'], a.keep)
    base = [r for r in runs if not r['record']]
    withr = [r for r in runs if r['record']]

    def overhead(key):
        fastest = min(r[key] for r in withr) / min(r[key] for r in base) - 1.0
        pairs = [w[key] / b[key] - 1.0 for b, w in zip(base, withr)]
        return dict(fastest=fastest, median_of_pairs=statistics.median(pairs), pairs=pairs)

    res = dict(
        duration_s=a.duration,
        repeat=a.repeat,
        runs=[{k: v for k, v in r.items() if k not in ('report', 'mcap')} for r in runs],
        overhead_loop=overhead('loop_wall_s'),
        overhead_process=overhead('process_wall_s'),
        overhead_cpu=overhead('cpu_s'),
        # CPU time of the recorder's own threads (taker + writer) against the loop's wall time
        # without recording: the wall overhead if they never ran beside the loop (GIL-bound)
        recorder_threads_cpu_s=[r['recorder_threads_cpu_s'] for r in withr],
        threads_cpu_fraction=statistics.median(r['recorder_threads_cpu_s'] for r in withr)
        / statistics.median(r['loop_wall_s'] for r in base),
        recording=rec,
        odometry_filtered_messages=rec['counts'].get(full_topic(c.TOPIC_ODOM_FILTERED), 0),
        rosout_messages=rec['counts'].get('/rosout', 0),
        rosout=plotted['rosout'],
        metrics_match=match,
        report_metrics={k: last['report'].get(k) for k in METRIC_KEYS},
        host=dict(cpus=os.cpu_count(), load_avg=os.getloadavg()),
    )
    ol, op = res['overhead_loop'], res['overhead_process']
    print(
        f'[bench] overhead of --record: loop {100 * ol["fastest"]:+.1f} % (fastest runs), '
        f'{100 * ol["median_of_pairs"]:+.1f} % (median of pairs); process '
        f'{100 * op["fastest"]:+.1f} % / {100 * op["median_of_pairs"]:+.1f} %; cpu '
        f'{100 * res["overhead_cpu"]["fastest"]:+.1f} % / '
        f'{100 * res["overhead_cpu"]["median_of_pairs"]:+.1f} %; recorder threads cpu '
        f'{statistics.median(res["recorder_threads_cpu_s"]):.2f} s = '
        f'{100 * res["threads_cpu_fraction"]:.1f} % of the loop wall time',
        flush=True,
    )
    print(
        f'[bench] recording: {rec["decoded"]} messages decoded by mcap-ros2-support '
        f'({rec["errors"]} errors) on {len(rec["channels"])} topics, missing {rec["missing"]}, '
        f'odometry/filtered {res["odometry_filtered_messages"]}, /rosout '
        f'{res["rosout_messages"]} {plotted["rosout"]["by_level"]}, {rec["bytes"] / 1e6:.2f} MB in '
        f'{rec["chunks"]} {"/".join(rec["compression"])} chunks',
        flush=True,
    )
    print(
        f'[bench] scripts/plot metrics vs --report: max |diff| {match["max_abs_diff"]:.3g} '
        f'over {len(METRIC_KEYS)} keys, mismatched {match["mismatched"]}',
        flush=True,
    )
    if a.json:
        os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
        print(f'[bench] wrote {a.json}', flush=True)
    ok = not rec['missing'] and not rec['errors'] and not match['mismatched']
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
