#!/usr/bin/env python3
"""Robustness matrix: station keeping with the default controller on simulated vehicles that
differ from the nominal vehicle file, on both plants, run as a user would.

Every case is a launcher subprocess (rov_bringup.runs) (the station-keeping scenario, ``--noise
field``, ``--speed 0 --quiet``, its own ROS_DOMAIN_ID; headless, the twin equal to the graph,
unless ``--engine graph``) with a parameter file for the SIMULATOR
only: its own vehicle file (``sim.vehicle_file``, written next to the runs), current and tether.
The controller, the EKF and the allocator stay on the nominal vehicle file and default gains. The
variations: mass and added mass +-40 %, damping -40 % and +60 %, +5 kg net weight with the CG
3 cm forward, currents of 0.1-0.4 m/s from several directions and one that turns slowly, a
tether force of 20 and 60 N. On the paper's 4-DOF plant a current velocity becomes the force
that loads the simulated vehicle at rest (D_l v + D_n |v| v, surge damping for North, sway for
East) and a tether is a constant NED force added to it (that plant has no tether point and no
CG). The 6-DOF matrix also runs the nominal vehicle with the paper's 15-parameter law
and the field-trial gains, the previous default (``paper-law``, for comparison: not part of the
pass criteria).

    scripts/robustness.py [--json FILE] [--out DIR] [--jobs N] [--duration S] [--only CASE ...]
                          [--plant NAME ...] [--tables-only] [--engine headless|graph]

Writes the JSON ({"cases": [...]}), docs/results/robustness.md and
docs/results/robustness_footprints.png (DP footprint and heading error of every case), and
docs/results/extended_vs_paper_6dof.png (heading and depth error over time on the 6-DOF plant,
the paper's law against the extended one).
"""

import json
import math
import os
import sys

import cli_common as cli
import numpy as np

from rov_bringup import engines
from rov_bringup import runs as rr
from rov_bringup.campaigns.variations import CASES, ONLY_ON, case_params
from rov_bringup.results import engines_line

ROOT = cli.ROOT
RESULTS = cli.RESULTS
PLANTS = ('6dof', 'paper4dof')
#: pass criteria of the matrix (issue 13)
LIMITS = dict(ne_mean_m=0.10, heading_rms_deg=2.5, down_rms_m=0.10, thrust_saturation_fraction=0.05)
#: a run whose N-E error ever exceeds this (or that produced no report) diverged
DIVERGED_NE_M = 5.0


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap, default=os.path.join(RESULTS, 'robustness.json'))
    cli.add_out(ap, os.path.join(RESULTS, 'runs', 'robustness'), 'directory of the runs')
    cli.add_jobs(ap, 2)
    cli.add_duration(ap, 300.0)
    ap.add_argument('--only', nargs='*', metavar='CASE', default=None, help='cases to run')
    ap.add_argument('--plant', nargs='*', choices=PLANTS, default=list(PLANTS))
    ap.add_argument('--tables-only', action='store_true', help='no runs: tables and figures')
    cli.add_engine(ap)
    a = ap.parse_args(argv)
    if a.only:
        bad = [c for c in a.only if c not in CASES]
        if bad:
            ap.error(f'unknown cases {bad}; known: {list(CASES)}')
    if a.jobs < 1:
        ap.error('--jobs must be >= 1')
    return a


def todo(a):
    cases = a.only or list(CASES)
    return [(p, c) for p in a.plant for c in cases if p in ONLY_ON.get(c, PLANTS)]


def _rid(plant, case):
    return f'{plant}_{case}'


def execute(runs, a):
    os.makedirs(a.out, exist_ok=True)
    common = ['--noise', 'field', '--duration', str(a.duration), '--speed', '0', '--quiet']
    batch = [
        (_rid(p, c), ['--plant', p] + common + ['--params', case_params(p, c, a.out)])
        for p, c in runs
    ]
    rr.execute(engines.engine_batch(a.engine, batch, 'robustness'), a.jobs, a.out, 'robustness')


load_trace = rr.load_trace


