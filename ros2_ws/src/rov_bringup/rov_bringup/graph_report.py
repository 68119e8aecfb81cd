"""docs/results/graph.md and its latency PNG from scripts/bench_graph.py's JSON (the keys: that
script's docstring). Every figure is read from the one invocation's JSON."""

import os

import numpy as np

#: issue 29's rt targets, as shares of the floor's rt factor (scripts/graph_floor.py)
RT_TARGETS = {'one_process': 0.25, 'multiprocess': 0.40}
#: issue 29's latency targets, p99 in ms
P99_TARGETS_MS = {'one_process': 3.0, 'multiprocess': 8.0}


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


def _f(x, fmt='.2f'):
    return '-' if x is None else format(x, fmt)


def _met(ok) -> str:
    return '**met**' if ok else '**not met**'


def target_rows(o) -> list:
    """(key, measured, target, met) of issue 29's targets: the table of graph.md and the
    README."""
    fl, ratio = o['floor'], o['rt_ratio_to_floor']
    rows = []
    for k in ('one_process', 'multiprocess'):
        t = RT_TARGETS[k]
        rows.append((
            f'rt_factor_{k} / floor',
            f'{o[f"rt_factor_{k}"]:.2f}x / {fl[k]["rt_factor"]:.1f}x = {ratio[k]:.3f}',
            f'>= {t:.2f} of the floor ({t * fl[k]["rt_factor"]:.1f}x)',
            _met(ratio[k] >= t),
        ))  # fmt: skip
    for k, name in (('one_process', 'one process'), ('multiprocess', 'multiprocess')):
        lat = o['latency_ms'][k]
        rows.append((
            f'latency_ms {name} p50 / p99 / max',
            f'{_f(lat["p50"])} / {_f(lat["p99"])} / {_f(lat["max"])}',
            f'p99 <= {P99_TARGETS_MS[k]:g}',
            _met(lat['p99'] is not None and lat['p99'] <= P99_TARGETS_MS[k]),
        ))  # fmt: skip
    rows.append((
        'law_step_us / oracle_law_step_us',
        f'{_f(o["law_step_us"], ".1f")} / {_f(o["oracle_law_step_us"], ".1f")}',
        'law <= oracle',
        _met(o['law_step_us'] <= o['oracle_law_step_us']),
    ))  # fmt: skip
    rp = o.get('late_usbl_replay_us')
    if rp:
        rows.append((
            'late_usbl_replay_us median / max',
            f'{rp["median_us"]:.0f} / {rp["max_us"]:.0f} (n {rp["n"]})',
            'measured on its own, thread CPU clock (before and after: twin.md)',
            '',
        ))  # fmt: skip
    return rows


def write_md(o, path):
    lines = [
        '# The ROS graph: speed and latency (issues 15 and 29)',
        '',
        'Written by `scripts/bench_graph.py --json docs/results/graph.json --md '
        'docs/results/graph.md` (one invocation: every figure below comes from the same run, '
        f'{o["wall_s"]:.0f} s of wall time; {o["cpus"]} cores, load average '
        f'{o["load_avg_at_start"]:.1f} at the start and {o["load_avg_at_end"]:.1f} at the end). '
        'How each key is measured: the docstring of scripts/bench_graph.py. The targets are '
        "issue 29's: shares of the floor's real-time factor measured in the same invocation.",
        '',
        '| key | measured | target | |',
        '|---|---|---|---|',
    ]
    lines += [f'| {a} | {b} | {c} | {d} |' for a, b, c, d in target_rows(o)]
    lines += [
        f'| ekf_predict_update_us | {_f(o["ekf_predict_update_us"], ".1f")} | | |',
        f'| alloc_us | {_f(o["alloc_us"], ".1f")} | | |',
        f'| messages_per_frame / deliveries_per_frame | {_f(o["messages_per_frame"])} / '
        f'{_f(o["deliveries_per_frame"])} | | |',
    ]
    ex = ', '.join(f'{k} {v:.2f}x' for k, v in o.get('rt_factor_by_executor', {}).items())
    lines += [
        '',
        f'One process by executor, the same {o.get("duration_s", 120):g} sim-s run: {ex} '
        '(events is the default; `ROV_EXECUTOR=lean|stock` selects another).',
        f'Closed loop of these runs: ne_mean {_f(o.get("ne_mean_m_one_process"), ".4f")} m one '
        f'process, {_f(o.get("ne_mean_m_multiprocess"), ".4f")} m multiprocess (node processes '
        'on the EventsExecutor as well). With the LeanExecutor in every node process instead: '
        + (
            f'{o["multiprocess_lean"]["rt_factor"]:.2f}x, ne_mean '
            f'{_f(o["multiprocess_lean"]["ne_mean_m"], ".4f")} m (rov_msgs_py/executor.py, '
            'node_process_executor_kind).'
            if 'multiprocess_lean' in o
            else 'not measured.'
        ),
        '',
    ]
    lines += _floor_lines(o) + _baseline_lines(o)
    top = sorted(o['per_topic'].items(), key=lambda kv: -kv[1])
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


