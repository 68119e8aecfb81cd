#!/usr/bin/env python3
"""Reproduce the paper's simulations and field comparisons.

Each run is the launcher's `--speed 0 --quiet --report R --trace T` in its own subprocess
(rov_bringup.runs, own ROS_DOMAIN_ID), on simulated time in lockstep: headless by default (the
cores without rclpy, equal to the graph: docs/results/twin.md), on the ROS graph with
`--engine graph`. Results (JSON reports and CSV traces) go to --out (default docs/results/runs),
tables and figures to docs/results/.
"""

import math
import os
import sys
import tempfile

import cli_common as cli
import numpy as np

from rov_bringup import engines
from rov_bringup import runs as rr
from rov_bringup.mission import APPENDIX_A_PSI, GAINS, NOMINAL_PSI
from rov_bringup.results import log_rows
from rov_dp_controller.laws import law_names

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, 'docs', 'results')
CFG = os.path.join(ROOT, 'ros2_ws', 'src', 'rov_dp_controller', 'config')
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
CONTROLLERS = law_names()
PAPER_GAIN_FILES = {
    'disturbance-adaptive': 'gains_paper_4_3_1.yaml',
    'integral-backstepping': 'gains_paper_4_3_2.yaml',
}
NORTH_IDX = {'m11': 0, 'X_u': 4, 'X_|u|u': 8, 'tau_cN': 13}
TRUE_NORTH = {k: APPENDIX_A_PSI[i] for k, i in NORTH_IDX.items()}
SEC43 = ('adaptive-backstepping', 'disturbance-adaptive', 'integral-backstepping')


def _param_file(params: dict) -> str:
    import yaml

    f = tempfile.NamedTemporaryFile('w', prefix='repro_', suffix='.yaml', delete=False)
    yaml.safe_dump({'/**/dp_controller': {'ros__parameters': params}}, f)
    f.close()
    return f.name


#: field-1 integral-backstepping variant: K_I at this fraction of the Routh-Hurwitz limit
ROUTH_FRACTION = 0.2


def routh_ki(fraction=ROUTH_FRACTION):
    """K_I per DOF for eq. 44 with the field gains (mission.GAINS['field'], those of the
    field-1 scenario) and the Appendix A mass and linear damping: `fraction` of the
    Routh-Hurwitz limit (rov_dp_controller.laws.integral_backstepping.routh_hurwitz_ki_limit)."""
    from rov_dp_controller.laws.integral_backstepping import routh_hurwitz_ki_limit

    p = GAINS['field']  # the scenario's gains (the controller's defaults differ in heave)
    lim = routh_hurwitz_ki_limit(NOMINAL_PSI[0:4], NOMINAL_PSI[4:8], p['K1'], p['K2'])
    return [round(fraction * float(v), 3) for v in lim]


#: field-1 variants: two fairer set-ups and two that locate the disturbance-adaptive failure
#: (run id, controller, dp_controller parameters or 'routh', what)
FIELD1_VARIANTS = (
    (
        'field-1-zero-prior_disturbance-adaptive',
        'disturbance-adaptive',
        {},
        'from the same zero prior as the proposed law (no model feedforward)',
    ),
    (
        'field-1-routh_integral-backstepping',
        'integral-backstepping',
        'routh',
        f'K_I at {ROUTH_FRACTION:g} of the Routh-Hurwitz limit for the field gains',
    ),
    (
        'field-1-nominal-mass_disturbance-adaptive',
        'disturbance-adaptive',
        {'psi_hat_initial': NOMINAL_PSI[:4] + [0.0] * 11},
        'nominal masses only as the prior',
    ),
    (
        'field-1-nominal-damping_disturbance-adaptive',
        'disturbance-adaptive',
        {'psi_hat_initial': [0.0] * 4 + NOMINAL_PSI[4:12] + [0.0] * 3},
        'nominal damping only as the prior',
    ),
)