def result(plant, case, outdir):
    rid = _rid(plant, case)
    row = dict(plant=plant, case=case, what=CASES[case][0])
    keys = ('ne_mean_m', 'ne_max_m', 'down_rms_m', 'heading_rms_deg', 'thrust_saturation_fraction')
    rep = rr.load_report(rr.paths(outdir, rid)['report'])
    for k in keys:
        row[k] = None if rep is None else rep.get(k)
    vals = [row[k] for k in keys]
    row['diverged'] = bool(
        rep is None
        or any(x is None or not math.isfinite(x) for x in vals)
        or row['ne_max_m'] > DIVERGED_NE_M
    )
    row['engine'] = rr.logged_engine(rr.paths(outdir, rid)['log'])
    row['comparison'] = case == 'paper-law'
    row['pass'] = (not row['diverged']) and all(
        row[k] is not None and row[k] <= lim for k, lim in LIMITS.items()
    )
    return row


def write_md(rows, path, duration):
    lines = [
        '# Robustness matrix (issue 13)',
        '',
        'Measured by `scripts/robustness.py` (each case a `scripts/launch.py` run of the '
        f'station-keeping scenario, {duration:g} s, `field` noise, EKF in the loop, DP engaged '
        "at 5 s, metrics from 25 s). Only the SIMULATOR's vehicle, current and tether change; "
        'the controller (default parameters: extended disturbance model, braking engage, g_z '
        'prior of the nominal file), the EKF and the allocator stay on the nominal vehicle '
        'file. Pass: ne_mean <= 0.10 m, heading_rms <= 2.5 deg, down_rms <= 0.10 m, saturation '
        "<= 0.05, not diverged. `paper-law` (6-DOF, nominal, the paper's 15-parameter law with "
        'the field-trial gains, no g_z prior, no braking: the previous default) is a '
        'comparison, not part of the criteria.',
        '',
        engines_line(rows),
        '',
        '| plant | case | what | ne_mean_m | ne_max_m | down_rms_m | heading_rms_deg | '
        'saturation | diverged | pass |',
        '|---|---|---|---|---|---|---|---|---|---|',
    ]

    def f(x, n=3):
        return '-' if x is None else f'{x:.{n}f}'

    for r in rows:
        ok = 'comparison' if r['comparison'] else ('yes' if r['pass'] else '**NO**')
        lines.append(
            f'| {r["plant"]} | {r["case"]} | {r["what"]} | {f(r["ne_mean_m"])} | '
            f'{f(r["ne_max_m"])} | {f(r["down_rms_m"])} | {f(r["heading_rms_deg"], 2)} | '
            f'{f(r["thrust_saturation_fraction"])} | {"yes" if r["diverged"] else "no"} | {ok} |'
        )
    crit = [r for r in rows if not r['comparison']]
    npass = sum(r['pass'] for r in crit)
    lines += ['', f'{npass} of {len(crit)} cases pass.', '']
    worst = {
        k: max((r[k] for r in crit if r[k] is not None), default=None)
        for k in ('ne_mean_m', 'heading_rms_deg', 'down_rms_m', 'thrust_saturation_fraction')
    }
    lines.append(
        'Worst case over the matrix: ' + ', '.join(f'{k} {f(v)}' for k, v in worst.items()) + '.'
    )
    lines += [
        '',
        '![footprints](robustness_footprints.png)',
        '',
        '![paper law against the extended law on the 6-DOF plant](extended_vs_paper_6dof.png)',
        '',
    ]
    with open(path, 'w') as fh:
        fh.write('\n'.join(lines))


def _errors(tr):
    t = tr['t']
    sel = np.isfinite(tr['sp_n']) & (t >= tr['metrics_from_s'][0] - 20.0)
    t = t[sel]
    dn = tr['n'][sel] - tr['sp_n'][sel]
    de = tr['e'][sel] - tr['sp_e'][sel]
    dd = tr['d'][sel] - tr['sp_d'][sel]
    dpsi = np.degrees((tr['psi'][sel] - tr['sp_psi'][sel] + np.pi) % (2 * np.pi) - np.pi)
    return t, dn, de, dd, dpsi, tr['metrics_from_s'][0]


