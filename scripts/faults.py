#!/usr/bin/env python3
"""Faults with a defined response: every case is an ordinary ``scripts/launch.py`` run (station
keeping, ``--noise field``, 300 sim-s, its own ROS_DOMAIN_ID) with one fault from t = 60 s, when DP
(engaged at 5 s) holds. The faults are the sim's fault injection (rov_sim/faults.py, launch.py
``--faults``) and, for the processes, the launcher's ``--kill NODE@T`` drill in
``--multiprocess`` (at ``--speed 2``: the respawn takes real seconds). The sim's faults run
headless (the twin, equal to the graph) unless ``--engine graph``; the kill drills only the
graph can show, so they run on it either way (a line says so).

    scripts/faults.py [--json FILE] [--out DIR] [--jobs N] [--duration S] [--only CASE ...]
                      [--tables-only] [--engine headless|graph]

Writes the JSON ``{"cases": [{"case", "ne_mean_m", "ne_max_m", "heading_rms_deg", "survived",
"response", ...}]}``, docs/results/faults.md and docs/results/faults_*.png.

A case *survived* when its run ended normally, the N-E error never exceeded ``DIVERGED_NE_M``,
the vehicle never left NE_MAX_LIMIT_M (1 m) around its setpoint, its depth error rms stayed
within DOWN_RMS_LIMIT_M (0.25 m), and its own criteria hold
(listed per case in the table): the mean N-E error within its limit
(0.15 m for a flagged dead thruster, 0.25 m otherwise), for estimate faults the estimate kept
within 1 m of the truth and the alarm raised, after a USBL outage a recovery jump of at most 3
sigma, after a kill -9 zero thrust within 0.5 s and DP holding again.
"""

import json
import math
import os
from dataclasses import dataclass, field
from typing import Callable, List

import cli_common as cli
import numpy as np

from rov_bringup import engines, runs
from rov_bringup.results import engines_line

ROOT = cli.ROOT
RESULTS = cli.RESULTS
T_FAULT = 60.0
DIVERGED_NE_M = 5.0
NE_MAX_LIMIT_M = 1.0  # a net cage: the vehicle must never leave 1 m around its setpoint
NE_LIMIT_M = 0.25
DOWN_RMS_LIMIT_M = 0.25  # depth held too
NE_LIMIT_DEAD_FLAGGED_M = 0.15
EST_LIMIT_M = 1.0
JUMP_LIMIT_SIGMA = 3.0
ZERO_THRUST_LIMIT_S = 0.5


@dataclass
class Case:
    name: str
    what: str
    args: List[str]
    ne_limit: float = NE_LIMIT_M
    checks: List[Callable] = field(default_factory=list)  # f(rep, tr, row) -> (ok, text)
    window: tuple = (T_FAULT, T_FAULT)  # the fault's span (for the estimate checks, plots)
    note: str = ''  # the defined response, in words (the table's response column)


def _est_error(tr, t0, t1):
    """max N-E distance of the EKF estimate from the truth in [t0, t1]."""
    m = (tr['t'] >= t0) & (tr['t'] <= t1) & np.isfinite(tr['est_n'])
    if not np.any(m):
        return None
    return float(np.max(np.hypot(tr['est_n'][m] - tr['n'][m], tr['est_e'][m] - tr['e'][m])))


def check_estimate(limit=EST_LIMIT_M, settle_s=10.0):
    def f(rep, tr, row, case):
        t0, t1 = case.window
        err = _est_error(tr, t0, t1 + settle_s)
        row['estimate_error_max_m'] = err
        return err is not None and err <= limit, f'estimate within {err:.2f} m of the truth'

    return f


def check_alarm(rep, tr, row, case):
    """The alarm of the EKF's position check on dp/state during the fault."""
    t0, t1 = case.window
    a = tr.get('position_alarm')
    if a is None:
        return False, 'no position_alarm column in the trace'
    m = (tr['t'] >= t0) & (tr['t'] <= t1 + 5.0)
    n = int(np.sum(a[m] > 0))
    row['alarm_samples'] = n
    return n > 0, f'alarm raised ({n / 10.0:.1f} s)' if n else 'no alarm'


def check_recovery_jump(rep, tr, row, case):
    """The largest 0.1 s step of the estimate in the 10 s after the outage, in units of the
    estimate's own sigma just before the first fix."""
    _t0, t1 = case.window
    t = tr['t']
    i_before = int(np.searchsorted(t, t1)) - 1
    sel = (t >= t1 - 0.1) & (t <= t1 + 10.0)
    idx = np.flatnonzero(sel)
    if i_before < 0 or len(idx) < 2:
        return False, 'no samples around the recovery'
    sn, se = tr['est_sig_n'][i_before], tr['est_sig_e'][i_before]
    dn = np.abs(np.diff(tr['est_n'][idx]))
    de = np.abs(np.diff(tr['est_e'][idx]))
    k = float(np.max(np.maximum(dn / sn, de / se)))
    jump = float(np.max(np.hypot(dn, de)))
    row['recovery_jump_m'] = jump
    row['recovery_jump_sigma'] = k
    row['sigma_before_recovery_m'] = [float(sn), float(se)]
    return k <= JUMP_LIMIT_SIGMA, (
        f'sigma grew to {max(sn, se):.2f} m; recovery jump {jump:.2f} m = {k:.1f} sigma'
    )


