"""Statistics over the Monte Carlo runs, the report (nested sections) and its checks.

NEES is evaluated every 0.5 s after ``settle`` seconds on the full filter state; its 95 % band is
chi2(N n) / N for N runs of an n-state filter.
"""

import math

import numpy as np
from scipy.stats import chi2

from rov_ekf.ekf import USBL, wrap

from . import filters, truth
from .filters import DROPOUT
from .truth import DT, EVAL_EVERY

#: recovery after the dropout: the run-averaged horizontal RMS error AND the mean horizontal
#: sigma must come back to within RECOVERY_TOL of the nominal run at the same time (same truth,
#: same noise), averaged over RECOVERY_SMOOTH_S, and stay there to the end of the run; the
#: target is RECOVERY_WITHIN_S after the last dropped DVL sample. Physics of the window: the
#: first DVL ping restores the velocity at once, but the nominal horizontal sigma (~0.028 m per
#: axis) is the average of ~(0.15 / 0.028)^2 = 30 USBL fixes; from the end-of-dropout sigma
#: (~0.13 m per axis) it takes ~30 / 1.2^2 = 21 fixes to get within 20 % of it, i.e. ~21 s at
#: 1 Hz. The target is that averaging time, 30 s (the runs are 140 s so 50 s follow the dropout).
RECOVERY_TOL = 0.20
RECOVERY_SMOOTH_S = 2.5
RECOVERY_WITHIN_S = 30.0
#: "near a +-180 crossing": within this many seconds of a sign flip of the true heading
CROSSING_NEAR_S = 2.0


def stack(results, m, v):
    rs = [r['res'][(m, v)] for r in results]
    L = min(len(x['rows']) for x in rs)
    A = np.stack([x['rows'][-L:] for x in rs])  # runs x time x cols
    return A, rs[0]['n'], rs


def summarize(results, m, v, settle, N):
    A, n, rs = stack(results, m, v)
    t = A[0, :, 0]
    sel = t >= settle
    nees_t = A[:, :, 1].mean(axis=0)  # average over runs per time
    eN, eE = A[:, :, 2], A[:, :, 3]
    rmse_h = float(np.sqrt(np.mean((eN**2 + eE**2)[:, sel])))
    lo, hi = chi2.ppf([0.025, 0.975], N * n) / N
    d = dict(
        n_states=n,
        nees_avg=float(nees_t[sel].mean()),
        nees_band=[float(lo), float(hi)],
        nees_frac_in_band=float(np.mean((nees_t[sel] >= lo) & (nees_t[sel] <= hi))),
        rmse_h_m=rmse_h,
        t=t,
        nees_t=nees_t,
        A=A,
    )
    errs = A[:, :, 2 : 2 + n]
    d['rmse_states'] = np.sqrt(np.mean(errs[:, sel, :] ** 2, axis=(0, 1))).tolist()
    d['nees_per_state'] = np.mean(
        (errs[:, sel, :] / A[:, sel, 2 + n : 2 + 2 * n]) ** 2, axis=(0, 1)
    ).tolist()
    d['usbl_gated'] = int(sum(r['counters'][USBL]['gated'] for r in rs))
    d['usbl_rejected'] = int(sum(r['counters'][USBL]['rejected'] for r in rs))
    d['outliers'] = int(sum(r['outliers'] for r in rs))
    d['outliers_rejected'] = int(sum(r['outliers_rejected'] for r in rs))
    d['replays'] = int(sum(r['replays'] for r in rs))
    return d


def window_per_state(d, w):
    t = d['t']
    s = (t >= w[0]) & (t < w[1])
    A, n = d['A'], d['n_states']
    return np.mean((A[:, s, 2 : 2 + n] / A[:, s, 2 + n : 2 + 2 * n]) ** 2, axis=(0, 1)).tolist()


