"""What the Monte Carlo shows: the console summary, docs/results/ekf.md and the two plots, all
from a report of :func:`rov_bringup.montecarlo.metrics.build_report` (nested sections)."""

import json
import math
import os

import numpy as np

from .filters import DROPOUT
from .metrics import CROSSING_NEAR_S, RECOVERY_SMOOTH_S, RECOVERY_TOL, RECOVERY_WITHIN_S

#: the report of the same Monte Carlo with an initial DVL bias, beside ekf.json
BIAS0_JSON = 'ekf_bias0.json'


def _per_state(labels, values, md=False):
    """'N:0.68 E:0.88 ...' (console) or 'N 0.68, E 0.88, ...' (markdown)."""
    if md:
        return ', '.join(f'{lab} {v:.2f}' for lab, v in zip(labels, values))
    return ' '.join(f'{lab}:{v:.2f}' for lab, v in zip(labels, values))


def run_line(r, models, settle, runs, first_seed=0):
    """One line per finished seed (a filters.run_seed output)."""
    nom = r['res'][(models[0], 'nominal')]['rows']
    sel = nom[:, 0] >= settle
    return (
        f'[ekf_mc] run {r["seed"] - first_seed + 1}/{runs}: NEES {nom[sel, 1].mean():6.2f}  '
        f'RMSE_h {math.sqrt(np.mean(nom[sel, 2] ** 2 + nom[sel, 3] ** 2)):.3f} m  '
        f'({r["wall"]:.1f} s)'
    )


def print_report(r):
    run, flt, nom = r['run'], r['filter'], r['nominal']
    dd, rec, hd = r['dropout']['during'], r['dropout']['recovery'], r['heading']
    print(
        f'\n[ekf_mc] {run["runs"]} runs x {run["duration_s"]:.0f} s, model {run["model"]} '
        f'({flt["n_states"]} states), wall {run["wall_s"]:.0f} s'
    )
    print(
        f'  NEES avg {nom["nees_avg"]:.2f}  band [{nom["nees_band"][0]:.2f}, '
        f'{nom["nees_band"][1]:.2f}]  (fraction of samples in band '
        f'{nom["nees_frac_in_band"]:.2f})'
    )
    print('  NEES per state ' + _per_state(flt['labels'], nom['nees_per_state']))
    print(
        f'  RMSE_h {nom["rmse_h_m"]:.3f} m = {nom["rmse_h_over_usbl_sigma"]:.2f} x USBL sigma '
        f'{r["sensors"]["usbl"]["sigma"][0]} m (target <= 0.4)'
    )
    print(
        f'  outliers: ratio {r["outliers"]["rmse_ratio"]:.3f} (<= 1.10), rejected '
        f'{r["outliers"]["rejected"]}/{r["outliers"]["injected"]}'
    )
    print(
        f'  delay 1 s: compensated ratio {r["delay"]["rmse_ratio"]:.3f} (<= 1.15), '
        f'uncompensated {r["delay_uncompensated"]["rmse_ratio"]:.3f}'
    )
    print(
        f'  dropout: RMSE_h during {dd["rmse_h_m"]:.3f} m (nominal '
        f'{dd["rmse_h_nominal_m"]:.3f}), sigma_h end {dd["sigma_h_end_m"]:.3f}'
        f' m (nominal {dd["sigma_h_end_nominal_m"]:.3f}), NEES {dd["nees_avg"]:.2f}, '
        f'recovered {rec["time_s"]:.1f} s after (error '
        f'{rec["time_error_s"]:.1f}, sigma {rec["time_sigma_s"]:.1f}; '
        f'target <= {RECOVERY_WITHIN_S:.0f}), RMSE_h '
        f'{rec["window_s"][0]:.0f}-{rec["window_s"][1]:.0f}'
        f' s {rec["rmse_h_m"]:.3f} m (nominal '
        f'{rec["rmse_h_nominal_m"]:.3f}), sigma_h {rec["sigma_h_m"]:.3f}'
        f' (nominal {rec["sigma_h_nominal_m"]:.3f})'
    )
    print('  dropout NEES per state ' + _per_state(flt['labels'], dd['nees_per_state']))
    print(
        f'  heading: {hd["crossings_pm180"]} crossings of +-180, estimate in (-pi, pi] '
        f'{hd["estimate_in_range"]}; max step wrap(d est) - wrap(d truth) '
        f'{hd["step_max_deg"]:.2f} deg (near crossings '
        f'{hd["step_max_near_crossing_deg"]:.2f}, elsewhere '
        f'{hd["step_max_elsewhere_deg"]:.2f}, rms {hd["step_rms_deg"]:.2f}); error rms '
        f'{hd["err_rms_near_crossing_deg"]:.2f} near / {hd["err_rms_deg"]:.2f} deg all, '
        f'max {hd["err_max_near_crossing_deg"]:.2f} near / {hd["err_max_deg"]:.2f}'
    )
    for c in r.get('compare', []):
        cf, cn = c['filter'], c['nominal']
        print(
            f'  compare {cf["model"]} ({cf["n_states"]} states): NEES {cn["nees_avg"]:.2f} band '
            f'[{cn["nees_band"][0]:.2f}, {cn["nees_band"][1]:.2f}], '
            f'RMSE_h {cn["rmse_h_m"]:.3f} m'
        )
        print('    NEES per state ' + _per_state(cf['labels'], cn['nees_per_state']))
    print(
        '  truth accel rms '
        + ' '.join(f'{v:.3f}' for v in r['truth']['accel_rms'])
        + '  max '
        + ' '.join(f'{v:.3f}' for v in r['truth']['accel_max'])
    )
    for k, ok in r['checks'].items():
        print(f'  [{"PASS" if ok else "FAIL"}] {k}')


