"""What the measuring scripts (scripts/acceptance.py, plant_acceptance.py, dvl_gate.py, soak.py)
share: one named launcher run with its report and trace, the checks table of a Markdown report
and its exit code, the DP footprint figure, a process's memory and CPU from /proc, and the
table of the runs' logs (scripts/reproduce.py)."""

import os

import numpy as np

from rov_bringup import runs

_HZ = os.sysconf('SC_CLK_TCK')


def run(name, args, duration, seed, prefix='acceptance', out='.', cwd=None):
    """One launcher run of `duration` sim-s (station keeping unless `args` say otherwise), its
    report and trace in `out`; -> the report plus exit code and wall time."""
    rep = os.path.join(out, f'{prefix}_{name}.json')
    trace = os.path.join(out, f'{prefix}_{name}_trace.csv')
    spec = runs.RunSpec(
        args=['--duration', str(duration), '--seed', str(seed), '--quiet'] + args,
        report=rep,
        trace=trace,
        cwd=cwd,
    )
    shown = ['--duration', str(duration), '--seed', str(seed), '--report', rep, '--trace', trace]
    print(f'[{prefix}] {name}: {" ".join(shown + ["--quiet"] + args)}', flush=True)
    res = runs.run(spec)
    r = res.report
    r['exit_code'] = res.rc
    r['process_wall_s'] = res.wall_s
    print(
        f'[{prefix}] {name}: exit {res.rc}, ne_mean {r["ne_mean_m"]:.4f} m, '
        f'heading_rms {r["heading_rms_deg"]:.3f} deg, sim {r["sim_time_s"]:.1f} s in '
        f'{r["wall_time_s"]:.1f} s wall',
        flush=True,
    )
    return r


def footprint_png(traces, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(traces), figsize=(5 * len(traces), 5), squeeze=False)
    for ax, (name, csv) in zip(axes[0], traces):
        d = np.genfromtxt(csv, delimiter=',', names=True)
        sel = d['t'] >= d['metrics_from_s'][0]
        en, ee = d['n'][sel] - d['sp_n'][sel], d['e'][sel] - d['sp_e'][sel]
        ax.plot(ee, en, '.', ms=1.5, alpha=0.5)
        for r in (0.1, 0.2, 0.5):
            a = np.linspace(0, 2 * np.pi, 200)
            ax.plot(r * np.sin(a), r * np.cos(a), 'k--', lw=0.6)
            ax.text(r * 0.707, r * 0.707, f'{r} m', fontsize=7)
        ax.plot(0, 0, 'r+', ms=12)
        ax.set_aspect('equal')
        ax.set_xlim(-0.55, 0.55)
        ax.set_ylim(-0.55, 0.55)
        ax.set_xlabel('East error (m)')
        ax.set_ylabel('North error (m)')
        ax.set_title(f'DP footprint: {name}')
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f'[acceptance] wrote {path}')


def write_checks(f, checks):
    """The checks table of a Markdown report (`checks`: dicts what, value, target, ok)."""
    f.write('\n| check | value | target | result |\n|---|---|---|---|\n')
    for ch in checks:
        f.write(
            f'| {ch["what"]} | {ch["value"]} | {ch["target"]} | '
            f'{"pass" if ch["ok"] else "FAIL"} |\n'
        )


def run_row(name, r, heading_digits=3) -> str:
    """The start of a Markdown row of a run's report ``r``: ``| name | exit | ne_mean_m |
    ne_std_m | ne_max_m | down_rms_m | heading_rms_deg |``; the caller adds its own columns."""
    return (
        f'| {name} | {r["exit_code"]} | {r["ne_mean_m"]:.4f} | {r["ne_std_m"]:.4f} | '
        f'{r["ne_max_m"]:.4f} | {r["down_rms_m"]:.4f} | {r["heading_rms_deg"]:.{heading_digits}f} |'
    )


def exit_code(checks) -> int:
    """0 if every check passed, else 1."""
    return 0 if all(ch['ok'] for ch in checks) else 1


def read_rss_kb(pid: int) -> float:
    """VmRSS of `pid` in KB (/proc/PID/status)."""
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return float(line.split()[1])
    return float('nan')


def read_cpu_s(pid: int) -> float:
    """utime + stime of `pid` in seconds (/proc/PID/stat fields 14 and 15)."""
    with open(f'/proc/{pid}/stat') as f:
        rest = f.read().rsplit(')', 1)[1].split()
    return (int(rest[11]) + int(rest[12])) / _HZ


def growth_kb_per_sim_hour(sim_s, rss_kb, warmup_s: float, end_s: float = np.inf):
    """Least-squares slope of RSS over sim time in [warmup_s, end_s) (the samples at the end are
    the report and the shutdown), KB per sim-hour (None if fewer than 3 samples)."""
    t = np.asarray(sim_s, dtype=float)
    r = np.asarray(rss_kb, dtype=float)
    sel = (t >= warmup_s) & (t < end_s - 1.0)
    if np.sum(sel) < 3 or np.ptp(t[sel]) <= 0:
        return None
    slope = np.polyfit(t[sel], r[sel], 1)[0]  # KB per sim-second
    return float(slope * 3600.0)


#: log lines that say a run did not go as configured
LOG_ERROR_MARKS = ('[ERROR]', 'using default', 'using the default', 'Traceback')


def log_rows(outdir, ids, rcs) -> tuple:
    """The Markdown rows ``| run | exit | engine | error lines | WARN lines | first error line |``
    of the logs ``outdir/<id>.log`` (a value refused at start-up stops the launch with exit 2,
    so it shows here too); ``rcs``: {id: exit code} of the runs of this invocation, the others
    show ``earlier``. -> (rows, the ids of the runs that failed or logged an error)."""
    rows, bad = [], []
    for rid in ids:
        path = os.path.join(outdir, rid + '.log')
        if not os.path.exists(path):
            rows.append(f'| {rid} | - | - | - | - | no log |')
            bad.append(rid)
            continue
        with open(path, errors='replace') as f:
            lines = f.read().splitlines()
        errors = [ln for ln in lines if any(m in ln for m in LOG_ERROR_MARKS)]
        warns = [ln for ln in lines if '[WARN]' in ln]
        rc = rcs.get(rid, 'earlier')  # not run by this invocation (--only): its last log
        first = errors[0][:120].replace('|', '/') if errors else ''
        eng = runs.logged_engine(path)
        rows.append(f'| {rid} | {rc} | {eng} | {len(errors)} | {len(warns)} | {first} |')
        if errors or (rid in rcs and rcs[rid] != 0):
            bad.append(rid)
    return rows, bad


def engines_line(rows) -> str:
    """The line of a results table that says which engine its cases ran on (``rows``: dicts
    with 'case' and 'engine', rov_bringup.runs.logged_engine)."""
    on = {e: [r['case'] for r in rows if r.get('engine') == e] for e in ('headless', 'graph')}
    if not on['headless']:
        return 'Every case on the ROS 2 graph (`--engine graph`).'
    twin = (
        'the headless twin (`--engine headless`, the default: the same cores without rclpy, '
        'equal to the graph, [twin.md](twin.md))'
    )
    if len(on['headless']) == len(rows):
        return f'Every case on {twin}.'
    graph = ', '.join(on['graph'])
    return f'{len(on["headless"])} cases on {twin}' + (
        f'; on the graph, which only it can show: {graph}.' if graph else '.'
    )