def check_kill(rep, tr, row, case):
    loss = rep.get('node_loss') or {}
    kills = loss.get('kills') or []
    if not kills or kills[0].get('zero_after_s') is None:
        return False, 'no zero thrust seen after the kill'
    z = kills[0]['zero_after_s']
    row['zero_thrust_after_s'] = z
    ev = loss.get('events') or []
    back = next((e for e in ev if 'respawned' in e[2]), None)
    hold = next((e for e in ev if e[2].startswith('dp hold: holding')), None)
    row['respawned_after_s'] = None if back is None else round(back[0] - T_FAULT, 2)
    row['dp_again_after_s'] = None if hold is None else round(hold[0] - T_FAULT, 2)
    ok = z <= ZERO_THRUST_LIMIT_S and back is not None and hold is not None
    txt = f'thrust zero after {z:.2f} s'
    t = tr['t']
    i0 = int(np.searchsorted(t, T_FAULT)) - 1
    t1 = hold[0] if hold is not None else t[-1]
    m = (t >= T_FAULT) & (t <= t1)
    if i0 >= 0 and np.any(m) and np.isfinite(tr['sp_n'][i0]):
        drift = float(np.max(np.hypot(tr['n'][m] - tr['sp_n'][i0], tr['e'][m] - tr['sp_e'][i0])))
        rise = float(tr['sp_d'][i0] - np.min(tr['d'][m]))
        row['drift_unpowered_m'] = drift
        row['rise_unpowered_m'] = rise
        txt += f' (unpowered until DP was back: drifted {drift:.1f} m, rose {rise:.1f} m)'
    if back is not None:
        txt += f', respawned after {back[0] - T_FAULT:.1f} s'
    txt += f', DP holding again after {hold[0] - T_FAULT:.1f} s' if hold else ', DP not back'
    return ok, txt


def _thruster_cases():
    out = []
    for n in range(1, 7):
        for kind, spec, what in (
            ('dead', f'thruster_dead:{n}@{T_FAULT:g}', 'dead'),
            ('stuck', f'thruster_stuck:{n}=0.5@{T_FAULT:g}', 'stuck at +50 %'),
            ('half', f'thruster_efficiency:{n}=0.5@{T_FAULT:g}', 'at half efficiency'),
        ):
            out.append(
                Case(
                    f'thruster{n}-{kind}',
                    f'thruster {n} {what}, flagged on thrusters/health',
                    ['--faults', spec, '--thruster-health'],
                    ne_limit=NE_LIMIT_DEAD_FLAGGED_M if kind == 'dead' else NE_LIMIT_M,
                    note='re-allocation over the thrusters left; fault heading if needed (the '
                    'least-residual heading when none holds exactly)',
                )
            )
    return out


def _f(spec):
    return ['--faults', spec]