def _floor_lines(o) -> list:
    fl = o.get('floor')
    if not fl:
        return []

    def fr(k):
        lat = fl[k]['latency_ms']
        return (
            f'{fl[k]["rt_factor"]:.1f}x ({fl[k]["frame_us"]:.0f} us per frame), latency '
            f'p50 / p99 / max {lat["p50"]:.2f} / {lat["p99"]:.2f} / {lat["max"]:.2f} ms'
        )

    cb, bud, fu = o['callbacks_us_per_frame'], o['budget_us_per_frame'], o['frame_us']
    t1, tm = RT_TARGETS['one_process'], RT_TARGETS['multiprocess']
    lines = [
        '**The floor** (`scripts/graph_floor.py`: the same five nodes, topics, types, QoS, '
        'executors and lockstep, callbacks that only publish prebuilt messages; no suite '
        f'with real callbacks can beat it): one process {fr("one_process")}; multiprocess '
        f'{fr("multiprocess")}; multiprocess on the LeanExecutor {fr("multiprocess_lean")}.',
        '',
        f'The suite takes {fu["one_process"]:.0f} us per frame in one process, of which its '
        f"callbacks {cb['one_process']:.0f} us (wall; table below); {t1:g} of the floor's rt "
        f'leaves the callbacks {bud["one_process"]:.0f} us over the floor. Across processes '
        f'it takes {fu["multiprocess"]:.0f} us per frame; {tm:g} of the floor leaves '
        f"{bud['multiprocess']:.0f} us. (The node processes' callback times, in graph.json, "
        'overlap on the two cores and include the time a process waits for a core, so they do '
        "not add up to the frame; the CPU columns are the thread's own time, which a loaded "
        "machine's preemption does not inflate.)",
        '',
        '| node (callbacks, one process) | us per frame, wall / CPU | median us per call '
        '(wall / CPU) |',
        '|---|---|---|',
    ]
    nodes = o['callbacks_by_node']['one_process']
    for node, v in sorted(nodes.items(), key=lambda kv: -kv[1]['us_per_frame']):
        calls = sorted(v['callbacks'].items(), key=lambda kv: -kv[1]['calls'])
        per = ', '.join(
            f'{k} {c["median_us"]:.0f} / {_f(c.get("median_cpu_us"), ".0f")} (x{c["calls"]})'
            for k, c in calls
        )
        lines.append(
            f'| {node} | {v["us_per_frame"]:.0f} / {_f(v.get("cpu_us_per_frame"), ".0f")} | {per} |'
        )
    return lines + ['']


def _baseline_lines(o) -> list:
    bl = o.get('baseline')
    if not bl:
        return []
    lines = [
        f'**Against the baseline tree** {bl["commit"] or bl["tree"]} (`--baseline`), the '
        f'one-process run alternately in each, {len(bl["speedups"])} pairs: baseline '
        + ', '.join(f'{x:.2f}x' for x in bl['rt_factors_baseline'])
        + ', this tree '
        + ', '.join(f'{x:.2f}x' for x in bl['rt_factors'])
        + f': **{bl["speedup_median"]:.2f}x faster** (median of the pair ratios); ne_mean '
        f'{bl["ne_mean_m"]["baseline"]} m there, {bl["ne_mean_m"]["this_tree"]} m here.',
        '',
    ]
    per, cpu = bl.get('callbacks_us_per_frame'), bl.get('callbacks_cpu_us_per_frame') or {}
    if bl.get('changed_files'):
        lines[0] = lines[0].replace(
            ' (`--baseline`)',
            f' with local changes to {", ".join(bl["changed_files"])} (`--baseline`)',
        )
    if per:
        b, t = per['baseline'], per['this_tree']
        cb, ct = cpu.get('baseline', {}), cpu.get('this_tree', {})
        both = [n for n in sorted(b, key=lambda n: -b[n]) if n in t]
        has_cpu = all(n in cb and n in ct for n in both)
        lines += [
            '| node (callbacks, one process) | baseline us per frame, wall'
            + (' / CPU' if has_cpu else '') + ' | this tree | ratio |',
            '|---|---|---|---|',
        ]  # fmt: skip

        def row(name, wb, wt, xb=None, xt=None):
            if has_cpu:
                return (
                    f'| {name} | {wb:.0f} / {xb:.0f} | {wt:.0f} / {xt:.0f} | '
                    f'{wt / wb:.2f} / {xt / xb:.2f} |'
                )
            return f'| {name} | {wb:.0f} | {wt:.0f} | {wt / wb:.2f} |'

        for n in both:
            lines.append(row(n, b[n], t[n], cb.get(n), ct.get(n)))
        total = [sum(d.get(n, 0.0) for n in both) for d in (b, t, cb, ct)]
        lines += [row('all', *total) if has_cpu else row('all', *total[:2]), '']
    return lines
