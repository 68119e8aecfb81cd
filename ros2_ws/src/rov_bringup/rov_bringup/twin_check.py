"""Twin = graph (issue 25): the headless twin and the one-process graph, run by the launcher
(rov_bringup.runs) on the same options, give the same report (every numeric field to a relative
1e-9; the wall-clock fields excepted, named) and trace, for the cases of the issue; and how much
faster the twin runs. ``scripts/twin_check.py`` is its command line (docs/results/twin.md).

For each case it runs the launcher with ``--engine headless`` and with the graph, one after the
other, compares the reports field by field (rov_bringup.headless.differences) and the 10 Hz
traces column by column, and measures the real-time factor of each (sim seconds over the wall
seconds of the simulation loop, the report's sim_time_s / wall_time_s, and over the whole
launcher process including start-up).
"""

import os
import tempfile
import time

from rov_bringup import headless, runs

#: CPU microseconds per 20 ms frame of 100x real time (the issue's twin speed)
TARGET_US = 200.0

CASES = {
    'station-keeping': [],
    '6dof': ['--plant', '6dof'],
    'faults': ['--faults', 'thruster_dead:3@60', 'usbl_lost@100+30', '--thruster-health'],
    'paper-4.1': ['--scenario', 'paper-4.1'],
}


def run_case(args, engine: str, tmp: str, duration: float):
    """One launcher run -> (report, trace lines, process wall seconds)."""
    report, trace = os.path.join(tmp, f'{engine}.json'), os.path.join(tmp, f'{engine}.csv')
    spec = runs.RunSpec(
        args=['--duration', f'{duration:g}', '--speed', '0', '--quiet'] + list(args),
        engine=engine,
        report=report,
        trace=trace,
    )
    res = runs.run(spec, capture=True)
    if res.status != 'ok':
        raise RuntimeError(
            f'{" ".join(res.cmd)}: {res.status}\n{res.stdout[-2000:]}{res.stderr[-2000:]}'
        )
    with open(trace) as f:
        return res.report, f.read().splitlines(), res.wall_s


def check(cases=None, duration: float = 300.0) -> dict:
    """Both engines for each case (names of CASES; default all) -> the comparison."""
    results = {}
    for name in cases or list(CASES):
        with tempfile.TemporaryDirectory(prefix='twin_check_') as tmp:
            twin, twin_trace, twin_wall = run_case(CASES[name], 'headless', tmp, duration)
            graph, graph_trace, graph_wall = run_case(CASES[name], 'graph', tmp, duration)
        diff = headless.differences(graph, twin)
        tdiff = trace_differences(graph_trace, twin_trace)
        sim = graph['sim_time_s']
        r = dict(
            options=CASES[name],
            fields=len(list(headless.flat(graph))),
            differing_fields=[[k, va, vb] for k, va, vb in diff],
            wall_fields={k: [graph[k], twin[k]] for k in headless.WALL_FIELDS},
            trace_rows=len(graph_trace) - 1,
            trace_differing_columns=tdiff,
            rt_headless=sim / twin['wall_time_s'],
            rt_graph=sim / graph['wall_time_s'],
            rt_headless_process=sim / twin_wall,
            rt_graph_process=sim / graph_wall,
        )
        r['speedup'] = r['rt_headless'] / r['rt_graph']
        r['speedup_process'] = r['rt_headless_process'] / r['rt_graph_process']
        results[name] = r
        print(
            f'{name}: {len(diff)} of {r["fields"]} fields differ, trace columns differing '
            f'{tdiff or "none"}; rt headless {r["rt_headless"]:.1f}x, graph {r["rt_graph"]:.1f}x,'
            f' ratio {r["speedup"]:.2f} (whole process {r["rt_headless_process"]:.1f}x / '
            f'{r["rt_graph_process"]:.1f}x = {r["speedup_process"]:.2f})',
            flush=True,
        )
    budget = frame_budget()
    print(
        'cpu us per frame: '
        + ', '.join(f'{k} {v:.0f}' for k, v in budget.items() if k != 'inside')
        + '; inside them: '
        + ', '.join(f'{k} {v:.0f}' for k, v in budget['inside'].items()),
        flush=True,
    )
    replay = replay_cost()
    print(
        f'late-USBL replay: {replay["n"]} replays, median {replay["median_us"]:.0f} us, max '
        f'{replay["max_us"]:.0f} us ({replay["entries_median"]:g} entries re-filtered, median)',
        flush=True,
    )
    return dict(
        duration_s=duration,
        load_average=os.getloadavg(),
        cases=results,
        cpu_us_per_frame=budget,
        late_usbl_replay_us=replay,
    )