def _cases():
    T = T_FAULT
    cases = _thruster_cases()
    cases += [
        Case(
            'usbl-lost-60s',
            'USBL lost for 60 s',
            ['--faults', f'usbl_lost@{T:g}+60'],
            checks=[check_recovery_jump, check_estimate(limit=3.0, settle_s=10.0)],
            note='dead reckoning on DVL + compass, sigma grows; EKF diagnostics WARN after 5 s '
            'without a fix',
            window=(T, T + 60.0),
        ),
        Case(
            'usbl-multipath-5m',
            '10 s burst of multipath fixes 5 m off',
            ['--faults', f'usbl_multipath=5@{T:g}+10'],
            checks=[check_estimate(), check_alarm],
            note='ghost fixes locked out (not consistent with the dead reckoning); position alarm '
            'on /diagnostics and dp/state; DP holds on dead reckoning',
            window=(T, T + 10.0),
        ),
        Case(
            'usbl-spoof-30m',
            'USBL spoof: fixes 30 m off at 50 Hz for 10 s between the genuine ones',
            ['--faults', f'usbl_spoof=30@{T:g}+10'],
            checks=[check_estimate(), check_alarm],
            note='spoofed fixes gated; every genuine fix ends the lock-out; position alarm',
            window=(T, T + 10.0),
        ),
        Case(
            'dvl-lost-30s',
            'DVL lost for 30 s',
            _f(f'dvl_lost@{T:g}+30'),
            window=(T, T + 30.0),
            note='USBL-only position, velocity from the kinematic model; the adaptive law '
            "holds its estimates while the odometry's velocity sigma is above 0.05 m/s",
        ),
        Case(
            'compass-step-20deg',
            'compass steps by 20 deg',
            _f(f'compass_step=20@{T:g}'),
            note='the step is gated, then accepted after 10 readings: the compass is the only '
            'heading reference, so the true heading ends up off by the step',
        ),
        Case(
            'depth-stuck',
            'depth sensor stuck',
            _f(f'depth_stuck@{T:g}'),
            note='50 identical readings: rejected as stuck, diagnostics WARN; depth from the USBL',
        ),
        Case(
            'usbl-clock-2s-late',
            'USBL clock 2 s behind',
            _f(f'clock_offset:usbl=-2@{T:g}'),
            note='late fixes re-filtered from the 3 s replay buffer',
        ),
        Case(
            'usbl-clock-2s-ahead',
            'USBL clock 2 s ahead',
            _f(f'clock_offset:usbl=2@{T:g}'),
            note='fixes stamped ahead of the clock dropped with a logged reason: dead reckoning',
        ),
        Case(
            'dvl-clock-2s-late',
            'DVL clock 2 s behind',
            _f(f'clock_offset:dvl=-2@{T:g}'),
            note='late DVL samples re-filtered from the replay buffer',
        ),
        Case(
            'sensor-loss-10pct',
            '10 % loss on every sensor topic',
            _f('transport_loss=10@0'),
            note='the filter fuses what arrives',
        ),
    ]
    for node in ('ekf', 'dp_controller', 'thrust_allocator'):
        cases.append(
            Case(
                f'kill-{node}',
                f'kill -9 of the {node} process (--multiprocess, --on-node-loss hold)',
                [
                    '--multiprocess',
                    '--speed',
                    '2',
                    '--kill',
                    f'{node}@{T:g}',
                    '--on-node-loss',
                    'hold',
                ],  # fmt: skip
                ne_limit=NE_LIMIT_M,
                checks=[check_kill],
                note='thrusters gate and DP off at once, respawn with backoff, dp/hold when back',
            )
        )
    return {c.name: c for c in cases}


CASES = _cases()


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap)
    ap.add_argument('--out', default=os.path.join(RESULTS, 'runs', 'faults'), help='run directory')
    ap.add_argument('--jobs', type=int, default=2, help='parallel runs (the kill cases run alone)')
    cli.add_duration(ap, 300.0, help='simulated seconds per case')
    ap.add_argument('--only', nargs='*', choices=sorted(CASES), help='cases to run')
    ap.add_argument('--tables-only', action='store_true', help='no runs: tables and figures')
    ap.add_argument('--md', default=os.path.join(RESULTS, 'faults.md'), help='table file')
    cli.add_engine(ap)
    ap.add_argument(
        '--domain0',
        type=int,
        default=120,
        help='ROS_DOMAIN_IDs from here (the kill cases from 90 above): apart for parallel runs',
    )
    return ap.parse_args(argv)


def result(case: Case, outdir: str, rc) -> dict:
    pth = runs.paths(outdir, case.name)
    row = dict(case=case.name, what=case.what, returncode=rc)
    rep = runs.load_report(pth['report'])
    tr = runs.load_trace(pth['trace'])
    for k in ('ne_mean_m', 'ne_max_m', 'heading_rms_deg', 'down_rms_m'):
        row[k] = None if rep is None else rep.get(k)
    resp = []
    ok = rep is not None and tr is not None and rc in (0, None)
    if rep is None or tr is None:
        resp.append('no report' if rep is None else 'no trace')
    else:
        vals = [row['ne_mean_m'], row['ne_max_m'], row['heading_rms_deg']]
        if any(v is None or not math.isfinite(v) for v in vals):
            ok = False
            resp.append('non-finite metrics')
        elif row['ne_max_m'] > DIVERGED_NE_M:
            ok = False
            resp.append(f'diverged ({row["ne_max_m"]:.1f} m)')
        elif row['ne_max_m'] > NE_MAX_LIMIT_M:
            ok = False
            resp.append(f'ne_max {row["ne_max_m"]:.2f} m > {NE_MAX_LIMIT_M} m')
        if row['down_rms_m'] is not None and row['down_rms_m'] > DOWN_RMS_LIMIT_M:
            ok = False
            resp.append(f'depth rms {row["down_rms_m"]:.2f} m > {DOWN_RMS_LIMIT_M} m')
        if row['ne_mean_m'] is not None and row['ne_mean_m'] > case.ne_limit:
            ok = False
            resp.append(f'ne_mean {row["ne_mean_m"]:.3f} m > {case.ne_limit} m')
        for chk in case.checks:
            c_ok, txt = chk(rep, tr, row, case)
            ok = ok and c_ok
            resp.append(txt if c_ok else f'FAILED: {txt}')
        if not case.checks:
            resp.append(f'N-E mean {row["ne_mean_m"]:.3f} m (limit {case.ne_limit} m)')
    if case.note:
        resp.insert(0, case.note)
    row['ne_limit_m'] = case.ne_limit
    row['lockstep_timeouts'] = runs.lockstep_timeouts(pth['log'])
    row['engine'] = runs.logged_engine(pth['log'])
    row['survived'] = bool(ok)
    row['response'] = '; '.join(resp)
    return row


