#!/usr/bin/env python3
"""Benchmark of the ROS graph (issue 15): how fast the suite runs through its topics, how long a
frame takes from the simulator's sensors to the allocator's thruster command, and what the pure
cores cost. Everything is measured in ONE invocation, so that the ratios hold on a noisy machine.

Keys of ``--json FILE``:

- ``rt_factor_one_process``, ``rt_factor_multiprocess``: sim-s per wall-s of ``--duration``
  (default 120) sim-s of station keeping at ``--speed 0`` (scripts/launch.py, its report's
  ``sim_time_s / wall_time_s``: from the first to the last ground truth, start-up excluded),
  with the default executor (rov_msgs_py.executor: events); ``rt_factor_by_executor`` the same
  one-process run with each executor (events, lean, stock) for comparison.
- ``latency_ms``: {``one_process``, ``multiprocess``}: {``p50``, ``p99``, ``max``, ``frames``}
  at ``--speed 1``: the wall time (CLOCK_MONOTONIC) from the sim starting to publish a frame
  (ground truth, sensors, /clock) to the allocator publishing that frame's thruster command,
  joined on the frame stamp from the nodes' StampLog probes (rov_msgs_py.node_utils,
  ``ROV_STAMP_LOG_DIR``). The first 2 sim-s (start-up) are left out.
- ``law_step_us``: median of one step of the default law (adaptive backstepping with
  config/controller.yaml's gains: implicit update, projection, anti-windup, extended model);
  ``oracle_law_step_us``: the paper's law (eqs. 11-17, 28, 15, 16 with an Euler update) written
  as plain numpy in this file, on the same inputs.
- ``ekf_predict_update_us``: median of one output prediction (predict_to) plus one sensor
  update (DVL, depth and compass in turn) of the EKF (rov_ekf.ekf.DpEkf, default filter).
- ``alloc_us``: median of one AllocationPipeline.step (bounded-lsq, config/allocator.yaml).
- ``messages_per_frame``: messages published per 20 ms frame on every topic of the suite
  (counted by a raw subscriber in one in-process run), and ``deliveries_per_frame``: messages
  taken by the suite's own subscriptions (the executor's work); ``per_topic`` in detail.

- ``floor``: scripts/graph_floor.py, the suite's per-frame message pattern (its topics, types,
  QoS, executors and lockstep) with callbacks that only publish prebuilt messages: what rclpy
  and the middleware alone cost. {``one_process``, ``multiprocess``, ``multiprocess_lean``}:
  {``rt_factor``, ``frame_us`` at --speed 0, ``latency_ms`` at --speed 1}. No suite with real
  callbacks can beat it. ``budget_us_per_frame`` (the same keys): what the rt targets (30x one
  process, 12x multiprocess) leave for the nodes' own work: the target's frame time less the
  floor's.
- ``frame_us``: the suite's wall time per frame of the rt runs; ``callbacks_by_node``
  {``one_process``, ``multiprocess``}: {node: {``us_per_frame``, ``callbacks``: {name:
  {``calls``, ``median_us``}}}} of the same runs, every subscription and timer callback timed
  (ROV_CALLBACK_TIMES_DIR, rov_msgs_py.node_utils.LeanNode), and ``callbacks_us_per_frame``
  their sum over the nodes.

- ``baseline`` (with ``--baseline DIR``: an earlier checkout with its own .venv): the
  one-process rt run alternately in DIR and in this tree, ``--baseline-runs`` pairs, and
  ``speedup_median``, the median of the pair ratios (each pair in the same conditions).

A PNG of the latency distributions goes to ``--png`` (default docs/results/graph_latency.png).

    .venv/bin/python scripts/bench_graph.py --json docs/results/graph.json
        [--duration 120] [--latency-duration 30] [--domain0 150] [--md docs/results/graph.md]
        [--baseline DIR [--baseline-runs 3]]
"""

import argparse
import json
import os
import tempfile
import time

import cli_common as cli
import numpy as np

from rov_bringup import graph_bench as gb
from rov_bringup.bench import FRAME_S, bench_alloc, bench_ekf, bench_law, latency_from_logs

_log = gb.log
ROOT = cli.ROOT
PNG = os.path.join(cli.RESULTS, 'graph_latency.png')
MD = os.path.join(cli.RESULTS, 'graph.md')
#: the issue's rt targets
RT_TARGETS = {'one_process': 30.0, 'multiprocess': 12.0}