def trace_differences(a, b, rtol=1e-9):
    """{column: rows that differ} of two trace CSVs (same header), values compared as printed
    (%.6g) within rtol."""
    cols = a[0].split(',')
    out = {}
    if len(a) != len(b) or a[0] != b[0]:
        return {'(shape)': abs(len(a) - len(b))}
    for ra, rb in zip(a[1:], b[1:]):
        if ra == rb:
            continue
        for c, x, y in zip(cols, ra.split(','), rb.split(',')):
            if x != y and not abs(float(x) - float(y)) <= rtol * max(abs(float(x)), abs(float(y))):
                out[c] = out.get(c, 0) + 1
    return out


def frame_budget(duration_s: float = 60.0) -> dict:
    """CPU microseconds per frame of the headless station keeping, by core (each core's calls
    timed with the thread's CPU clock, the twin being one thread; "glue": the twin's own frame
    work, the message values and the order between the cores)."""
    from types import SimpleNamespace

    from rov_bringup import headless

    acc = {}
    inner_acc = {}  # calls inside the cores (in their totals, not beside them)
    clock = time.thread_time  # not the process clock: it adds idle BLAS threads' spinning
    parts = (
        ('sim', 'SimCore', ('frame',)),
        ('ekf', 'EkfCore', ('on_sensor', 'on_timer', 'diagnostics')),
        ('ctl', 'DpSupervisor', ('on_odometry', 'tick', 'enable', 'on_position_alarm')),
        ('alloc', 'AllocatorCore', ('on_wrench', 'on_timer', 'on_dp_enabled')),
        ('op', 'OperatorCore', ('on_truth', 'after_truth', 'on_state', 'on_command')),
    )

    #: what inside the cores is timed as well: (core, attribute path, method, label)
    inner = (
        ('ekf', 'ekf', 'update', "EkfCore: filterpy's update"),
        ('ekf', 'ekf', 'predict', "EkfCore: filterpy's predict"),
        ('ctl', 'law', 'compute', 'DpSupervisor: the law'),
        ('ctl', 'ref_model', 'step', 'DpSupervisor: the reference model'),
        ('alloc', 'pipe.alloc', 'allocate', 'AllocatorCore: allocate'),
    )

    def timed(f, label, into=acc):
        def w(*a, **k):
            t0 = clock()
            try:
                return f(*a, **k)
            finally:
                into[label] = into.get(label, 0.0) + clock() - t0

        return w

    init = headless.Twin.__init__

    per_core = [True]

    def twin_init(self, *a, **k):
        init(self, *a, **k)
        for attr, label, names in parts if per_core[0] else ():
            core = getattr(self, attr)
            for n in names:
                setattr(core, n, timed(getattr(core, n), label))
        for attr, path, n, label in inner if per_core[0] else ():
            obj = getattr(self, attr)
            for part in path.split('.'):
                obj = getattr(obj, part)
            setattr(obj, n, timed(getattr(obj, n), label, inner_acc))
        self.run = timed(self.run, 'total')

    cfg = SimpleNamespace(
        scenario='station-keeping', plant=None, controller=None, duration=duration_s, speed=0.0,
        noise=None, seed=1, faults=[], thruster_health=False, params=[], report=None,
        trace=None, quiet=True, namespace='/rov',
    )  # fmt: skip
    headless.simulate(SimpleNamespace(**dict(vars(cfg), duration=2.0)))  # imports, JIT caches
    headless.Twin.__init__ = twin_init
    try:
        headless.simulate(cfg)
        timed_total = acc.pop('total')
        per_core[0] = False  # the same run with only its loop timed: the wrappers' own cost
        headless.simulate(cfg)
        untimed_total = acc.pop('total')
    finally:
        headless.Twin.__init__ = init
    frames = duration_s / 0.02
    total = 1e6 * timed_total / frames
    out = {k: 1e6 * v / frames for k, v in sorted(acc.items(), key=lambda kv: -kv[1])}
    out['glue'] = total - sum(out.values())
    out['total'] = total
    out['total_untimed'] = 1e6 * untimed_total / frames
    out['inside'] = {k: 1e6 * v / frames for k, v in inner_acc.items()}
    return out


