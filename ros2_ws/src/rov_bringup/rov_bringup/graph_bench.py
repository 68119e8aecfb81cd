"""The runs of the graph benchmark (scripts/bench_graph.py, issue 15): station-keeping launcher
runs with their rt factor, callback times and latency probes, the alternating comparison with a
baseline checkout, the floor graph (rov_bringup.graph_floor) and the messages per frame of an
in-process suite."""

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from rov_bringup import runs
from rov_bringup.bench import FRAME_S, callback_times


def log(msg):
    print(f'[bench_graph] {msg}', flush=True)


def launch_run(
    duration, speed, multiprocess, domain, executor=None, stamp_dir=None, tree=None, times=None
):
    """One scripts/launch.py station-keeping run -> its report. ``tree``: another checkout
    (with its own .venv) whose launcher runs instead of this one's (--baseline)."""
    with tempfile.NamedTemporaryFile(suffix='.json', delete=False) as f:
        rep = f.name
    args = ['--scenario', 'station-keeping', '--duration', str(duration), '--speed', str(speed)]
    args += ['--quiet'] + (['--multiprocess'] if multiprocess else [])
    env = {'ROV_EXECUTOR': executor or None}
    if tree:  # its own packages first (a tree may share this tree's .venv, whose paths are ours)
        src = os.path.join(os.path.abspath(tree), 'ros2_ws', 'src')
        env['PYTHONPATH'] = os.pathsep.join(
            os.path.join(src, d) for d in sorted(os.listdir(src)) if not d.startswith('.')
        )
    if stamp_dir:
        env['ROV_STAMP_LOG_DIR'] = stamp_dir
    tmp = tempfile.TemporaryDirectory() if times is not None else None
    if tmp:
        env['ROV_CALLBACK_TIMES_DIR'] = tmp.name
    spec = runs.RunSpec(args, report=rep, domain=domain, env=env, tree=tree,
                        timeout_s=duration * 4 + 300)  # fmt: skip
    p = runs.run(spec, capture=True)
    if p.rc != 0:
        raise RuntimeError(f'{" ".join(p.cmd)} failed ({p.rc}):\n{p.stderr[-2000:]}')
    r = p.report
    os.unlink(rep)
    r['process_wall_s'] = p.wall_s
    if tmp:
        times.update(callback_times(tmp.name, r['sim_time_s'] / FRAME_S))
        tmp.cleanup()
    return r


def rt_factor(r) -> float:
    return float(r['sim_time_s']) / float(r['wall_time_s'])


def compare_baseline(tree, pairs, duration, domain) -> dict:
    """The one-process rt run of ``tree`` and of this tree, alternately ``pairs`` times each
    (the same conditions for both, pair by pair) -> the factors, their ratios and medians."""
    tree = os.path.abspath(tree)
    commit = subprocess.run(
        ['git', '-C', tree, 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True
    ).stdout.strip()
    changed = subprocess.run(  # a baseline with local changes says which (e.g. its timing)
        ['git', '-C', tree, 'status', '--porcelain', '--untracked-files=no'],
        capture_output=True,
        text=True,
    ).stdout.split()[1::2]
    base, this, ne = [], [], {}
    nodes = {'baseline': {}, 'this_tree': {}}  # node -> [us per frame, one per run]
    cpu = {'baseline': {}, 'this_tree': {}}  # the same in CPU time (when the tree records it)
    for k in range(pairs):
        log(f'baseline {tree} ({commit}) against this tree, pair {k + 1}/{pairs} ...')
        tb, tt = {}, {}
        rb = launch_run(duration, 0, False, domain, tree=tree, times=tb)
        rt = launch_run(duration, 0, False, domain, times=tt)
        base.append(rt_factor(rb))
        this.append(rt_factor(rt))
        ne = {'baseline': rb['ne_mean_m'], 'this_tree': rt['ne_mean_m']}
        for key, times in (('baseline', tb), ('this_tree', tt)):
            for node, v in times.items():
                nodes[key].setdefault(node, []).append(v['us_per_frame'])
                if 'cpu_us_per_frame' in v:
                    cpu[key].setdefault(node, []).append(v['cpu_us_per_frame'])
    ratios = [t / b for t, b in zip(this, base)]
    return dict(
        tree=tree,
        commit=commit,
        changed_files=changed,
        rt_factors_baseline=base,
        rt_factors=this,
        speedups=ratios,
        speedup_median=float(np.median(ratios)),
        ne_mean_m=ne,
        # each node's callbacks, us per frame: the median over the pairs' runs
        callbacks_us_per_frame={
            key: {n: float(np.median(v)) for n, v in by.items()} for key, by in nodes.items()
        },
        callbacks_cpu_us_per_frame={
            key: {n: float(np.median(v)) for n, v in by.items()} for key, by in cpu.items()
        },
    )


def floor_run(frames, speed, multiprocess, domain, executor=None) -> dict:
    """One run of the floor (rov_bringup.graph_floor, scripts/graph_floor.py) in its own
    process -> its result (the JSON of its last line)."""
    cmd = [sys.executable, '-m', 'rov_bringup.graph_floor', '--frames', str(frames)]
    cmd += ['--speed', str(speed), '--domain', str(domain)]
    cmd += ['--multiprocess'] if multiprocess else []
    env = dict(os.environ)
    env.pop('ROV_EXECUTOR', None)
    if executor:
        env['ROV_EXECUTOR'] = executor
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=frames * 0.1 + 300)
    if p.returncode != 0:
        raise RuntimeError(f'{" ".join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}')
    log('  ' + p.stdout.splitlines()[-2])
    return json.loads(p.stdout.splitlines()[-1])


