#!/usr/bin/env python3
"""Benchmark of the ROS graph (issues 15 and 29): how fast the suite runs through its topics, how
long a frame takes from the simulator's sensors to the allocator's thruster command, and what the
pure cores cost. Everything is measured in ONE invocation, so that the ratios hold on a noisy
machine.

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
  callbacks can beat it. ``rt_ratio_to_floor`` {``one_process``, ``multiprocess``}: the
  suite's rt factor over the floor's (issue 29's targets: at least 0.25 and 0.40,
  rov_bringup.graph_report.RT_TARGETS); ``budget_us_per_frame`` (the floor's keys): what those
  targets leave for the nodes' own work: the target's frame time less the floor's.
- ``frame_us``: the suite's wall time per frame of the rt runs; ``callbacks_by_node``
  {``one_process``, ``multiprocess``}: {node: {``us_per_frame``, ``callbacks``: {name:
  {``calls``, ``median_us``, ``median_cpu_us``}}, ``cpu_us_per_frame``}} of the same runs,
  every subscription and timer callback timed in wall and thread CPU time
  (ROV_CALLBACK_TIMES_DIR, rov_msgs_py.instrumentation.CallbackTimes), and
  ``callbacks_us_per_frame`` their wall time summed over the nodes.
- ``late_usbl_replay_us`` (when rov_bringup.twin_check has ``replay_cost``): the EKF's roll-back
  and re-filter of a late USBL fix, timed on its own in a headless run (thread CPU clock):
  {``n``, ``median_us``, ``max_us``, ...}.

- ``baseline`` (with ``--baseline DIR``: an earlier checkout with its own .venv): the
  one-process rt run alternately in DIR and in this tree, ``--baseline-runs`` pairs, and
  ``speedup_median``, the median of the pair ratios (each pair in the same conditions), and
  ``callbacks_us_per_frame`` {``baseline``, ``this_tree``}: {node: us per frame, the median
  over the pairs}. The baseline tree's own packages come first on its PYTHONPATH, so a copy
  that shares this tree's .venv runs its own code.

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

from rov_bringup import graph_bench as gb
from rov_bringup import graph_report, twin_check
from rov_bringup.bench import FRAME_S, bench_alloc, bench_ekf, bench_law, latency_from_logs

_log = gb.log
ROOT = cli.ROOT
PNG = os.path.join(cli.RESULTS, 'graph_latency.png')
MD = os.path.join(cli.RESULTS, 'graph.md')
RT_TARGETS = graph_report.RT_TARGETS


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
    out['rt_ratio_to_floor'] = {k: out[f'rt_factor_{k}'] / fl[k]['rt_factor'] for k in RT_TARGETS}
    out['budget_us_per_frame'] = {  # the target's frame time (a share of the floor's rt) less it
        k: v['frame_us'] / RT_TARGETS[k.replace('_lean', '')] - v['frame_us'] for k, v in fl.items()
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

    replay_cost = getattr(twin_check, 'replay_cost', None)
    if replay_cost is not None:
        _log('the late-USBL replay, headless ...')
        out['late_usbl_replay_us'] = replay_cost()
        _log(f'  {out["late_usbl_replay_us"]}')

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
    graph_report.plot(lats['one_process'], lats['multiprocess'], a.png)
    out['png'] = os.path.relpath(a.png, ROOT)
    text = json.dumps(out, indent=2)
    print(text)
    if a.json:
        with open(a.json, 'w') as f:
            f.write(text + '\n')
    if a.md:
        graph_report.write_md(out, a.md)


if __name__ == '__main__':
    main()