def window(d, w):
    t = d['t']
    s = (t >= w[0]) & (t < w[1])
    A = d['A']
    eh2 = A[:, s, 2] ** 2 + A[:, s, 3] ** 2
    n = d['n_states']
    sh = np.sqrt(A[:, s, 2 + n] ** 2 + A[:, s, 3 + n] ** 2)
    return dict(
        rmse_h_m=float(np.sqrt(eh2.mean())),
        sigma_h_m=float(sh.mean()),
        sigma_h_end_m=float(sh[:, -1].mean()),
        nees_avg=float(d['nees_t'][s].mean()),
    )


def recovery(drop, nom):
    """Time (s after the dropout end) from which the dropout run's error and sigma stay within
    RECOVERY_TOL of the nominal run's (run-averaged, smoothed over RECOVERY_SMOOTH_S)."""
    n = drop['n_states']
    t = drop['t']
    out = {}
    for key, d in (('drop', drop), ('nom', nom)):
        A = d['A']
        e2 = np.mean(A[:, :, 2] ** 2 + A[:, :, 3] ** 2, axis=0)
        s = np.mean(np.sqrt(A[:, :, 2 + n] ** 2 + A[:, :, 3 + n] ** 2), axis=0)
        out[key] = (e2, s)
    k = max(1, int(round(RECOVERY_SMOOTH_S / (EVAL_EVERY * DT))))
    ker = np.ones(k) / k
    sm = lambda v: np.convolve(v, ker, mode='full')[: len(v)]  # noqa: E731 - trailing average
    re = np.sqrt(sm(out['drop'][0]) / sm(out['nom'][0]))
    rs = sm(out['drop'][1]) / sm(out['nom'][1])
    after = np.flatnonzero(t >= DROPOUT[1])

    def settle_time(ok):
        for j in after:
            if np.all(ok[j:]):
                return float(t[j] - DROPOUT[1])
        return float('inf')

    t_e = settle_time(re <= 1.0 + RECOVERY_TOL)
    t_s = settle_time(rs <= 1.0 + RECOVERY_TOL)
    t_rec = max(t_e, t_s)
    w = t >= DROPOUT[1] + RECOVERY_WITHIN_S
    return dict(
        time_s=t_rec,
        time_error_s=t_e,
        time_sigma_s=t_s,
        err_ratio_peak=float(np.max(re[after])),
        window_s=[DROPOUT[1] + RECOVERY_WITHIN_S, float(t[-1])],
        rmse_h_m=float(np.sqrt(out['drop'][0][w].mean())),
        rmse_h_nominal_m=float(np.sqrt(out['nom'][0][w].mean())),
        sigma_h_m=float(out['drop'][1][w].mean()),
        sigma_h_nominal_m=float(out['nom'][1][w].mean()),
    )


def heading_check(d):
    """Heading through +-180 deg: the step of the wrapped estimate minus the step of the wrapped
    truth between consecutive outputs (0.5 s), wrap(d est) - wrap(d truth): a filter that lost the
    wrap somewhere (residual or state not wrapped) jumps by tens to ~360 deg; a good one only
    shows the change of its own error. Near (within CROSSING_NEAR_S of a true +-180 crossing)
    vs elsewhere, plus the heading error RMS / max near the crossings vs overall."""
    A = d['A']
    n = d['n_states']
    t = d['t']
    est, tru = A[:, :, 2 + 2 * n], A[:, :, 2 + 2 * n + 1]
    wr = np.vectorize(wrap)
    step = wr(np.diff(est, axis=1)) - wr(np.diff(tru, axis=1))  # runs x (T-1)
    epsi = A[:, :, 2 + 3]
    cross = np.abs(np.diff(tru, axis=1)) > math.pi  # runs x (T-1)
    near = np.zeros_like(epsi, dtype=bool)
    kk = int(round(CROSSING_NEAR_S / (EVAL_EVERY * DT)))
    for i, j in zip(*np.nonzero(cross)):
        near[i, max(0, j - kk + 1) : j + kk + 2] = True
    near_step = near[:, :-1] & near[:, 1:]
    sel = t >= 0.0
    in_range = bool(np.all((est > -math.pi - 1e-12) & (est <= math.pi + 1e-12)))
    return dict(
        crossings_pm180=int(cross.sum()),
        estimate_in_range=in_range,
        step_max_deg=math.degrees(float(np.max(np.abs(step)))),
        step_max_near_crossing_deg=math.degrees(float(np.max(np.abs(step[near_step])))),
        step_max_elsewhere_deg=math.degrees(float(np.max(np.abs(step[~near_step])))),
        step_rms_deg=math.degrees(float(np.sqrt(np.mean(step**2)))),
        err_rms_near_crossing_deg=math.degrees(float(np.sqrt(np.mean(epsi[near] ** 2)))),
        err_max_near_crossing_deg=math.degrees(float(np.max(np.abs(epsi[near])))),
        err_rms_deg=math.degrees(float(np.sqrt(np.mean(epsi[:, sel] ** 2)))),
        err_max_deg=math.degrees(float(np.max(np.abs(epsi[:, sel])))),
    )