def runs():
    """(run id, scenario, controller, extra --params files, duration)."""
    out = []
    for ctl in CONTROLLERS:
        files = [os.path.join(CFG, PAPER_GAIN_FILES[ctl])] if ctl in PAPER_GAIN_FILES else []
        out.append((f'paper-4.1_{ctl}', 'paper-4.1', ctl, files, 300.0))
    # the same three Sec. 4.3 laws when every one starts from the nominal model (Psi_hat(0) =
    # Appendix A for M, D_l, D_n; the fixed-model laws use it as their feedforward)
    nominal = _param_file({'psi_hat_initial': NOMINAL_PSI})
    for ctl in SEC43:
        files = [os.path.join(CFG, PAPER_GAIN_FILES[ctl])] if ctl in PAPER_GAIN_FILES else []
        out.append((f'paper-4.1-nominal_{ctl}', 'paper-4.1', ctl, files + [nominal], 300.0))
    out.append(
        ('paper-4.2-pe_adaptive-backstepping', 'paper-4.2-pe', 'adaptive-backstepping', [], 900.0)
    )
    # the paper's gradient law alone (no composite term), for comparison
    out.append(
        (
            'paper-4.2-pe-gradient_adaptive-backstepping',
            'paper-4.2-pe',
            'adaptive-backstepping',
            [_param_file({'composite_gain': 0.0})],
            900.0,
        )
    )
    for ctl in CONTROLLERS:
        files = [os.path.join(CFG, PAPER_GAIN_FILES[ctl])] if ctl in PAPER_GAIN_FILES else []
        # disturbance-adaptive needs the nominal model of 4.3.1; keep the field K1/K2/Gamma mask
        if ctl == 'disturbance-adaptive':
            files = [_param_file({'controller': ctl, 'psi_hat_initial': NOMINAL_PSI})]
        elif ctl == 'integral-backstepping':
            files = []
        out.append((f'field-1_{ctl}', 'field-1', ctl, files, 300.0))
    for rid, ctl, params, _ in FIELD1_VARIANTS:
        files = (
            [_param_file({'K_I': routh_ki()} if params == 'routh' else params)] if params else []
        )
        out.append((rid, 'field-1', ctl, files, 300.0))
    out.append(('field-2_adaptive-backstepping', 'field-2', 'adaptive-backstepping', [], 200.0))
    out.append(
        (
            'field-3-pe_projection',
            'field-3-pe',
            'adaptive-backstepping',
            [_param_file({'projection': True})],
            300.0,
        )
    )
    out.append(
        (
            'field-3-pe_no-projection',
            'field-3-pe',
            'adaptive-backstepping',
            [_param_file({'projection': False})],
            300.0,
        )
    )
    out.append(
        (
            'saturation_anti-windup',
            'saturation',
            'adaptive-backstepping',
            [_param_file({'anti_windup': True})],
            180.0,
        )
    )
    out.append(
        (
            'saturation_no-anti-windup',
            'saturation',
            'adaptive-backstepping',
            [_param_file({'anti_windup': False, 'projection': False})],
            180.0,
        )
    )
    return out


def execute(todo, outdir, jobs, engine='graph'):
    """Every run of ``todo`` (rov_bringup.runs.execute) -> {run id: exit code}."""
    batch = []
    for rid, sc, ctl, files, dur in todo:
        args = ['--scenario', sc, '--controller', ctl, '--speed', '0', '--duration', str(dur)]
        batch.append((rid, args + ['--quiet'] + [x for f in files for x in ('--params', f)]))
    batch = engines.engine_batch(engine, batch, 'reproduce')
    return rr.execute(batch, jobs, outdir, 'reproduce', rr.DOMAIN_BASE, rr.DOMAIN_SPAN)


def write_log_summary(outdir, ids, rcs) -> list:
    """docs/results/logs.md: per run its exit status and the [ERROR] / [WARN] lines of its
    log (rov_bringup.results.log_rows). -> the ids of the runs that failed or logged an error."""
    rows, bad = log_rows(outdir, ids, rcs)
    text = [
        '# The logs of the reproduce runs',
        '',
        "Generated by `./scripts/reproduce`: each run's exit status (`earlier`: not run by the "
        'last invocation, `--only`: the log of the run before), its lines with `[ERROR]`, '
        '`using default` or a traceback, and its `[WARN]` lines (rejected sensor samples, '
        'lockstep waits; counted, not failures). A run on the headless twin logs no node lines: '
        "its WARN lines are the graph's only (`--engine graph`).",
        '',
        '| run | exit | engine | error lines | WARN lines | first error line |',
        '|---|---|---|---|---|---|',
        *rows,
        '',
    ]
    with open(os.path.join(RESULTS, 'logs.md'), 'w') as f:
        f.write('\n'.join(text))
    return bad


def load(outdir, rid):
    p = rr.paths(outdir, rid)
    rep = rr.load_report(p['report'])
    return (None, None) if rep is None else (rep, rr.load_trace(p['trace']))


def _psi_col(trace, name):
    """The trace column of the North parameter `name` (trace columns are psi_<PSI_LABELS>)."""
    return [h for h in trace if h.startswith('psi_')][NORTH_IDX[name]]