def dvl_bias_section(r, out_dir):
    """The DVL bias states: why they are the default, and the same Monte Carlo with an initial
    DVL bias (out_dir/ekf_bias0.json, when it has been run)."""
    lines = [
        '## DVL bias states (the default filter)',
        '',
        'The `field` DVL (rov_sim) has a bias that walks at '
        f'{r["truth"]["dvl_bias_rw"][0]:g} m/s/sqrt(s); the truth above has it. The default filter '
        '(`extra_states: dvl_bias`, rov_ekf.ekf.DEFAULT_DVL_BIAS_RW / DEFAULT_DVL_BIAS_SIGMA0: '
        "that random walk as the bias stability, 3 mm/s initial sigma, a calibrated DVL's "
        'residual bias and ~1 deg misalignment at 0.2 m/s) carries the horizontal bias as two '
        'body-frame states; `kinematic-no-dvl-bias` in the comparisons is the same filter '
        'without them. Over 140 s the bias stays small, so both have about the same RMSE, but the '
        'filter without the states is overconfident in N and E (per-state NEES above); over a '
        '300 s station keeping the unmodelled bias makes the estimate lag the USBL (closed loop: '
        'docs/results/table2.md and plant.md).',
        '',
    ]
    path = os.path.join(out_dir, BIAS0_JSON)
    if not os.path.exists(path):
        return lines
    with open(path) as f:
        b = json.load(f)
    rows = [('default (`kinematic`, DVL bias states)', b)] + [
        (f'`{c["filter"]["model"]}`', c) for c in b.get('compare', [])
    ]
    s0 = b['truth']['dvl_bias_sigma0'][0]
    lines += [
        f'The same {b["run"]["runs"]} runs with an initial DVL bias of sigma '
        f'{s0:g} m/s per component as well (`--dvl-bias-sigma0 '
        f'{s0:g}`, docs/results/{BIAS0_JSON}):',
        '',
        '| filter | states | average NEES | 95 % band | RMSE_h (m) |',
        '|---|---|---|---|---|',
    ]
    lines += [
        f'| {name} | {d["filter"]["n_states"]} | {d["nominal"]["nees_avg"]:.2f} | '
        f'[{d["nominal"]["nees_band"][0]:.2f}, {d["nominal"]["nees_band"][1]:.2f}] | '
        f'{d["nominal"]["rmse_h_m"]:.3f} |'
        for name, d in rows
    ]
    return lines + ['']


def _sensors_sentence(r):
    s = r['sensors']
    u, v, d, c = s['usbl'], s['dvl'], s['depth'], s['compass']
    return (
        f'Sensors: USBL {u["rate_hz"]:g} Hz {u["sigma"][0]:.2f} m ({u["sigma"][2]:.2f} m '
        f'vertical), DVL {v["rate_hz"]:g} Hz {v["sigma"][0]:.2f} m/s plus a bias (random walk '
        f"{r['truth']['dvl_bias_rw'][0]:g} m/s/sqrt(s) per component, the sim's field "
        f'profile; initial sigma {r["truth"]["dvl_bias_sigma0"][0]:g} m/s), depth '
        f'{d["rate_hz"]:g} Hz {d["sigma"][0]:.2f} m, compass {c["rate_hz"]:g} Hz '
        f'{math.degrees(c["sigma"][0]):.1f} deg. '
    )