def _outside(b) -> str:
    """'; EkfCore outside filterpy N, ...': each core less the parts timed inside it."""
    inside = b.get('inside') or {}
    rest = {}
    for k, v in inside.items():
        core = k.split(':')[0]
        if core in b:
            rest[core] = rest.get(core, b[core]) - v
    names = {'EkfCore': "filterpy's update and predict", 'DpSupervisor': 'the law and the '
             'reference model', 'AllocatorCore': 'allocate'}  # fmt: skip
    return ''.join(f'; {c} outside {names.get(c, "those")}: {v:.0f}' for c, v in rest.items())


def markdown(out) -> str:
    lines = [
        '# Twin = graph (issue 25)',
        '',
        'Written by `scripts/twin_check.py --out docs/results` (one invocation; '
        f'{out["duration_s"]:g} sim-s per run, `--speed 0`; load average at the end '
        + ' / '.join(f'{x:.1f}' for x in out['load_average'])
        + '). Each case runs `./scripts/run --engine headless` and `./scripts/run` (the '
        'one-process graph) with the same options; the reports are compared field by field to a '
        'relative 1e-9 (wall-clock fields excepted: '
        + ', '.join(f'`{k}`' for k in ('wall_time_s', 'startup_wall_s'))
        + '), the 10 Hz traces column by column. The real-time factor is sim_time_s / wall_time_s '
        '(the simulation loop); "process" divides by the wall time of the whole launcher process, '
        'start-up included.',
        '',
        '| case | options | fields differing | trace columns differing | rt headless | rt graph '
        '| ratio | rt process headless / graph |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for name, r in out['cases'].items():
        td = ', '.join(f'{k} ({v} rows)' for k, v in r['trace_differing_columns'].items())
        lines.append(
            f'| {name} | `{" ".join(r["options"]) or "(defaults)"}` | '
            f'{len(r["differing_fields"])} of {r["fields"]} | {td or "none"} | '
            f'{r["rt_headless"]:.1f}x | {r["rt_graph"]:.1f}x | {r["speedup"]:.2f} | '
            f'{r["rt_headless_process"]:.1f}x / {r["rt_graph_process"]:.1f}x |'
        )
    b = out['cpu_us_per_frame']
    lines += [
        '',
        'Differing fields, if any, per case: '
        + (
            '; '.join(
                f'{n}: '
                + ', '.join(f'{k} ({va!r} vs {vb!r})' for k, va, vb in r['differing_fields'])
                for n, r in out['cases'].items()
                if r['differing_fields']
            )
            or 'none.'
        ),
        '',
        'A trace column that differs with truth feedback (`paper-4.1`) is `est_sig_n` / '
        "`est_sig_e`, the EKF's N / E standard deviation: there nothing waits for the EKF's "
        'output timer, and the graph runs it when its timer thread gets to it, at times a frame '
        'later; the twin runs it in the frame of its clock tick. The report does not use these '
        'columns (docs/architecture.md "The headless twin"). Beyond these four cases: a USBL '
        'spoof (`--faults usbl_spoof=30@30+30`) whose alarm a 1 Hz diagnostics status clears '
        'gives the same closed loop but a dp/state phase that depends on the order in which the '
        "graph's executor runs the EKF's two timers of one clock tick, which changes from one "
        'graph run to the next (there the reference-error metrics differ between two graph runs '
        'as well).',
        '',
        f"Where the twin's frame goes (CPU microseconds per frame of the station keeping, "
        f'{b["total"]:.0f} in all; each core timed with the thread CPU clock): '
        + ', '.join(
            f'{k} {v:.0f}' for k, v in b.items() if k not in ('total', 'total_untimed', 'inside')
        )
        + '. '
        + (
            'Inside them: ' + ', '.join(f'{k} {v:.0f}' for k, v in b['inside'].items()) + '. '
            if b.get('inside')
            else ''
        )
        + (
            f'The same run with only its loop timed: {b["total_untimed"]:.0f} us per frame. '
            if 'total_untimed' in b
            else ''
        )
        + (
            f'100x real time needs at most {TARGET_US:.0f} us per frame of 20 ms: '
            + (
                'met.'
                if b.get('total_untimed', b['total']) <= TARGET_US
                else f'not met; the cores alone take {b["total"] - b["glue"]:.0f} us, their '
                "arithmetic on arrays of 4 to 15 numbers (filterpy's EKF, the law's compiled "
                'step, the bounded allocation, the RK4 plant) and the numpy calls around it'
                + _outside(b)
                + '.'
            )
        ),
    ]
    rp = out.get('late_usbl_replay_us')
    if rp and rp.get('n'):
        lines += [
            '',
            f'The late-USBL replay on its own (`rov_bringup.twin_check.replay_cost`: every '
            f'roll-back and re-filter of the EKF in 60 s of the headless station keeping, timed '
            f'with the thread CPU clock): {rp["n"]} replays, median {rp["median_us"]:.0f} us, max '
            f'{rp["max_us"]:.0f} us, {rp["entries_median"]:g} buffered measurements re-filtered '
            "per replay (median); filterpy's update runs for each of them.",
        ]
    return '\n'.join(lines) + '\n'


def replay_cost(duration_s: float = 60.0, scenario: str = 'station-keeping') -> dict:
    """The late-USBL replay on its own (issue 29): every roll-back and re-filter of the EKF
    (rov_ekf.ekf.DpEkf._replay_from, the call a late fix makes) in a headless run, timed with
    the thread's CPU clock (the process clock also counts the BLAS library's worker threads:
    it read single replays of 1.05 ms as 5 ms) -> {'n', 'median_us', 'max_us', 'mean_us',
    'entries_median'} (entries: the buffered measurements each replay re-filters)."""
    from types import SimpleNamespace

    from rov_ekf.ekf import DpEkf

    cfg = SimpleNamespace(
        scenario=scenario, plant=None, controller=None, duration=duration_s, speed=0.0,
        noise=None, seed=1, faults=[], thruster_health=False, params=[], report=None,
        trace=None, quiet=True, namespace='/rov',
    )  # fmt: skip
    headless.simulate(SimpleNamespace(**dict(vars(cfg), duration=2.0)))  # imports, JIT caches
    original = DpEkf._replay_from
    times, entries = [], []
    clock = time.thread_time_ns

    def timed(self, i):
        n = len(self.history.entries) - i
        t0 = clock()
        try:
            return original(self, i)
        finally:
            times.append((clock() - t0) * 1e-3)
            entries.append(n)

    DpEkf._replay_from = timed
    try:
        headless.simulate(cfg)
    finally:
        DpEkf._replay_from = original
    if not times:
        return dict(n=0, median_us=None, max_us=None, mean_us=None, entries_median=None)
    import statistics

    return dict(
        n=len(times),
        median_us=statistics.median(times),
        max_us=max(times),
        mean_us=statistics.fmean(times),
        entries_median=statistics.median(entries),
    )


#: what one budget process of compare_budget runs (in this tree or the baseline's): the frame
#: budget and the replay cost (timed here, so that a tree without replay_cost has it too)
_BUDGET_CODE = r"""
import json, statistics, time
from types import SimpleNamespace
from rov_bringup import headless, twin_check
from rov_ekf.ekf import DpEkf
time.process_time = time.thread_time  # a baseline's frame_budget on the same (thread) clock
b = twin_check.frame_budget(DURATION)
b.update({'inside: ' + k: v for k, v in b.pop('inside', {}).items()})
orig, times = DpEkf._replay_from, []
def timed(self, i):
    t0 = time.thread_time_ns()
    try:
        return orig(self, i)
    finally:
        times.append((time.thread_time_ns() - t0) * 1e-3)
DpEkf._replay_from = timed
headless.simulate(SimpleNamespace(scenario='station-keeping', plant=None, controller=None,
    duration=DURATION, speed=0.0, noise=None, seed=1, faults=[], thruster_health=False,
    params=[], report=None, trace=None, quiet=True, namespace='/rov'))
b['late-USBL replay median'] = statistics.median(times)
b['late-USBL replay max'] = max(times)
print('BUDGET' + json.dumps(b))
"""


def compare_budget(baseline: str, reps: int = 3, duration_s: float = 60.0) -> dict:
    """The frame budget (:func:`frame_budget`) and the late-USBL replay of this tree and of
    the checkout ``baseline`` (another commit: its ros2_ws/src packages first on the path, this
    tree's interpreter), in alternating processes, ``reps`` each -> {key: [baseline, this
    tree]}, the smallest value of each (the least disturbed by the machine's load)."""
    import glob
    import json
    import subprocess
    import sys

    code = _BUDGET_CODE.replace('DURATION', repr(float(duration_s)))
    src = sorted(glob.glob(os.path.join(os.path.abspath(baseline), 'ros2_ws', 'src', '*')))
    if not src:
        raise ValueError(f'{baseline}: no ros2_ws/src packages')
    runs_ = {'baseline': [], 'this': []}
    for _ in range(reps):
        for which in runs_:
            env = dict(os.environ)
            if which == 'baseline':
                env['PYTHONPATH'] = os.pathsep.join(src + [env.get('PYTHONPATH', '')])
            p = subprocess.run(
                [sys.executable, '-c', code], env=env, capture_output=True, text=True, cwd='/'
            )
            line = [ln for ln in p.stdout.splitlines() if ln.startswith('BUDGET')]
            if p.returncode != 0 or not line:
                raise RuntimeError(f'budget run ({which}) failed:\n{p.stderr[-2000:]}')
            runs_[which].append(json.loads(line[0][len('BUDGET') :]))
    keys = [k for k in runs_['this'][0] if all(k in r for r in runs_['baseline'])]
    return {
        k: [min(r[k] for r in runs_['baseline']), min(r[k] for r in runs_['this'])] for k in keys
    }


def compare_markdown(cmp: dict, baseline: str, commit: str, reps: int, load) -> str:
    lines = [
        '',
        f'Before and after (`scripts/twin_check.py --baseline` {commit}: the frame budget and '
        f'the late-USBL replay of that commit and of this tree, {reps} alternating processes '
        'each, the smallest value of each; CPU microseconds; load average at the end '
        + ' / '.join(f'{x:.1f}' for x in load)
        + '):',
        '',
        '| | baseline | this tree |',
        '|---|---|---|',
    ]
    for k, (b, t) in cmp.items():
        lines.append(f'| {k} | {b:.0f} | {t:.0f} |')
    return '\n'.join(lines) + '\n'