def fmt(x, n=3):
    return '-' if x is None else f'{x:.{n}f}'


def write_tables(outdir):
    lines = [
        '# Table 1: paper-4.1 (full state feedback, no noise), error against the reference',
        '',
        'Generated by `./scripts/reproduce`. l2 = sqrt(int e^2 dt), IAE = int |e| dt over '
        'the 300 s run (m, rad), e = eta - eta_d (reference-model output).',
        '',
    ]
    for prefix, title in (
        (
            'paper-4.1',
            'Same prior for every law: Psi_hat(0) = 0 (nothing known about the '
            'vehicle; the paper\'s "arbitrary initial conditions")',
        ),
        (
            'paper-4.1-nominal',
            'Same prior for the three Sec. 4.3 laws: the nominal Appendix A '
            'model (here exactly the plant), g_z and the current unknown',
        ),
    ):
        lines += [
            f'## {title}',
            '',
            '| controller | l2 N | l2 E | l2 D | l2 psi | IAE N | IAE E | IAE D | IAE psi | '
            'IAE N+E+D |',
            '|---|---|---|---|---|---|---|---|---|---|',
        ]
        sums = {}
        for ctl in CONTROLLERS if prefix == 'paper-4.1' else SEC43:
            rep, _ = load(outdir, f'{prefix}_{ctl}')
            if not rep or rep.get('l2') is None:
                lines.append(f'| {ctl} | (no result) |||||||||')
                continue
            sm = sum(rep['iae'][:3])
            sums[ctl] = sm
            lines.append(
                f'| {ctl} | '
                + ' | '.join(fmt(x) for x in rep['l2'])
                + ' | '
                + ' | '.join(fmt(x) for x in rep['iae'])
                + f' | {sm:.3f} |'
            )
        if set(SEC43) <= set(sums):
            a = sums['adaptive-backstepping']
            ok = a < sums['disturbance-adaptive'] and a < sums['integral-backstepping']
            lines += [
                '',
                f'Paper ordering (proposed < disturbance-only and < integral '
                f'augmentation, sum of IAE over N, E, D): **{"holds" if ok else "does NOT hold"}'
                f'** ({a:.3f} vs {sums["disturbance-adaptive"]:.3f} and '
                f'{sums["integral-backstepping"]:.3f}).',
            ]
        lines.append('')
    lines += [
        'With the exact model as prior, parameter adaptation has nothing to learn in this '
        'scenario (the paper: "the effects of the parameter adaptation are close to '
        'negligible"), so the proposed law and the disturbance-only law are expected to tie; '
        'with no prior, only the proposed law learns the mass and damping it needs.'
    ]
    with open(os.path.join(RESULTS, 'table1.md'), 'w') as f:
        f.write('\n'.join(lines) + '\n')

    lines = [
        '# Table 2: field-1 station keeping (field noise, EKF, same seed)',
        '',
        'Mean and standard deviation of the N-E distance to the target from engage + 20 s to '
        '300 s (ground truth). Paper (field): proposed 0.114 / 0.07 m, PD 0.38 / 0.23 m.',
        '',
        '| controller | mean (m) | std (m) | max (m) | thrust saturation fraction |',
        '|---|---|---|---|---|',
    ]
    means = {}
    for ctl in CONTROLLERS:
        rep, _ = load(outdir, f'field-1_{ctl}')
        if not rep:
            lines.append(f'| {ctl} | (no result) | | | |')
            continue
        means[ctl] = rep['ne_mean_m']
        lines.append(
            f'| {ctl} | {fmt(rep["ne_mean_m"])} | {fmt(rep["ne_std_m"])} | '
            f'{fmt(rep["ne_max_m"])} | {fmt(rep["thrust_saturation_fraction"])} |'
        )
    if 'adaptive-backstepping' in means and 'pd-bias' in means:
        a, p = means['adaptive-backstepping'], means['pd-bias']
        lines += [
            '',
            f'adaptive-backstepping {a:.3f} m (target <= 0.06 m: '
            f'{"met" if a <= 0.06 else "MISSED"}); ratio to pd-bias {a / p:.3f} '
            f'(target <= 1/3: {"met" if a <= p / 3 else "MISSED"}).',
        ]
    lines += [
        '',
        '## Variants',
        '',
        'The table above runs every law with the field-trial gains; disturbance-adaptive '
        'starts from the nominal model (Sec. 4.3.1) and integral-backstepping uses Sec. '
        "4.3.2's K_I. With the field K1/K2 that K_I fails Routh-Hurwitz in every DOF "
        f'(see `routh_ki` in scripts/reproduce.py; K_I used below: {routh_ki()}), and the '
        'nominal model as feedforward, fed with the EKF estimates, is too much for the soft '
        'field gains: the damping part (cancelling the physical damping with the estimated '
        'velocity) loses N-E, the mass part loses the heading. The same seed:',
        '',
        '| run | set-up | mean (m) | std (m) | max (m) | heading RMS (deg) | thrust '
        'saturation fraction |',
        '|---|---|---|---|---|---|---|',
    ]
    for rid, _ctl, _, what in FIELD1_VARIANTS:
        rep, _ = load(outdir, rid)
        if not rep:
            lines.append(f'| {rid} | {what} | (no result) | | | | |')
            continue
        lines.append(
            f'| {rid} | {what} | {fmt(rep["ne_mean_m"])} | {fmt(rep["ne_std_m"])} | '
            f'{fmt(rep["ne_max_m"])} | {fmt(rep["heading_rms_deg"], 1)} | '
            f'{fmt(rep["thrust_saturation_fraction"])} |'
        )
    lines += [
        '',
        'From a zero prior, station keeping gives the parameter estimates no excitation, so '
        'the proposed law and the disturbance-only law nearly coincide here; the proposed '
        "law's advantage is in the manoeuvres (table1.md) and in learning the model "
        '(pe.md).',
    ]
    with open(os.path.join(RESULTS, 'table2.md'), 'w') as f:
        f.write('\n'.join(lines) + '\n')

    lines = ['# Parameter estimation (PE) results', '']
    for rid, title in (
        (
            'paper-4.2-pe_adaptive-backstepping',
            'the scenario default: eq. 16 plus '
            'the composite prediction-error term (composite_gain 5)',
        ),
        (
            'paper-4.2-pe-gradient_adaptive-backstepping',
            "the paper's gradient law 16 alone (composite_gain 0)",
        ),
    ):
        rep, tr = load(outdir, rid)
        lines += [
            f'## paper-4.2-pe, {title}',
            '',
            '900 s, 50 Hz control (the field-1 rate), '
            'implicit discretization of eq. 16; `psi_hat` at the end of the run.',
            '',
            '| parameter | truth | final estimate | error % | within 2 % |',
            '|---|---|---|---|---|',
        ]
        if rep and rep.get('psi_hat'):
            for k, v in TRUE_NORTH.items():
                e = rep['psi_hat'][NORTH_IDX[k]]
                err = 100.0 * (e - v) / v
                lines.append(
                    f'| {k} | {v:g} | {e:.1f} | {err:+.1f} | {"yes" if abs(err) <= 2 else "NO"} |'
                )
        else:
            lines.append('| (no result) | | | | |')
        lines.append('')
    lines += [
        '',
        '## field-3-pe: field PE signal with noise, with and without projection',
        '',
        '| run | final m11 | final X_u | final X_|u|u | final tau_cN | min mass estimate | '
        'min damping estimate | mass/damping out of bounds | IAE N+E+D |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    iaes = {}
    for rid in ('field-3-pe_projection', 'field-3-pe_no-projection'):
        rep, _ = load(outdir, rid)
        if not rep or not rep.get('psi_hat'):
            lines.append(f'| {rid} | (no result) ||||||||')
            continue
        h = rep['psi_hat_history']
        mn = h['min']
        from_lo = [2.0, 2.0, 2.0, 0.2, 1.0, 1.0, 1.0, 0.1, 1.0, 1.0, 1.0, 0.1]
        eps = [1.0, 1.0, 1.0, 0.1, 0.5, 0.5, 0.5, 0.05, 0.5, 0.5, 0.5, 0.05]
        # psi_hat_initial = 0 lies below the mass bounds: count only estimates below zero
        out = any(mn[i] < min(0.0, from_lo[i] - eps[i]) - 1e-9 for i in range(12))
        iaes[rid] = sum(rep['iae'][:3]) if rep.get('iae') else None
        p = rep['psi_hat']
        lines.append(
            f'| {rid} | {p[0]:.1f} | {p[4]:.1f} | {p[8]:.1f} | {p[13]:.1f} | '
            f'{min(mn[0:4]):.2f} | {min(mn[4:12]):.2f} | {"YES" if out else "no"} | '
            f'{fmt(iaes[rid])} |'
        )
    if all(iaes.get(k) for k in ('field-3-pe_projection', 'field-3-pe_no-projection')):
        r = iaes['field-3-pe_projection'] / iaes['field-3-pe_no-projection']
        lines += [
            '',
            f'Tracking (IAE N+E+D) with projection / without: {r:.3f} '
            f'(target within 10 %: {"met" if abs(r - 1) <= 0.10 else "MISSED"}).',
        ]
    lines += [
        '',
        '## saturation: current [150, 150] N from 60 to 90 s',
        '',
        '| run | N-E error at 90 s | N-E error at 120 s (30 s after the drop) | '
        'max |Psi_hat| current | min mass estimate |',
        '|---|---|---|---|---|',
    ]
    for rid in ('saturation_anti-windup', 'saturation_no-anti-windup'):
        rep, _ = load(outdir, rid)
        if not rep:
            lines.append(f'| {rid} | (no result) ||||')
            continue
        h = rep['psi_hat_history']
        cp = rep.get('checkpoints', {})
        cur = max(abs(h['max'][13]), abs(h['min'][13]), abs(h['max'][14]), abs(h['min'][14]))
        lines.append(
            f'| {rid} | {fmt(cp.get("90"))} | {fmt(cp.get("120"))} | {cur:.1f} | '
            f'{min(h["min"][0:4]):.1f} |'
        )
    with open(os.path.join(RESULTS, 'pe.md'), 'w') as f:
        f.write('\n'.join(lines) + '\n')


def figures(outdir):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    dofs = ('n', 'e', 'd', 'psi')
    # positions vs references and forces, paper-4.1 adaptive
    rep, tr = load(outdir, 'paper-4.1_adaptive-backstepping')
    if tr is not None:
        fig, ax = plt.subplots(4, 2, figsize=(11, 9), sharex=True)
        for i, k in enumerate(dofs):
            ax[i, 0].plot(tr['t'], tr[k], label='truth')
            ax[i, 0].plot(tr['t'], tr['ref_' + k], '--', label='reference')
            ax[i, 0].set_ylabel(k)
            ax[i, 1].plot(tr['t'], tr['tau_' + 'xyzn'[i]])
            ax[i, 1].set_ylabel('tau_' + 'XYZN'[i])
        ax[0, 0].legend()
        ax[0, 0].set_title('paper-4.1 adaptive-backstepping: positions')
        ax[0, 1].set_title('control forces (N, Nm)')
        fig.tight_layout()
        fig.savefig(os.path.join(RESULTS, 'paper41_positions_forces.png'), dpi=80)
        plt.close(fig)
    # error comparison
    fig, ax = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for ctl in CONTROLLERS:
        rep, tr = load(outdir, f'paper-4.1_{ctl}')
        if tr is None:
            continue
        for i, k in enumerate(dofs[:3]):
            ax[i].plot(tr['t'], tr[k] - tr['ref_' + k], label=ctl)
            ax[i].set_ylabel(f'{k} - {k}_d (m)')
    ax[0].legend(fontsize=7)
    ax[0].set_title('paper-4.1: error against the reference')
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, 'paper41_error_comparison.png'), dpi=80)
    plt.close(fig)
    # parameter estimates
    rep, tr = load(outdir, 'paper-4.2-pe_adaptive-backstepping')
    if tr is not None:
        fig, ax = plt.subplots(5, 1, figsize=(10, 10), sharex=True)
        ax[0].plot(tr['t'], tr['n'], label='N')
        ax[0].plot(tr['t'], tr['ref_n'], '--', label='N_d')
        ax[0].legend()
        _, trg = load(outdir, 'paper-4.2-pe-gradient_adaptive-backstepping')
        for j, k in enumerate(TRUE_NORTH):
            ax[j + 1].plot(tr['t'], tr[_psi_col(tr, k)], label='composite (scenario default)')
            if trg is not None:
                ax[j + 1].plot(
                    trg['t'], trg[_psi_col(trg, k)], lw=0.8, label='gradient law 16 alone'
                )
            ax[j + 1].axhline(TRUE_NORTH[k], color='k', ls=':')
            ax[j + 1].set_ylabel(k)
        ax[1].legend(fontsize=8)
        ax[0].set_title('paper-4.2-pe: North estimates vs truth')
        fig.tight_layout()
        fig.savefig(os.path.join(RESULTS, 'pe_estimates.png'), dpi=80)
        plt.close(fig)
    fig, ax = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    for rid in ('field-3-pe_projection', 'field-3-pe_no-projection'):
        rep, tr = load(outdir, rid)
        if tr is None:
            continue
        for j, k in enumerate(TRUE_NORTH):
            ax[j].plot(tr['t'], tr[_psi_col(tr, k)], label=rid)
            ax[j].set_ylabel(k)
    ax[0].legend(fontsize=7)
    ax[0].set_title('field-3-pe: estimates with / without projection')
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, 'field3_projection.png'), dpi=80)
    plt.close(fig)
    # footprints
    fig, axs = plt.subplots(1, len(CONTROLLERS), figsize=(4 * len(CONTROLLERS), 4))
    for a, ctl in zip(axs, CONTROLLERS):
        rep, tr = load(outdir, f'field-1_{ctl}')
        if tr is None:
            continue
        sel = tr['t'] >= tr['metrics_from_s'][0]
        a.plot(tr['e'][sel] - tr['sp_e'][sel], tr['n'][sel] - tr['sp_n'][sel], '.', ms=1)
        for r in (0.1, 0.2, 0.5):
            th = np.linspace(0, 2 * math.pi, 200)
            a.plot(r * np.sin(th), r * np.cos(th), 'k:', lw=0.8)
        a.plot(0, 0, 'r+')
        a.set_aspect('equal')
        a.set_xlim(-0.6, 0.6)
        a.set_ylim(-0.6, 0.6)
        a.set_title(f'{ctl}\nmean {fmt(rep["ne_mean_m"])} m', fontsize=9)
        a.set_xlabel('E error (m)')
    axs[0].set_ylabel('N error (m)')
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, 'field1_footprints.png'), dpi=80)
    plt.close(fig)
    # saturation
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for rid in ('saturation_anti-windup', 'saturation_no-anti-windup'):
        rep, tr = load(outdir, rid)
        if tr is None:
            continue
        ax[0].plot(tr['t'], np.hypot(tr['n'] - tr['sp_n'], tr['e'] - tr['sp_e']), label=rid)
        ax[1].plot(tr['t'], tr['psi_tau_cN'], label=rid + ' tau_cN')
    ax[0].set_ylabel('N-E error (m)')
    ax[1].set_ylabel('tau_cN estimate (N)')
    ax[0].legend(fontsize=7)
    ax[0].set_title('saturation: current 150/150 N from 60 to 90 s')
    fig.tight_layout()
    fig.savefig(os.path.join(RESULTS, 'saturation.png'), dpi=80)
    plt.close(fig)


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_jobs(ap, 2)
    ap.add_argument(
        '--only', metavar='NAME', nargs='*', default=None, help='run ids (prefix match)'
    )
    cli.add_out(
        ap,
        os.path.join(RESULTS, 'runs'),
        help="directory of the runs' reports, traces and logs (tables and figures go "
        'to docs/results)',
    )
    ap.add_argument('--tables-only', action='store_true', help='no runs: tables and figures')
    ap.add_argument(
        '--fair',
        action='store_true',
        help='instead: every law on gains tuned by scripts/tune.py with the same budget, on '
        'held-out seeds, next to its default gains (docs/results/fair.md)',
    )
    ap.add_argument('--fair-trials', type=int, default=40, help='--fair: trials per law (40)')
    ap.add_argument('--scheduler', default=None, help='--fair: Dask scheduler address')
    cli.add_engine(ap, help="the runs' engine")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    if a.fair:  # rov_bringup/campaigns/fair.py
        from rov_bringup.campaigns import engine, fair

        be = engine.make_backend(max(1, a.jobs), a.scheduler)
        try:
            s = fair.run(
                CONTROLLERS,
                a.fair_trials,
                be,
                os.path.join(a.out, 'tune'),
                RESULTS,
                engine=a.engine,
            )
        finally:
            be.close()
        print(f'[reproduce] wrote {RESULTS}/fair.md (all hold: {s["all_hold"]})', flush=True)
        return 0
    todo = runs()
    if a.only:
        todo = [r for r in todo if any(r[0].startswith(p) for p in a.only)]
    rcs = {}
    if not a.tables_only:
        rcs = execute(todo, a.out, max(1, a.jobs), a.engine)
    write_tables(a.out)
    figures(a.out)
    bad = write_log_summary(a.out, [r[0] for r in runs()], rcs)
    print(
        f'[reproduce] wrote {RESULTS}/table1.md, table2.md, pe.md, logs.md and figures', flush=True
    )
    if bad:
        print(f'[reproduce] {len(bad)} run(s) failed or logged an error: {", ".join(bad)}')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