def write_md(rows, path, duration):
    ok = sum(r['survived'] for r in rows)
    lines = [
        '# Faults with a defined response',
        '',
        f'`scripts/faults.py`: every case a `scripts/launch.py` run of {duration:g} sim-s, station '
        f'keeping, `--noise field`, the fault from t = {T_FAULT:g} s (DP engaged at 5 s); metrics '
        'from 25 s, so the transient of the fault is in them. **'
        f'{ok} of {len(rows)} survived.**',
        '',
        engines_line(rows),
        '',
        '| case | fault | ne_mean (m) | ne_max (m) | heading rms (deg) | survived | response |',
        '|---|---|---|---|---|---|---|',
    ]

    def f(x, n=3):
        return '-' if x is None else f'{x:.{n}f}'

    for r in rows:
        lines.append(
            f'| {r["case"]} | {r["what"]} | {f(r["ne_mean_m"])} | {f(r["ne_max_m"], 2)} | '
            f'{f(r["heading_rms_deg"], 2)} | {"yes" if r["survived"] else "**no**"} | '
            f'{r["response"]} |'
        )
    lines += ['', '![faults](faults_footprints.png)', '']
    with open(path, 'w') as fh:
        fh.write('\n'.join(lines))


def plot(rows, outdir, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = len(rows)
    cols = 4
    nr = (n + cols - 1) // cols
    fig, axes = plt.subplots(nr, cols, figsize=(4.0 * cols, 2.4 * nr), squeeze=False)
    for ax, r in zip(axes.flat, rows):
        tr = runs.load_trace(runs.paths(outdir, r['case'])['trace'])
        if tr is None:
            ax.set_title(f'{r["case"]}: no run', fontsize=7)
            ax.axis('off')
            continue
        t = tr['t']
        m = np.isfinite(tr['sp_n'])
        ne = np.full_like(t, np.nan)
        ne[m] = np.hypot(tr['n'][m] - tr['sp_n'][m], tr['e'][m] - tr['sp_e'][m])
        ax.plot(t, ne, lw=0.6, label='N-E error (truth)')
        if 'est_n' in tr:
            ax.plot(t, np.hypot(tr['est_n'] - tr['n'], tr['est_e'] - tr['e']), lw=0.5,
                    label='estimate - truth')  # fmt: skip
        ax.axvline(T_FAULT, color='r', lw=0.5, ls=':')
        ax.set_ylim(0, max(0.3, min(5.0, float(np.nanmax(ne)) * 1.1 if np.any(m) else 1.0)))
        ax.set_title(f'{r["case"]} ({"ok" if r["survived"] else "FAILED"})', fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[n:]:
        ax.axis('off')
    axes[0, 0].legend(fontsize=5)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)


def main(argv=None) -> int:
    a = parse_args(argv)
    names = a.only or list(CASES)
    cases = [CASES[n] for n in names]
    rcs = {}
    common = ['--noise', 'field', '--duration', f'{a.duration:g}', '--quiet']
    batch = engines.engine_batch(a.engine, [(c.name, common + c.args) for c in cases], 'faults')
    if not a.tables_only:
        sim = [(n, ['--speed', '0'] + args, e) for n, args, e in batch if '--kill' not in args]
        kill = [b for b in batch if '--kill' in b[1]]
        timeout = 20.0 * a.duration
        rcs.update(
            runs.execute(sim, a.jobs, a.out, 'faults', domain_base=a.domain0, timeout_s=timeout)
        )
        rcs.update(
            runs.execute(kill, 1, a.out, 'faults', domain_base=a.domain0 + 90, timeout_s=timeout)
        )
    rows = [result(c, a.out, rcs.get(c.name, 0)) for c in cases]
    for r in rows:
        print(f'{r["case"]:<24} survived={r["survived"]!s:<5} {r["response"]}', flush=True)
    if a.json:
        with open(a.json, 'w') as f:
            json.dump({'cases': rows, 'duration_s': a.duration, 't_fault_s': T_FAULT}, f, indent=1)
    if not a.only:
        write_md(rows, a.md, a.duration)
        plot(rows, a.out, os.path.join(os.path.dirname(a.md), 'faults_footprints.png'))
    return 0 if all(r['survived'] for r in rows) else 1


if __name__ == '__main__':
    raise SystemExit(main())