def markdown(r, json_rel, out_dir) -> str:
    """docs/results/ekf.md of report `r` (written to json_rel, relative to the repository)."""
    run, flt, nom = r['run'], r['filter'], r['nominal']
    dr, dd, rec, hd = r['dropout'], r['dropout']['during'], r['dropout']['recovery'], r['heading']
    lines = [
        '# EKF Monte Carlo (issue 5)',
        '',
        f'Generated by `scripts/ekf_montecarlo.py --runs {run["runs"]} --json {json_rel}` '
        f'({run["runs"]} seeded runs x {run["duration_s"]:.0f} s, evaluated every 0.5 s from '
        f'{run["settle_s"]:.0f} s; wall {run["wall_s"]:.0f} s). Truth: `Paper4DofPlant` of the '
        'vehicle file with a random 20-60 N current, PD(+I) on the true state, station keeping '
        'then a 6 m box with heading turns through +-180 deg, then station keeping. '
        + _sensors_sentence(r)
        + f'Truth model error vs the vehicle file: {run["model_error"]:.0%}.',
        '',
        f'Filter measured: **{flt["model"]}**, {flt["n_states"]} states {flt["labels"]}, '
        f'config `{flt["config"]}`.',
        '',
        '| must show | measured | target | ok |',
        '|---|---|---|---|',
    ]
    ck = r['checks']
    k = list(ck)
    lines += (
        [
            f'| consistency | average NEES {nom["nees_avg"]:.2f} (per-time average in band for '
            f'{nom["nees_frac_in_band"]:.0%} of the samples) | [{nom["nees_band"][0]:.2f}, '
            f'{nom["nees_band"][1]:.2f}] | {ck[k[0]]} |',
            f'| accuracy | RMSE_h {nom["rmse_h_m"]:.3f} m = {nom["rmse_h_over_usbl_sigma"]:.2f} x '
            f'sigma_USBL | <= 0.40 x | {ck[k[1]]} |',
            f'| 5 % outliers 3-10 m | RMSE ratio {r["outliers"]["rmse_ratio"]:.3f}, rejected '
            f'{r["outliers"]["rejected"]}/{r["outliers"]["injected"]} (USBL rejections counted: '
            f'{r["outliers"]["usbl_rejections"]}; nominal {nom["usbl_rejections"]}) | <= 1.10 | '
            f'{ck[k[2]]} |',
            f'| USBL 1 s late, compensated | RMSE ratio {r["delay"]["rmse_ratio"]:.3f} (NEES '
            f'{r["delay"]["nees_avg"]:.2f}) | <= 1.15 | {ck[k[3]]} |',
            f'| USBL 1 s late, not compensated | RMSE ratio '
            f'{r["delay_uncompensated"]["rmse_ratio"]:.3f} '
            f'(NEES {r["delay_uncompensated"]["nees_avg"]:.2f}, USBL rejected '
            f'{r["delay_uncompensated"]["usbl_rejections"]}) | measurably worse | {ck[k[4]]} |',
            f'| 20 s DVL dropout ({dr["window_s"][0]:.0f}-{dr["window_s"][1]:.0f} s) | '
            f'RMSE_h {dd["rmse_h_m"]:.3f} m vs {dd["rmse_h_nominal_m"]:.3f} '
            f'nominal; sigma_h at the end {dd["sigma_h_end_m"]:.3f} m vs '
            f'{dd["sigma_h_end_nominal_m"]:.3f} | grows | {ck[k[5]]} |',
            f'| dropout NEES | {dd["nees_avg"]:.2f} (window average) | in band | {ck[k[6]]} |',
            f'| dropout recovery | error and sigma back within {RECOVERY_TOL:.0%} of the nominal run '
            f'(same truth and noise; run-averaged, {RECOVERY_SMOOTH_S:g} s trailing mean) and staying '
            f'there: {rec["time_s"]:.1f} s after the dropout (error '
            f'{rec["time_error_s"]:.1f} s, sigma {rec["time_sigma_s"]:.1f} s); then '
            f'({rec["window_s"][0]:.0f}-{rec["window_s"][1]:.0f} s) RMSE_h '
            f'{rec["rmse_h_m"]:.3f} m vs {rec["rmse_h_nominal_m"]:.3f}, sigma_h '
            f'{rec["sigma_h_m"]:.3f} vs {rec["sigma_h_nominal_m"]:.3f} nominal '
            f'| <= {RECOVERY_WITHIN_S:.0f} s (the ~30-fix USBL averaging time of the nominal filter) | '
            f'{ck[k[7]]} |',
            f'| heading through +-180 | {hd["crossings_pm180"]} crossings; largest step of the '
            f'wrapped estimate minus the wrapped truth step between 0.5 s outputs '
            f'{hd["step_max_deg"]:.2f} deg (within {CROSSING_NEAR_S:g} s of a crossing '
            f'{hd["step_max_near_crossing_deg"]:.2f}, elsewhere '
            f'{hd["step_max_elsewhere_deg"]:.2f}; a wrap bug gives tens to ~360); heading error '
            f'RMS {hd["err_rms_near_crossing_deg"]:.2f} deg near the crossings vs '
            f'{hd["err_rms_deg"]:.2f} overall (max {hd["err_max_near_crossing_deg"]:.2f} vs '
            f'{hd["err_max_deg"]:.2f}); estimate always in (-180, 180]: '
            f'{hd["estimate_in_range"]} | no jump: steps near the crossings no larger than '
            f'elsewhere, error near them <= 1.5 x overall | {ck[k[8]]} |',
            '| NaN / absurd measurements | unit tests `tests/unit/test_ekf_extended.py` | rejected '
            'with a reason, state unchanged | see tests |',
            '',
            'NEES per state (mean of e_i^2 / P_ii, 1 = consistent): '
            + _per_state(flt['labels'], nom['nees_per_state'], md=True)
            + '.',
            '',
            'Dropout-window NEES per state: '
            + _per_state(flt['labels'], dd['nees_per_state'], md=True)
            + '.',
            '',
            '## Process noise',
            '',
            'White-acceleration density of the truth that reproduces its velocity spread over a '
            'horizon T, sqrt(E[(nu(t+T) - nu(t))^2] / T), over all runs [u v w (m/s^2/sqrt(Hz)), r '
            '(rad/s^2/sqrt(Hz))]:',
            '',
            '| T (s) | u | v | w | r |',
            '|---|---|---|---|---|',
        ]
        + [
            f'| {T:g} | ' + ' | '.join(f'{v:.4f}' for v in q) + ' |'
            for T, q in zip(r['truth']['white_equiv_horizons_s'], r['truth']['white_equiv_sigma'])
        ]
        + [
            '',
            'The truth acceleration is not white: it is correlated over seconds (rate-limited '
            'reference legs), so the equivalent density grows from ~0.015 m/s^2/sqrt(Hz) at 0.5 s to '
            '~0.04 at 5-10 s. A single white density per axis cannot fit both regimes: with the DVL '
            'present the body-velocity NEES stayed ~0.6 for any density in 0.025-0.04 (0.68 at 0.025, '
            '0.59 at 0.04; 50 runs with 0.04: u 0.56, v 0.58, average NEES 6.89, just below the band), '
            'while lower densities make the dropout overconfident (0.02: dropout-window NEES ~15; '
            '0.035: ~9.4, 10-seed sweeps). So the body x, y density depends on the time since the '
            'last fused DVL sample: accel_sigma_aided = 0.015 (the 0.5 s value: the horizon between '
            'DVL pings) ramping over aided_ramp_s = 2 s to accel_sigma = 0.04 (the 5-10 s horizon a '
            'dropout integrates over). z = 0.05, NOT the 0.006 this truth suggests (its w is nearly '
            'still; 0.006 gives a w NEES ~1 here): in the live suite (scripts/launch.py, station '
            'keeping) the heave motion is larger and 0.006 made the filter gate every depth sample and '
            'the DP loop diverge (ne_mean 32 m), so z keeps the robust 0.05 and its NEES here is ~0.5 '
            '(conservative). yaw = 0.016 (the 0.5-1 s horizon of the 10 Hz compass).',
            '',
            'Truth body accelerations, RMS over the runs [u v w r]: '
            + ', '.join(f'{v:.3f}' for v in r['truth']['accel_rms'])
            + '; max '
            + ', '.join(f'{v:.3f}' for v in r['truth']['accel_max'])
            + ' (m/s^2, rad/s^2).',
            '',
        ]
    )
    for c in r.get('compare', []):
        cf, cn = c['filter'], c['nominal']
        ok = cn['nees_band'][0] <= cn['nees_avg'] <= cn['nees_band'][1]
        lines += [
            f'Comparison, **{cf["model"]}** ({cf["n_states"]} states, config `{cf["config"]}`): '
            f'average NEES {cn["nees_avg"]:.2f} in [{cn["nees_band"][0]:.2f}, '
            f'{cn["nees_band"][1]:.2f}]: {"in band" if ok else "OUT of band"}; RMSE_h '
            f'{cn["rmse_h_m"]:.3f} m. NEES per state: '
            + _per_state(cf['labels'], cn['nees_per_state'], md=True)
            + '.',
            '',
        ]
    lines += dvl_bias_section(r, out_dir)
    lines += [
        'Plots: `ekf_errors.png` (error and 3-sigma of every state, run 0), '
        '`ekf_dropout_nees.png` (RMS error, sigma and average NEES over time, nominal and '
        'dropout).',
        '',
    ]
    return '\n'.join(lines)