# --------------------------------------------------------------------------------------------
def plot(lat_one, lat_multi, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    hi = max([np.percentile(x, 99.9) for x in (lat_one, lat_multi) if x.size] + [1.0])
    bins = np.linspace(0, hi, 80)
    for x, lab in ((lat_one, 'one process'), (lat_multi, '--multiprocess')):
        if x.size:
            ax.hist(x, bins=bins, alpha=0.6, label=f'{lab}: p50 {np.median(x):.2f} ms, '
                    f'p99 {np.percentile(x, 99):.2f} ms')  # fmt: skip
    ax.set_xlabel('sim frame published -> its thruster command published (ms, wall)')
    ax.set_ylabel('frames')
    ax.set_title('Frame latency through the ROS graph at --speed 1')
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--json', metavar='FILE')
    ap.add_argument('--md', metavar='FILE', help=f'markdown summary (e.g. {MD})')
    ap.add_argument('--png', metavar='FILE', default=PNG)
    ap.add_argument('--duration', type=float, default=120.0, help='sim-s of the rt runs')
    ap.add_argument('--latency-duration', type=float, default=30.0, help='sim-s at --speed 1')
    ap.add_argument('--domain0', type=int, default=150, help='first ROS_DOMAIN_ID used')
    ap.add_argument('--no-executor-comparison', action='store_true')
    ap.add_argument(
        '--baseline',
        metavar='DIR',
        help='an earlier checkout with its own .venv (e.g. a fresh clone after its .ci/run): '
        'the one-process rt run alternates between it and this tree (--baseline-runs pairs), '
        'so that the speed-up holds on a noisy machine',
    )
    ap.add_argument('--baseline-runs', type=int, default=3)
    a = ap.parse_args(argv)
    out = {'cpus': os.cpu_count(), 'load_avg_at_start': os.getloadavg()[0]}
    t_start = time.monotonic()

    _log('pure cores ...')
    t_law, t_oracle, law_cls, mode = bench_law()
    out.update(
        law_step_us=t_law,
        oracle_law_step_us=t_oracle,
        law=f'{law_cls} ({mode})',
        ekf_predict_update_us=bench_ekf(),
        alloc_us=bench_alloc(),
    )
    _log(
        f'law_step_us {t_law:.1f} (oracle {t_oracle:.1f}), ekf_predict_update_us '
        f'{out["ekf_predict_update_us"]:.1f}, alloc_us {out["alloc_us"]:.1f}'
    )

    d = a.domain0
    kinds = ['events'] if a.no_executor_comparison else ['events', 'lean', 'stock']
    out['rt_factor_by_executor'] = {}
    out['duration_s'] = a.duration
    for i, kind in enumerate(kinds):
        _log(f'one process, {kind} executor, {a.duration:g} sim-s at --speed 0 ...')
        times = {} if kind == 'events' else None
        r = gb.launch_run(a.duration, 0, False, d + i, executor=kind, times=times)
        out['rt_factor_by_executor'][kind] = gb.rt_factor(r)
        if kind == 'events':
            out['callbacks_by_node'] = {'one_process': times}
            out['rt_factor_one_process'] = gb.rt_factor(r)
            out['ne_mean_m_one_process'] = r['ne_mean_m']
        _log(f'  rt {gb.rt_factor(r):.2f}x (ne_mean {r["ne_mean_m"]} m)')
    _log(f'multiprocess, {a.duration:g} sim-s at --speed 0 ...')
    times = {}
    r = gb.launch_run(a.duration, 0, True, d + 5, times=times)
    out['callbacks_by_node']['multiprocess'] = times
    out['rt_factor_multiprocess'] = gb.rt_factor(r)
    out['ne_mean_m_multiprocess'] = r['ne_mean_m']
    _log(f'  rt {gb.rt_factor(r):.2f}x (ne_mean {r["ne_mean_m"]} m)')
    if not a.no_executor_comparison:  # node processes on the LeanExecutor (not the default)
        _log('multiprocess with ROV_EXECUTOR=lean in every node process ...')
        r = gb.launch_run(a.duration, 0, True, d + 9, executor='lean')
        out['multiprocess_lean'] = {'rt_factor': gb.rt_factor(r), 'ne_mean_m': r['ne_mean_m']}
        _log(f'  {out["multiprocess_lean"]}')

    if a.baseline:
        out['baseline'] = gb.compare_baseline(a.baseline, a.baseline_runs, a.duration, d + 10)
        _log(f'  {out["baseline"]}')

    _log('the floor: the same graph with callbacks that do no work (scripts/graph_floor.py) ...')
    fl = out['floor'] = gb.measure_floor(a.duration, a.latency_duration, d + 11)
    frame_us = FRAME_S * 1e6
    out['frame_us'] = {k: frame_us / out[f'rt_factor_{k}'] for k in RT_TARGETS}
    out['callbacks_us_per_frame'] = {  # measured: the sum over the nodes of their callbacks
        k: sum(n['us_per_frame'] for n in out['callbacks_by_node'][k].values()) for k in RT_TARGETS
    }
    out['budget_us_per_frame'] = {
        k: frame_us / RT_TARGETS[k.replace('_lean', '')] - v['frame_us'] for k, v in fl.items()
    }
    _log(
        f'  callbacks {out["callbacks_us_per_frame"]}, budget {out["budget_us_per_frame"]} us/frame'
    )

    out['latency_ms'] = {}
    lats = {}
    for key, mp in (('one_process', False), ('multiprocess', True)):
        _log(f'latency, {key}, {a.latency_duration:g} sim-s at --speed 1 ...')
        with tempfile.TemporaryDirectory() as tmp:
            gb.launch_run(a.latency_duration, 1, mp, d + 6 + mp, stamp_dir=tmp)
            out['latency_ms'][key], lats[key] = latency_from_logs(tmp)
        _log(f'  {out["latency_ms"][key]}')

    _log('messages per frame ...')
    total, taken, per_topic, deliveries = gb.count_messages(d + 8)
    out.update(
        messages_per_frame=total,
        deliveries_per_frame=taken,
        per_topic=per_topic,
        subscriptions_per_topic=deliveries,
    )
    _log(f'  {total:.2f} messages / frame, {taken:.2f} deliveries / frame')
    out['wall_s'] = time.monotonic() - t_start
    out['load_avg_at_end'] = os.getloadavg()[0]
    plot(lats['one_process'], lats['multiprocess'], a.png)
    out['png'] = os.path.relpath(a.png, ROOT)
    text = json.dumps(out, indent=2)
    print(text)
    if a.json:
        with open(a.json, 'w') as f:
            f.write(text + '\n')
    if a.md:
        write_md(out, a.md)


def write_md(o, path):
    lo, lm = o['latency_ms']['one_process'], o['latency_ms']['multiprocess']

    def f(x, fmt='.2f'):
        return '-' if x is None else format(x, fmt)

    rows = [
        ('rt_factor_one_process', f(o['rt_factor_one_process']), '>= 30'),
        ('rt_factor_multiprocess', f(o['rt_factor_multiprocess']), '>= 12'),
        ('latency_ms one process p50 / p99 / max', f'{f(lo["p50"])} / {f(lo["p99"])} / '
         f'{f(lo["max"])}', 'p99 <= 2'),
        ('latency_ms multiprocess p50 / p99 / max', f'{f(lm["p50"])} / {f(lm["p99"])} / '
         f'{f(lm["max"])}', 'p99 <= 5'),
        ('law_step_us / oracle_law_step_us', f'{f(o["law_step_us"], ".1f")} / '
         f'{f(o["oracle_law_step_us"], ".1f")}', 'law <= oracle'),
        ('ekf_predict_update_us', f(o['ekf_predict_update_us'], '.1f'), ''),
        ('alloc_us', f(o['alloc_us'], '.1f'), ''),
        ('messages_per_frame / deliveries_per_frame',
         f'{f(o["messages_per_frame"])} / {f(o["deliveries_per_frame"])}', ''),
    ]  # fmt: skip
    ex = ', '.join(f'{k} {v:.2f}x' for k, v in o.get('rt_factor_by_executor', {}).items())
    top = sorted(o['per_topic'].items(), key=lambda kv: -kv[1])
    lines = [
        '# The ROS graph: speed and latency (issue 15)',
        '',
        'Written by `scripts/bench_graph.py --json docs/results/graph.json --md '
        'docs/results/graph.md` (one invocation: every figure below comes from the same run, '
        f'{o["wall_s"]:.0f} s of wall time; {o["cpus"]} cores, load average '
        f'{o["load_avg_at_start"]:.1f} at the start and {o["load_avg_at_end"]:.1f} at the end). '
        'How each key is measured: the docstring of scripts/bench_graph.py.',
        '',
        '| key | measured | target |',
        '|---|---|---|',
    ]
    lines += [f'| {a} | {b} | {c} |' for a, b, c in rows]
    lines += [
        '',
        f'One process by executor, the same {o.get("duration_s", 120):g} sim-s run: {ex} '
        '(events is the default; `ROV_EXECUTOR=lean|stock` selects another).',
        f'Closed loop of these runs: ne_mean {f(o.get("ne_mean_m_one_process"), ".4f")} m one '
        f'process, {f(o.get("ne_mean_m_multiprocess"), ".4f")} m multiprocess (node processes on '
        'the EventsExecutor as well). With the LeanExecutor in every node process instead: '
        + (
            f'{o["multiprocess_lean"]["rt_factor"]:.2f}x, ne_mean '
            f'{f(o["multiprocess_lean"]["ne_mean_m"], ".4f")} m (rov_msgs_py/executor.py, '
            'node_process_executor_kind).'
            if 'multiprocess_lean' in o
            else 'not measured.'
        ),
        '',
    ]
    fl = o.get('floor')
    if fl:

        def fr(k):
            lat = fl[k]['latency_ms']
            return (
                f'{fl[k]["rt_factor"]:.1f}x ({fl[k]["frame_us"]:.0f} us per frame), latency '
                f'p50 / p99 / max {lat["p50"]:.2f} / {lat["p99"]:.2f} / {lat["max"]:.2f} ms'
            )

        cb, bud, fu = o['callbacks_us_per_frame'], o['budget_us_per_frame'], o['frame_us']
        lines += [
            '**The floor** (`scripts/graph_floor.py`: the same five nodes, topics, types, QoS, '
            'executors and lockstep, callbacks that only publish prebuilt messages; no suite '
            f'with real callbacks can beat it): one process {fr("one_process")}; multiprocess '
            f'{fr("multiprocess")}; multiprocess on the LeanExecutor '
            f'{fr("multiprocess_lean")}.',
            '',
            f'The suite takes {fu["one_process"]:.0f} us per frame in one process, of which its '
            f'callbacks {cb["one_process"]:.0f} us (table below); the 30x target (667 us) leaves '
            f'the callbacks {bud["one_process"]:.0f} us over the floor. Across processes it takes '
            f'{fu["multiprocess"]:.0f} us per frame; there the 12x target (1667 us) leaves '
            f'{bud["multiprocess"]:.0f} us over the floor ({bud["multiprocess_lean"]:.0f} us '
            "over the LeanExecutor's floor; negative: that floor alone is slower than the "
            "target). (The node processes' callback times, in graph.json, overlap on the two "
            'cores and include the time a process waits for a core, so they do not add up to '
            'the frame.)',
            '',
            '| node (callbacks, one process) | us per frame | median us per call |',
            '|---|---|---|',
        ]
        for node, v in sorted(
            o['callbacks_by_node']['one_process'].items(), key=lambda kv: -kv[1]['us_per_frame']
        ):
            calls = sorted(v['callbacks'].items(), key=lambda kv: -kv[1]['calls'])
            per = ', '.join(f'{k} {c["median_us"]:.0f} (x{c["calls"]})' for k, c in calls)
            lines.append(f'| {node} | {v["us_per_frame"]:.0f} | {per} |')
        lines.append('')
    bl = o.get('baseline')
    if bl:
        lines += [
            f'Against the baseline tree {bl["commit"]} (`--baseline`), the one-process run '
            f'alternately in each, {len(bl["speedups"])} pairs: baseline '
            + ', '.join(f'{x:.2f}x' for x in bl['rt_factors_baseline'])
            + ', this tree '
            + ', '.join(f'{x:.2f}x' for x in bl['rt_factors'])
            + f': **{bl["speedup_median"]:.2f}x faster** (median of the pair ratios); ne_mean '
            f'{bl["ne_mean_m"]["baseline"]} m there, {bl["ne_mean_m"]["this_tree"]} m here.',
            '',
        ]
    lines += [
        'Messages per 20 ms frame, by topic (published; the suite takes each once per '
        'subscribing node): '
        + ', '.join(f'`{k}` {v:.2f} (x{o["subscriptions_per_topic"].get(k, 0)})' for k, v in top)
        + '.',
        '',
        f'![latency]({os.path.basename(o["png"])})',
    ]
    with open(path, 'w') as fh:
        fh.write('\n'.join(lines) + '\n')


if __name__ == '__main__':
    main()