def measure_floor(duration, latency_duration, domain) -> dict:
    """The floor graph as the suite is measured: rt at --speed 0 over ``duration`` sim-s,
    latency at --speed 1 over ``latency_duration``; one process, multiprocess (node processes on
    their default executor) and multiprocess on the EventsExecutor."""
    frames, lat_frames = int(duration / FRAME_S), int(latency_duration / FRAME_S)
    out = {}
    for i, (key, mp, ex) in enumerate(
        (
            ('one_process', False, None),
            ('multiprocess', True, None),
            ('multiprocess_lean', True, 'lean'),
        )
    ):
        r = floor_run(frames, 0, mp, domain + i, ex)
        lat = floor_run(lat_frames, 1, mp, domain + i, ex)['latency_ms']
        out[key] = {'rt_factor': r['rt_factor'], 'frame_us': r['frame_us'], 'latency_ms': lat}
    return out


def count_messages(domain, t0=6.0, t1=16.0):
    """Messages per frame: one in-process run with a raw counting subscriber on every topic ->
    (published per frame, taken by the suite's subscriptions per frame, per topic, the suite's
    subscriptions per topic)."""
    runs.claim_domain(domain, 1)
    import importlib

    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from rov_bringup import mission, suite

    sc = mission.get_scenario('station-keeping')
    s = suite.InProcessSuite(sc, suite.scenario_overrides(sc, noise='field', seed=1, speed=0.0))
    try:
        assert s.spin_until_sim_time(1.0, wall_timeout_s=60)
        op = s.operator
        counts, subs = {}, []
        for name, types in op.get_topic_names_and_types():
            if name.endswith('/rosout') or name.endswith('/parameter_events'):
                continue
            counts[name] = 0

            def cb(_m, name=name):
                if t0 <= s.sim_time() < t1:
                    counts[name] += 1

            qos = QoSProfile(depth=500, reliability=ReliabilityPolicy.BEST_EFFORT)
            pkg, _, typ = types[0].split('/')
            msg_type = getattr(importlib.import_module(f'{pkg}.msg'), typ)
            subs.append(op.create_subscription(msg_type, name, cb, qos, raw=True))
        deliveries = {}
        for node in s.nodes.values():
            for sub in node.subscriptions:
                if sub in subs:
                    continue
                deliveries[sub.topic_name] = deliveries.get(sub.topic_name, 0) + 1
        assert s.spin_until_sim_time(t1 + 0.5, wall_timeout_s=120)
    finally:
        s.close()
    frames = (t1 - t0) / FRAME_S
    per_topic = {k: v / frames for k, v in sorted(counts.items()) if v}
    taken = sum(per_topic.get(k, 0.0) * n for k, n in deliveries.items())
    return sum(per_topic.values()), taken, per_topic, deliveries