def write_md(r, json_rel, out_dir):
    with open(os.path.join(out_dir, 'ekf.md'), 'w') as f:
        f.write(markdown(r, json_rel, out_dir))


def plots(nom, drop, model, settle, out_dir):
    """ekf_errors.png and ekf_dropout_nees.png from the nominal and dropout summaries
    (metrics.summarize)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    n = nom['n_states']
    A, t = nom['A'], nom['t']
    labels = [
        'N (m)',
        'E (m)',
        'D (m)',
        'psi (deg)',
        'u (m/s)',
        'v (m/s)',
        'w (m/s)',
        'r (deg/s)',
        'X_N (N)',
        'X_E (N)',
    ]
    fig, ax = plt.subplots(n, 1, figsize=(9, 1.6 * n), sharex=True)
    for i in range(n):
        k = 180 / math.pi if i in (3, 7) else 1.0
        ax[i].plot(t, A[0, :, 2 + i] * k, lw=0.8, label='error (run 0)')
        ax[i].plot(t, 3 * A[0, :, 2 + n + i] * k, 'r--', lw=0.7, label='+-3 sigma')
        ax[i].plot(t, -3 * A[0, :, 2 + n + i] * k, 'r--', lw=0.7)
        ax[i].set_ylabel(labels[i], fontsize=8)
        lim = 5 * np.median(A[0, t >= settle, 2 + n + i]) * k
        ax[i].set_ylim(-lim, lim)
    ax[0].legend(fontsize=7, loc='upper right')
    ax[0].set_title(f'EKF ({model}) error with 3-sigma bounds, nominal run 0')
    ax[-1].set_xlabel('t (s)')
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'ekf_errors.png'), dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for d, name in ((nom, 'nominal'), (drop, '20 s DVL dropout')):
        A, t = d['A'], d['t']
        eh = np.sqrt(np.mean(A[:, :, 2] ** 2 + A[:, :, 3] ** 2, axis=0))
        sh = np.mean(np.sqrt(A[:, :, 2 + n] ** 2 + A[:, :, 3 + n] ** 2), axis=0)
        ax[0].plot(t, eh, label=f'RMS horizontal error, {name}')
        ax[0].plot(t, sh, '--', label=f'mean horizontal sigma, {name}')
        ax[1].plot(t, d['nees_t'], lw=0.8, label=name)
    lo, hi = nom['nees_band']
    ax[1].axhline(lo, color='k', ls=':')
    ax[1].axhline(hi, color='k', ls=':', label='95 % band')
    for a in ax:
        a.axvspan(*DROPOUT, color='0.9')
    ax[0].set_ylabel('m')
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel('average NEES')
    ax[1].set_ylim(0, 3 * hi)
    ax[1].legend(fontsize=7)
    ax[1].set_xlabel('t (s)')
    ax[0].set_title(f'{model}: error, sigma and NEES over the runs (grey: DVL dropout)')
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, 'ekf_dropout_nees.png'), dpi=90)
    plt.close(fig)