def plot_footprints(rows, outdir, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r['case'] for r in rows))
    plants = [p for p in PLANTS if any(r['plant'] == p for r in rows)]
    fig, axes = plt.subplots(
        len(cases),
        2 * len(plants),
        figsize=(4.2 * len(plants) * 2, 2.6 * len(cases)),
        squeeze=False,
    )
    for i, case in enumerate(cases):
        for j, plant in enumerate(plants):
            axf, axh = axes[i, 2 * j], axes[i, 2 * j + 1]
            tr = load_trace(os.path.join(outdir, _rid(plant, case) + '.csv'))
            if tr is None:
                axf.set_title(f'{plant} {case}: no run', fontsize=8)
                axf.axis('off')
                axh.axis('off')
                continue
            t, dn, de, dd, dpsi, t0 = _errors(tr)
            m = t >= t0
            axf.plot(de[m], dn[m], lw=0.5)
            axf.plot(0, 0, 'k+')
            lim = max(0.3, float(np.nanmax(np.abs(np.r_[dn[m], de[m]]))) * 1.1)
            axf.set_xlim(-lim, lim)
            axf.set_ylim(-lim, lim)
            axf.set_aspect('equal')
            r = next(x for x in rows if x['plant'] == plant and x['case'] == case)
            axf.set_title(
                f'{plant} {case}\nN-E mean {r["ne_mean_m"]:.3f} m'
                if r['ne_mean_m'] is not None
                else f'{plant} {case}',
                fontsize=8,
            )
            axf.tick_params(labelsize=6)
            axf.set_xlabel('E (m)', fontsize=6)
            axf.set_ylabel('N (m)', fontsize=6)
            axh.plot(t, dpsi, lw=0.6)
            axh.axvline(t0, color='grey', lw=0.5, ls=':')
            axh.axhline(0, color='k', lw=0.4)
            hr = r['heading_rms_deg']
            axh.set_title(
                f'heading error (deg), rms {hr:.2f}' if hr is not None else 'heading error',
                fontsize=8,
            )
            axh.tick_params(labelsize=6)
            axh.set_xlabel('t (s)', fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=70)
    plt.close(fig)


def plot_comparison(outdir, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for case, label in (
        ('paper-law', "paper's law, field-trial gains (previous default)"),
        ('nominal', 'extended law, new defaults'),
    ):
        tr = load_trace(os.path.join(outdir, _rid('6dof', case) + '.csv'))
        if tr is None:
            continue
        t, dn, de, dd, dpsi, t0 = _errors(tr)
        ax[0].plot(t, dpsi, lw=0.7, label=label)
        ax[1].plot(t, dd, lw=0.7, label=label)
    for a_ in ax:
        a_.axhline(0, color='k', lw=0.4)
        a_.axvline(25.0, color='grey', lw=0.5, ls=':')
        a_.legend(fontsize=8)
        a_.grid(alpha=0.3)
    ax[0].set_ylabel('heading error (deg)')
    ax[1].set_ylabel('depth error (m, down +)')
    ax[1].set_xlabel('t (s); DP engaged at 5 s, metrics from 25 s (dotted)')
    ax[0].set_title('6-DOF plant, nominal vehicle, field noise, EKF: paper law vs extended law')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    a = parse_args(argv)
    runs = todo(a)
    if not a.tables_only:
        execute(runs, a)
    all_runs = [(p, c) for p in PLANTS for c in CASES if p in ONLY_ON.get(c, PLANTS)]
    rows = [
        result(p, c, a.out)
        for p, c in all_runs
        if os.path.exists(os.path.join(a.out, _rid(p, c) + '.json')) or (p, c) in runs
    ]
    os.makedirs(os.path.dirname(os.path.abspath(a.json)), exist_ok=True)
    with open(a.json, 'w') as f:
        json.dump({'cases': rows, 'limits': LIMITS, 'duration_s': a.duration}, f, indent=1)
    write_md(rows, os.path.join(RESULTS, 'robustness.md'), a.duration)
    plot_footprints(rows, a.out, os.path.join(RESULTS, 'robustness_footprints.png'))
    plot_comparison(a.out, os.path.join(RESULTS, 'extended_vs_paper_6dof.png'))
    crit = [r for r in rows if not r['comparison']]
    for r in rows:
        print(
            f'{r["plant"]:9s} {r["case"]:20s} ne {r["ne_mean_m"]} hdg {r["heading_rms_deg"]} '
            f'down {r["down_rms_m"]} sat {r["thrust_saturation_fraction"]} '
            f'{"PASS" if r["pass"] else "fail"}'
        )
    return 0 if all(r['pass'] for r in crit) else 1


if __name__ == '__main__':
    sys.exit(main())