def white_equivalent(results):
    """Equivalent white-acceleration density of the truth per horizon (truth.Q_HORIZONS), over
    all runs: sqrt(sum dv_T^2 / count / T) [u v w r]."""
    q_eq = []
    for j, T in enumerate(truth.Q_HORIZONS):
        s2 = np.sum([r['dv2'][j][0] for r in results], axis=0)
        cnt = sum(r['dv2'][j][1] for r in results)
        q_eq.append(np.sqrt(s2 / cnt / T).tolist())
    return q_eq


def _filter_section(results, model, summary):
    return dict(
        model=model,
        n_states=summary['n_states'],
        labels=list(results[0]['res'][(model, 'nominal')]['labels']),
        config=filters.config_json(model),
    )


def _consistency(s):
    """NEES and horizontal RMSE of one summary."""
    return dict(
        nees_avg=s['nees_avg'],
        nees_band=s['nees_band'],
        nees_frac_in_band=s['nees_frac_in_band'],
        nees_per_state=s['nees_per_state'],
        rmse_h_m=s['rmse_h_m'],
    )


def build_report(
    results, models, settle, *, duration_s, model_error, dvl_bias_sigma0, first_seed=0
):
    """The report of the runs `results` (filters.run_seed outputs), `models[0]` measured on
    every variant, the others compared on the nominal one. Sections: run, sensors, truth,
    filter, nominal, outliers, delay, delay_uncompensated, dropout, heading, compare (checks
    and wall_s are added by the caller)."""
    N = len(results)
    m = models[0]
    S = {v: summarize(results, m, v, settle, N) for v in filters.VARIANTS}
    nom, drop = S['nominal'], S['dropout']
    w_before = window(nom, (DROPOUT[0] - 20, DROPOUT[0]))
    w_drop_nom = window(nom, DROPOUT)
    w_drop = window(drop, DROPOUT)
    usbl_sigma = truth.SIG_USBL[0]
    rep = dict(
        run=dict(
            model=m,
            runs=N,
            first_seed=first_seed,
            duration_s=duration_s,
            settle_s=settle,
            model_error=model_error,
            wall_s=None,
        ),
        sensors=truth.sensors_section(),
        truth=dict(
            dvl_bias_rw=truth.DVL_BIAS_RW.tolist(),
            dvl_bias_sigma0=(
                truth.DVL_BIAS_SIGMA0.tolist() if dvl_bias_sigma0 is None else [dvl_bias_sigma0] * 3
            ),
            accel_rms=np.mean([r['acc_rms'] for r in results], axis=0).tolist(),
            accel_max=np.max([r['acc_max'] for r in results], axis=0).tolist(),
            white_equiv_horizons_s=list(truth.Q_HORIZONS),
            white_equiv_sigma=white_equivalent(results),
        ),
        filter=_filter_section(results, m, nom),
        nominal=dict(
            _consistency(nom),
            rmse_h_over_usbl_sigma=nom['rmse_h_m'] / usbl_sigma,
            rmse_states=nom['rmse_states'],
            usbl_rejections=nom['usbl_rejected'],
        ),
        outliers=dict(
            rmse_h_m=S['outliers']['rmse_h_m'],
            rmse_ratio=S['outliers']['rmse_h_m'] / nom['rmse_h_m'],
            injected=S['outliers']['outliers'],
            rejected=S['outliers']['outliers_rejected'],
            usbl_rejections=S['outliers']['usbl_rejected'],
            nees_avg=S['outliers']['nees_avg'],
        ),
        delay=dict(
            rmse_h_m=S['delay']['rmse_h_m'],
            rmse_ratio=S['delay']['rmse_h_m'] / nom['rmse_h_m'],
            nees_avg=S['delay']['nees_avg'],
            replays=S['delay']['replays'],
        ),
        delay_uncompensated=dict(
            rmse_h_m=S['delay_nocomp']['rmse_h_m'],
            rmse_ratio=S['delay_nocomp']['rmse_h_m'] / nom['rmse_h_m'],
            nees_avg=S['delay_nocomp']['nees_avg'],
            usbl_rejections=S['delay_nocomp']['usbl_rejected'],
        ),
        dropout=dict(
            window_s=list(DROPOUT),
            before=dict(rmse_h_m=w_before['rmse_h_m'], sigma_h_m=w_before['sigma_h_m']),
            during=dict(
                rmse_h_m=w_drop['rmse_h_m'],
                rmse_h_nominal_m=w_drop_nom['rmse_h_m'],
                sigma_h_end_m=w_drop['sigma_h_end_m'],
                sigma_h_end_nominal_m=w_drop_nom['sigma_h_end_m'],
                nees_avg=w_drop['nees_avg'],
                nees_per_state=window_per_state(drop, DROPOUT),
            ),
            recovery=dict(
                definition=dict(
                    tol=RECOVERY_TOL, smooth_s=RECOVERY_SMOOTH_S, within_s=RECOVERY_WITHIN_S
                ),
                **recovery(drop, nom),
            ),
        ),
        heading=heading_check(nom),
        compare=[],
    )
    for o in models[1:]:
        on = summarize(results, o, 'nominal', settle, N)
        rep['compare'].append(
            dict(filter=_filter_section(results, o, on), nominal=_consistency(on))
        )
    return rep, nom, drop


def checks(r):
    """Name -> pass of every target, on a report of build_report."""
    nom, drop, rec, hd = (
        r['nominal'],
        r['dropout']['during'],
        r['dropout']['recovery'],
        r['heading'],
    )
    lo, hi = nom['nees_band']
    dlo, dhi = nom['nees_band']
    return {
        'consistency: average NEES in the 95 % band': lo <= nom['nees_avg'] <= hi,
        'accuracy: RMSE_h <= 0.4 x USBL sigma': nom['rmse_h_m']
        <= 0.4 * r['sensors']['usbl']['sigma'][0],
        'outliers: RMSE degrades <= 10 %, rejections counted': r['outliers']['rmse_ratio'] <= 1.10
        and r['outliers']['rejected'] > 0,
        'delay 1 s compensated: RMSE within 15 %': r['delay']['rmse_ratio'] <= 1.15,
        'delay 1 s uncompensated: measurably worse': r['delay_uncompensated']['rmse_ratio']
        > r['delay']['rmse_ratio'] * 1.1,
        'DVL dropout: error and sigma grow': (
            drop['rmse_h_m'] > drop['rmse_h_nominal_m']
            and drop['sigma_h_end_m'] > 1.2 * drop['sigma_h_end_nominal_m']
        ),
        'DVL dropout: NEES stays in the band': dlo <= drop['nees_avg'] <= dhi,
        f'DVL dropout: recovers (error and sigma within {RECOVERY_TOL:.0%} of nominal '
        f'<= {RECOVERY_WITHIN_S:.0f} s after)': rec['time_s'] <= RECOVERY_WITHIN_S,
        # a wrap bug steps by tens to ~360 deg; no jump = the steps near the crossings are no
        # larger than elsewhere (the error's own noise) and the error there is not larger
        'heading through +-180 without a jump': hd['crossings_pm180'] > 0
        and hd['estimate_in_range']
        and hd['step_max_near_crossing_deg'] <= hd['step_max_elsewhere_deg']
        and hd['err_rms_near_crossing_deg'] <= 1.5 * hd['err_rms_deg'],
    }
