#!/usr/bin/env python3
"""Monte Carlo consistency and accuracy of the EKF (rov_ekf.ekf.DpEkf), headless on the core.

Each run (seed k): the 4-DOF plant rov_sim.dynamics.Paper4DofPlant of the vehicle file, with a
random constant NED current force, is driven by a simple PD controller on the TRUE state (the
estimator is not in the loop, so every filter variant sees the same truth) through the
pseudo-inverse allocation. Schedule: station keeping, then a manoeuvre (a 6 m box with 0.25 m/s
legs and a heading turn through +-180 deg), then station keeping again. Sensors (own seeded
generator with the rov_sim `field` figures): USBL 1 Hz sigma 0.15 m (0.30 m vertical), DVL 5 Hz
0.01 m/s, depth 10 Hz 0.02 m, compass 10 Hz 0.5 deg. The achieved wrench (B f of the applied
thrust) is the model-aided filter's input at 100 Hz.

Variants per run, same truth and noise: nominal; 5 % USBL outliers of 3-10 m; USBL delayed 1 s
(re-filtered at its stamp); USBL delayed 1 s, applied at arrival (no compensation); a 20 s DVL
dropout. NEES is evaluated every 0.5 s after `--settle` seconds on the full filter state.

    .venv/bin/python scripts/ekf_montecarlo.py --runs 50 --json docs/results/ekf.json

Writes FILE, docs/results/ekf.md and PNGs (docs/results/ekf_*.png).
"""
import argparse
import json
import math
import multiprocessing as mp
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
for _p in sorted(os.listdir(SRC)):
    sys.path.insert(0, os.path.join(SRC, _p))

from scipy.stats import chi2  # noqa: E402

from rov_ekf.ekf import (DEPTH, DVL, EXTRA_CURRENT, EXTRA_NONE, HEADING,  # noqa
                         KINEMATIC, MODEL_AIDED, USBL, DpEkf, wrap)
from rov_msgs_py.vehicle import load_vehicle  # noqa: E402
from rov_sim.dynamics import Paper4DofPlant  # noqa: E402

OUT = os.path.join(ROOT, 'docs', 'results')
DT = 0.01
SIG_USBL = (0.15, 0.15, 0.30)
SIG_DVL = 0.01
SIG_DEPTH = 0.02
SIG_HDG = math.radians(0.5)
EVAL_EVERY = 50                         # frames (0.5 s)
DELAY_S = 1.0
DROPOUT = (60.0, 80.0)
RECOVERY = (82.0, 100.0)


#: filter configurations (the tuned values; see docs/results/ekf.md for how)
CONFIGS = {
    KINEMATIC: dict(process_model=KINEMATIC, extra_states=EXTRA_NONE,
                    accel_sigma=(0.035, 0.035, 0.035), yaw_accel_sigma=0.012),
    MODEL_AIDED: dict(process_model=MODEL_AIDED, extra_states=EXTRA_CURRENT,
                      accel_sigma=(0.0005, 0.0005, 0.0005), yaw_accel_sigma=0.0001,
                      extra_sigma=0.005, init_extra_sigma=100.0, max_step_s=0.1),
}


# ------------------------------------------------------------------------------------------
# truth
# ------------------------------------------------------------------------------------------
def schedule(duration, psi0):
    """Waypoints (t_start, N, E, D, psi): station, box manoeuvre with a turn through 180."""
    p = math.pi
    wps = [(0.0, 0.0, 0.0, 5.0, psi0)]
    box = [(3.0, 0.0, psi0), (3.0, 3.0, wrap(psi0 + p / 2)), (-3.0, 3.0, wrap(psi0 + p)),
           (-3.0, -3.0, wrap(psi0 + 1.5 * p)), (0.0, 0.0, psi0)]
    t = 30.0
    for n, e, ps in box:
        wps.append((t, n, e, 5.0 + (0.5 if len(wps) % 2 else 0.0), ps))
        t += 18.0
    return wps


class Reference:
    """Rate-limited reference towards the active waypoint (0.25 m/s, 0.15 rad/s)."""

    def __init__(self, wps):
        self.wps = wps
        self.p = np.array(wps[0][1:4], dtype=float)
        self.psi = wps[0][4]
        self.v = np.zeros(3)
        self.r = 0.0

    def step(self, t, dt):
        wp = [w for w in self.wps if w[0] <= t][-1]
        tgt = np.array(wp[1:4])
        d = tgt - self.p
        dist = np.linalg.norm(d)
        vmax = 0.25
        v_des = d / dist * min(vmax, dist / 2.0) if dist > 1e-6 else np.zeros(3)
        dv = np.clip(v_des - self.v, -0.05 * dt, 0.05 * dt)      # 0.05 m/s^2 accel limit
        self.v = self.v + dv
        self.p = self.p + self.v * dt
        de = wrap(wp[4] - self.psi)
        r_des = math.copysign(min(0.15, abs(de) / 2.0), de)
        self.r += float(np.clip(r_des - self.r, -0.05 * dt, 0.05 * dt))
        self.psi = wrap(self.psi + self.r * dt)


def simulate(seed, duration, model_error):
    rng = np.random.default_rng([seed, 7])
    veh = load_vehicle()
    if model_error > 0:                         # the truth differs from the filter's file
        for k in ('M_RB', 'M_A', 'D_l', 'D_n'):
            setattr(veh, k, getattr(veh, k) * (1.0 + model_error * rng.standard_normal(4)))
    tc_mag, tc_dir = rng.uniform(20.0, 60.0), rng.uniform(-math.pi, math.pi)
    tau_c = (tc_mag * math.cos(tc_dir), tc_mag * math.sin(tc_dir))
    psi0 = wrap(math.radians(160.0) + rng.uniform(-0.3, 0.3))
    plant = Paper4DofPlant(veh, tau_c_ned=(tau_c[0], tau_c[1], 0.0, 0.0),
                           eta0=(0.0, 0.0, 5.0, psi0))
    B = veh.B
    Bp = np.linalg.pinv(B)
    ref = Reference(schedule(duration, psi0))
    Kp = np.array([150.0, 150.0, 300.0, 40.0])
    Kd = np.array([300.0, 300.0, 600.0, 40.0])
    Ki = np.array([10.0, 10.0, 20.0, 2.0])
    integ = np.zeros(4)
    srng = {s: np.random.default_rng([seed, i]) for i, s in enumerate((USBL, DVL, DEPTH, HEADING))}
    n = int(round(duration / DT))
    meas, inputs, truth = [], [], []
    acc = []
    for k in range(n + 1):
        t = k * DT
        eta, nu = plant.eta, plant.nu
        if k % 100 == 0:
            z = eta[:3] + srng[USBL].standard_normal(3) * SIG_USBL
            meas.append((t, USBL, z, np.diag(np.square(SIG_USBL))))
        if k % 20 == 0:
            meas.append((t, DVL, nu[:3] + srng[DVL].standard_normal(3) * SIG_DVL,
                         np.eye(3) * SIG_DVL ** 2))
        if k % 10 == 0:
            meas.append((t, DEPTH, np.array([eta[2] + srng[DEPTH].standard_normal() * SIG_DEPTH]),
                         np.array([[SIG_DEPTH ** 2]])))
            meas.append((t, HEADING,
                         np.array([wrap(eta[3] + srng[HEADING].standard_normal() * SIG_HDG)]),
                         np.array([[SIG_HDG ** 2]])))
        if k % EVAL_EVERY == 0:
            truth.append((t, np.concatenate([eta, nu, tau_c])))
        if k == n:
            break
        # controller on the truth
        ref.step(t, DT)
        c, s = math.cos(eta[3]), math.sin(eta[3])
        R = np.array([[c, -s], [s, c]])
        e_ned = ref.p[:2] - eta[:2]
        v_ned = R @ nu[:2]
        e4 = np.array([e_ned[0], e_ned[1], ref.p[2] - eta[2], wrap(ref.psi - eta[3])])
        integ += e4 * DT
        f_ned = Kp[:2] * e_ned + Kd[:2] * (ref.v[:2] - v_ned) + Ki[:2] * integ[:2]
        tau = np.zeros(4)
        tau[:2] = R.T @ f_ned
        tau[2] = Kp[2] * e4[2] + Kd[2] * (ref.v[2] - nu[2]) + Ki[2] * integ[2] + veh.g[2]
        tau[3] = Kp[3] * e4[3] + Kd[3] * (ref.r - nu[3]) + Ki[3] * integ[3]
        u6 = np.clip(veh.thrust_to_normalized(Bp @ tau), -1.0, 1.0)
        plant.step(DT, u6)
        inputs.append((t, plant.tau))
        acc.append(plant.nu_dot)
    acc = np.array(acc)
    return dict(meas=meas, inputs=inputs, truth=truth, tau_c=tau_c,
                acc_rms=np.sqrt(np.mean(acc ** 2, axis=0)).tolist(),
                acc_max=np.max(np.abs(acc), axis=0).tolist())


# ------------------------------------------------------------------------------------------
# filter variants
# ------------------------------------------------------------------------------------------
def events_for(sim, variant, seed, with_inputs=True):
    """-> sorted list of (arrival_t, order, kind, payload)."""
    rng = np.random.default_rng([seed, 99])
    ev = []
    for (t, s, z, R) in sim['meas']:
        if variant == 'dropout' and s == DVL and DROPOUT[0] <= t < DROPOUT[1]:
            continue
        arr, stamp = t, t
        if s == USBL:
            if variant == 'outliers' and rng.random() < 0.05 and t > 0:
                a = rng.uniform(-math.pi, math.pi)
                z = z + rng.uniform(3.0, 10.0) * np.array([math.cos(a), math.sin(a), 0.0])
                ev.append((arr, 0, 'outlier', (stamp, s, z, R)))
                continue
            if variant in ('delay', 'delay_nocomp') and t > 0:
                arr = t + DELAY_S
                stamp = t if variant == 'delay' else arr
        ev.append((arr, 0, 'meas', (stamp, s, z, R)))
    for (t, tau) in (sim['inputs'] if with_inputs else ()):
        ev.append((t, 1, 'input', (t, tau)))
    ev.sort(key=lambda e: (e[0], e[1]))
    return ev


def run_filter(sim, variant, model, seed, settle):
    cfg = dict(CONFIGS[model])
    if model == MODEL_AIDED:
        cfg['vehicle'] = load_vehicle()
    ekf = DpEkf(**cfg)
    feed = {USBL: ekf.update_usbl, DVL: ekf.update_dvl, DEPTH: ekf.update_depth,
            HEADING: ekf.update_heading}
    ev = events_for(sim, variant, seed, with_inputs=model == MODEL_AIDED)
    i = 0
    rows = []
    n_out = n_out_rej = 0
    for (te, xt) in sim['truth']:
        while i < len(ev) and ev[i][0] <= te + 1e-9 and not (ev[i][0] > te - 1e-9 and ev[i][1]):
            _, _, kind, pl = ev[i]
            if kind == 'input':
                ekf.add_input(*pl)
            else:
                r = feed[pl[1]](pl[0], pl[2], pl[3])
                if kind == 'outlier':
                    n_out += 1
                    n_out_rej += int(not r.ok)
            i += 1
        if not ekf.initialized:
            continue
        x, P = ekf.predict_to(te)
        xt_full = np.zeros(ekf.n)
        xt_full[:8] = xt[:8]
        if ekf.extra_states == EXTRA_CURRENT:
            xt_full[8:10] = xt[8:10]
        e = x - xt_full
        e[3] = wrap(e[3])
        try:
            nees = float(e @ np.linalg.solve(P, e))
        except np.linalg.LinAlgError:
            nees = float('inf')
        rows.append([te, nees] + e.tolist() + np.sqrt(np.diag(P)).tolist() + [x[3], xt[3]])
    # feed the rest (nothing to evaluate)
    cnt = ekf.counters()
    return dict(rows=np.array(rows), n=ekf.n, labels=ekf.labels, counters=cnt,
                outliers=n_out, outliers_rejected=n_out_rej, replays=ekf.n_replays)


VARIANTS = ('nominal', 'outliers', 'delay', 'delay_nocomp', 'dropout')


def one_seed(args):
    seed, duration, settle, models, model_error = args
    t0 = time.monotonic()
    sim = simulate(seed, duration, model_error)
    out = {'seed': seed, 'acc_rms': sim['acc_rms'], 'acc_max': sim['acc_max'], 'res': {}}
    for m in models:
        vs = VARIANTS if m == models[0] else ('nominal',)
        for v in vs:
            out['res'][(m, v)] = run_filter(sim, v, m, seed, settle)
    out['wall'] = time.monotonic() - t0
    return out


# ------------------------------------------------------------------------------------------
# statistics
# ------------------------------------------------------------------------------------------
def stack(results, m, v):
    rs = [r['res'][(m, v)] for r in results]
    L = min(len(x['rows']) for x in rs)
    A = np.stack([x['rows'][-L:] for x in rs])          # runs x time x cols
    return A, rs[0]['n'], rs


def summarize(results, m, v, settle, N):
    A, n, rs = stack(results, m, v)
    t = A[0, :, 0]
    sel = t >= settle
    nees_t = A[:, :, 1].mean(axis=0)                    # average over runs per time
    eN, eE = A[:, :, 2], A[:, :, 3]
    rmse_h = float(np.sqrt(np.mean((eN ** 2 + eE ** 2)[:, sel])))
    lo, hi = chi2.ppf([0.025, 0.975], N * n) / N
    d = dict(n_states=n, nees_avg=float(nees_t[sel].mean()), nees_band=[float(lo), float(hi)],
             nees_frac_in_band=float(np.mean((nees_t[sel] >= lo) & (nees_t[sel] <= hi))),
             rmse_h_m=rmse_h, t=t, nees_t=nees_t, A=A)
    errs = A[:, :, 2:2 + n]
    d['rmse_states'] = np.sqrt(np.mean(errs[:, sel, :] ** 2, axis=(0, 1))).tolist()
    d['nees_per_state'] = np.mean((errs[:, sel, :] / A[:, sel, 2 + n:2 + 2 * n]) ** 2,
                                  axis=(0, 1)).tolist()
    d['usbl_gated'] = int(sum(r['counters'][USBL]['gated'] for r in rs))
    d['usbl_rejected'] = int(sum(r['counters'][USBL]['rejected'] for r in rs))
    d['outliers'] = int(sum(r['outliers'] for r in rs))
    d['outliers_rejected'] = int(sum(r['outliers_rejected'] for r in rs))
    d['replays'] = int(sum(r['replays'] for r in rs))
    return d


def window(d, w):
    t = d['t']
    s = (t >= w[0]) & (t < w[1])
    A = d['A']
    eh2 = A[:, s, 2] ** 2 + A[:, s, 3] ** 2
    n = d['n_states']
    sh = np.sqrt(A[:, s, 2 + n] ** 2 + A[:, s, 3 + n] ** 2)
    return dict(rmse_h_m=float(np.sqrt(eh2.mean())), sigma_h_m=float(sh.mean()),
                sigma_h_end_m=float(sh[:, -1].mean()), nees_avg=float(d['nees_t'][s].mean()))


def heading_jump(d):
    """Largest change of the heading-estimate error between two 0.5 s samples (deg), and the
    number of +-180 crossings of the true heading."""
    A = d['A']
    n = d['n_states']
    epsi = A[:, :, 2 + 3]
    jump = np.max(np.abs(np.diff(epsi, axis=1)))
    tp = A[:, :, 2 + 2 * n + 1]
    cross = int(np.sum(np.abs(np.diff(tp, axis=1)) > math.pi))
    est = A[:, :, 2 + 2 * n]
    dest = np.abs([[wrap(b - a) for a, b in zip(r[:-1], r[1:])] for r in est])
    return math.degrees(float(jump)), cross, math.degrees(float(np.max(dest)))


def plots(nom, drop, model, settle):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    n = nom['n_states']
    A, t = nom['A'], nom['t']
    labels = ['N (m)', 'E (m)', 'D (m)', 'psi (deg)', 'u (m/s)', 'v (m/s)', 'w (m/s)',
              'r (deg/s)', 'X_N (N)', 'X_E (N)']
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
    fig.savefig(os.path.join(OUT, 'ekf_errors.png'), dpi=90)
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
    fig.savefig(os.path.join(OUT, 'ekf_dropout_nees.png'), dpi=90)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--runs', type=int, default=50)
    ap.add_argument('--json', default=os.path.join(OUT, 'ekf.json'))
    ap.add_argument('--duration', type=float, default=120.0)
    ap.add_argument('--settle', type=float, default=20.0, help='evaluate from this time (s)')
    ap.add_argument('--model', choices=(KINEMATIC, MODEL_AIDED), default=KINEMATIC,
                    help='the filter all figures are measured on')
    ap.add_argument('--compare', action='store_true', default=True,
                    help='also run the other process model (nominal + dropout)')
    ap.add_argument('--no-compare', dest='compare', action='store_false')
    ap.add_argument('--model-error', type=float, default=0.0,
                    help='relative 1-sigma error of M, D_l, D_n of the truth vs the file')
    ap.add_argument('--jobs', type=int, default=max(1, os.cpu_count() or 1))
    ap.add_argument('--no-md', action='store_true', help='do not write docs/results/ekf.md')
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    models = [a.model] + ([m for m in (KINEMATIC, MODEL_AIDED) if m != a.model]
                          if a.compare else [])
    t0 = time.monotonic()
    jobs = [(s, a.duration, a.settle, models, a.model_error) for s in range(a.runs)]
    results = []
    with mp.Pool(a.jobs) as pool:
        for r in pool.imap(one_seed, jobs):
            results.append(r)
            nom = r['res'][(models[0], 'nominal')]['rows']
            sel = nom[:, 0] >= a.settle
            print(f'[ekf_mc] run {r["seed"] + 1}/{a.runs}: NEES {nom[sel, 1].mean():6.2f}  '
                  f'RMSE_h {math.sqrt(np.mean(nom[sel, 2] ** 2 + nom[sel, 3] ** 2)):.3f} m  '
                  f'({r["wall"]:.1f} s)', flush=True)
    N = a.runs
    m = models[0]
    S = {v: summarize(results, m, v, a.settle, N) for v in VARIANTS}
    nom, drop = S['nominal'], S['dropout']
    w_before = window(nom, (DROPOUT[0] - 20, DROPOUT[0]))
    w_drop_nom = window(nom, DROPOUT)
    w_drop = window(drop, DROPOUT)
    w_rec = window(drop, RECOVERY)
    w_rec_nom = window(nom, RECOVERY)
    jump, crossings, est_jump = heading_jump(nom)
    acc_rms = np.mean([r['acc_rms'] for r in results], axis=0)
    acc_max = np.max([r['acc_max'] for r in results], axis=0)
    rep = dict(
        model=m, runs=N, duration_s=a.duration, settle_s=a.settle, model_error=a.model_error,
        n_states=nom['n_states'], labels=list(results[0]['res'][(m, 'nominal')]['labels']),
        nees_avg=nom['nees_avg'], nees_band=nom['nees_band'],
        nees_frac_in_band=nom['nees_frac_in_band'], nees_per_state=nom['nees_per_state'],
        rmse_h_m=nom['rmse_h_m'], usbl_sigma_m=SIG_USBL[0],
        rmse_h_over_usbl_sigma=nom['rmse_h_m'] / SIG_USBL[0],
        rmse_states=nom['rmse_states'],
        rmse_outliers_m=S['outliers']['rmse_h_m'],
        rmse_outliers_ratio=S['outliers']['rmse_h_m'] / nom['rmse_h_m'],
        outliers_injected=S['outliers']['outliers'],
        outliers_rejected=S['outliers']['outliers_rejected'],
        usbl_rejections_outliers=S['outliers']['usbl_rejected'],
        usbl_rejections_nominal=nom['usbl_rejected'],
        nees_outliers_avg=S['outliers']['nees_avg'],
        rmse_delay_m=S['delay']['rmse_h_m'],
        rmse_delay_ratio=S['delay']['rmse_h_m'] / nom['rmse_h_m'],
        nees_delay_avg=S['delay']['nees_avg'], delay_replays=S['delay']['replays'],
        rmse_delay_uncompensated_m=S['delay_nocomp']['rmse_h_m'],
        rmse_delay_uncompensated_ratio=S['delay_nocomp']['rmse_h_m'] / nom['rmse_h_m'],
        nees_delay_uncompensated_avg=S['delay_nocomp']['nees_avg'],
        usbl_rejections_delay_uncompensated=S['delay_nocomp']['usbl_rejected'],
        dropout_window_s=list(DROPOUT),
        dropout_rmse_h_before_m=w_before['rmse_h_m'],
        dropout_sigma_h_before_m=w_before['sigma_h_m'],
        dropout_rmse_h_during_m=w_drop['rmse_h_m'],
        dropout_rmse_h_during_nominal_m=w_drop_nom['rmse_h_m'],
        dropout_sigma_h_end_m=w_drop['sigma_h_end_m'],
        dropout_sigma_h_nominal_m=w_drop_nom['sigma_h_end_m'],
        dropout_nees_avg=w_drop['nees_avg'],
        dropout_recovery_rmse_h_m=w_rec['rmse_h_m'],
        dropout_recovery_rmse_h_nominal_m=w_rec_nom['rmse_h_m'],
        dropout_recovery_sigma_h_m=w_rec['sigma_h_end_m'],
        heading_crossings_pm180=crossings, heading_error_max_change_deg=jump,
        heading_estimate_max_step_deg=est_jump,
        truth_accel_rms=acc_rms.tolist(), truth_accel_max=acc_max.tolist(),
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in CONFIGS[m].items()},
        wall_s=None)
    if len(models) > 1:
        o = models[1]
        on = summarize(results, o, 'nominal', a.settle, N)
        rep['compare'] = dict(
            model=o, n_states=on['n_states'], nees_avg=on['nees_avg'], nees_band=on['nees_band'],
            nees_frac_in_band=on['nees_frac_in_band'], nees_per_state=on['nees_per_state'],
            rmse_h_m=on['rmse_h_m'],
            config={k: (list(v) if isinstance(v, tuple) else v)
                    for k, v in CONFIGS[o].items()})
    rep['wall_s'] = time.monotonic() - t0
    plots(nom, drop, m, a.settle)
    checks = check(rep)
    rep['checks'] = checks
    with open(a.json, 'w') as f:
        json.dump(rep, f, indent=1)
    print_report(rep)
    if not a.no_md:
        write_md(rep, a)
    return 0


def check(r):
    lo, hi = r['nees_band']
    dlo, dhi = r['nees_band']
    return {
        'consistency: average NEES in the 95 % band': lo <= r['nees_avg'] <= hi,
        'accuracy: RMSE_h <= 0.4 x USBL sigma': r['rmse_h_m'] <= 0.4 * r['usbl_sigma_m'],
        'outliers: RMSE degrades <= 10 %, rejections counted':
            r['rmse_outliers_ratio'] <= 1.10 and r['outliers_rejected'] > 0,
        'delay 1 s compensated: RMSE within 15 %': r['rmse_delay_ratio'] <= 1.15,
        'delay 1 s uncompensated: measurably worse':
            r['rmse_delay_uncompensated_ratio'] > r['rmse_delay_ratio'] * 1.1,
        'DVL dropout: error and sigma grow': (r['dropout_rmse_h_during_m'] >
                                              r['dropout_rmse_h_during_nominal_m']
                                              and r['dropout_sigma_h_end_m'] >
                                              1.2 * r['dropout_sigma_h_nominal_m']),
        'DVL dropout: NEES stays in the band': dlo <= r['dropout_nees_avg'] <= dhi,
        'DVL dropout: recovers': r['dropout_recovery_rmse_h_m'] <=
            1.15 * r['dropout_recovery_rmse_h_nominal_m'],
        'heading through +-180 without a jump': r['heading_crossings_pm180'] > 0 and
            r['heading_error_max_change_deg'] < 2.0,
    }


def print_report(r):
    print(f'\n[ekf_mc] {r["runs"]} runs x {r["duration_s"]:.0f} s, model {r["model"]} '
          f'({r["n_states"]} states), wall {r["wall_s"]:.0f} s')
    print(f'  NEES avg {r["nees_avg"]:.2f}  band [{r["nees_band"][0]:.2f}, '
          f'{r["nees_band"][1]:.2f}]  (fraction of samples in band {r["nees_frac_in_band"]:.2f})')
    print('  NEES per state ' + ' '.join(f'{l}:{v:.2f}' for l, v in
                                         zip(r['labels'], r['nees_per_state'])))
    print(f'  RMSE_h {r["rmse_h_m"]:.3f} m = {r["rmse_h_over_usbl_sigma"]:.2f} x USBL sigma '
          f'{r["usbl_sigma_m"]} m (target <= 0.4)')
    print(f'  outliers: ratio {r["rmse_outliers_ratio"]:.3f} (<= 1.10), rejected '
          f'{r["outliers_rejected"]}/{r["outliers_injected"]}')
    print(f'  delay 1 s: compensated ratio {r["rmse_delay_ratio"]:.3f} (<= 1.15), '
          f'uncompensated {r["rmse_delay_uncompensated_ratio"]:.3f}')
    print(f'  dropout: RMSE_h during {r["dropout_rmse_h_during_m"]:.3f} m (nominal '
          f'{r["dropout_rmse_h_during_nominal_m"]:.3f}), sigma_h end {r["dropout_sigma_h_end_m"]:.3f}'
          f' m (nominal {r["dropout_sigma_h_nominal_m"]:.3f}), NEES {r["dropout_nees_avg"]:.2f}, '
          f'recovery RMSE_h {r["dropout_recovery_rmse_h_m"]:.3f} m (nominal '
          f'{r["dropout_recovery_rmse_h_nominal_m"]:.3f})')
    print(f'  heading: {r["heading_crossings_pm180"]} crossings of +-180, max error change '
          f'{r["heading_error_max_change_deg"]:.2f} deg')
    if 'compare' in r:
        c = r['compare']
        print(f'  compare {c["model"]} ({c["n_states"]} states): NEES {c["nees_avg"]:.2f} band '
              f'[{c["nees_band"][0]:.2f}, {c["nees_band"][1]:.2f}], RMSE_h {c["rmse_h_m"]:.3f} m, '
              '')
        print('    NEES per state ' + ' '.join(f'{v:.2f}' for v in c['nees_per_state']))
    print('  truth accel rms ' + ' '.join(f'{v:.3f}' for v in r['truth_accel_rms']) +
          '  max ' + ' '.join(f'{v:.3f}' for v in r['truth_accel_max']))
    for k, ok in r['checks'].items():
        print(f'  [{"PASS" if ok else "FAIL"}] {k}')


def write_md(r, a):
    c = r.get('compare')
    lines = [
        '# EKF Monte Carlo (issue 5)', '',
        f'Generated by `scripts/ekf_montecarlo.py --runs {r["runs"]} --json {os.path.relpath(a.json, ROOT)}` '
        f'({r["runs"]} seeded runs x {r["duration_s"]:.0f} s, evaluated every 0.5 s from '
        f'{r["settle_s"]:.0f} s; wall {r["wall_s"]:.0f} s). Truth: `Paper4DofPlant` of the vehicle '
        'file with a random 20-60 N current, PD(+I) on the true state, station keeping then a 6 m '
        'box with heading turns through +-180 deg, then station keeping. Sensors: USBL 1 Hz 0.15 m '
        '(0.30 m vertical), DVL 5 Hz 0.01 m/s, depth 10 Hz 0.02 m, compass 10 Hz 0.5 deg. '
        f'Truth model error vs the vehicle file: {r["model_error"]:.0%}.', '',
        f'Filter measured: **{r["model"]}**, {r["n_states"]} states {r["labels"]}, '
        f'config `{r["config"]}`.', '',
        '| must show | measured | target | ok |', '|---|---|---|---|',
    ]
    ck = r['checks']
    k = list(ck)
    lines += [
        f'| consistency | average NEES {r["nees_avg"]:.2f} (per-time average in band for '
        f'{r["nees_frac_in_band"]:.0%} of the samples) | [{r["nees_band"][0]:.2f}, '
        f'{r["nees_band"][1]:.2f}] | {ck[k[0]]} |',
        f'| accuracy | RMSE_h {r["rmse_h_m"]:.3f} m = {r["rmse_h_over_usbl_sigma"]:.2f} x sigma_USBL '
        f'| <= 0.40 x | {ck[k[1]]} |',
        f'| 5 % outliers 3-10 m | RMSE ratio {r["rmse_outliers_ratio"]:.3f}, rejected '
        f'{r["outliers_rejected"]}/{r["outliers_injected"]} (USBL rejections counted: '
        f'{r["usbl_rejections_outliers"]}; nominal {r["usbl_rejections_nominal"]}) | <= 1.10 | {ck[k[2]]} |',
        f'| USBL 1 s late, compensated | RMSE ratio {r["rmse_delay_ratio"]:.3f} (NEES '
        f'{r["nees_delay_avg"]:.2f}) | <= 1.15 | {ck[k[3]]} |',
        f'| USBL 1 s late, not compensated | RMSE ratio {r["rmse_delay_uncompensated_ratio"]:.3f} '
        f'(NEES {r["nees_delay_uncompensated_avg"]:.2f}, USBL rejected '
        f'{r["usbl_rejections_delay_uncompensated"]}) | measurably worse | {ck[k[4]]} |',
        f'| 20 s DVL dropout ({r["dropout_window_s"][0]:.0f}-{r["dropout_window_s"][1]:.0f} s) | '
        f'RMSE_h {r["dropout_rmse_h_during_m"]:.3f} m vs {r["dropout_rmse_h_during_nominal_m"]:.3f} '
        f'nominal; sigma_h at the end {r["dropout_sigma_h_end_m"]:.3f} m vs '
        f'{r["dropout_sigma_h_nominal_m"]:.3f} | grows | {ck[k[5]]} |',
        f'| dropout NEES | {r["dropout_nees_avg"]:.2f} (window average) | in band | {ck[k[6]]} |',
        f'| dropout recovery ({RECOVERY[0]:.0f}-{RECOVERY[1]:.0f} s) | RMSE_h {r["dropout_recovery_rmse_h_m"]:.3f} m vs '
        f'{r["dropout_recovery_rmse_h_nominal_m"]:.3f} nominal | recovers | {ck[k[7]]} |',
        f'| heading through +-180 | {r["heading_crossings_pm180"]} crossings, max change of '
        f'the heading error between samples {r["heading_error_max_change_deg"]:.2f} deg | no jump '
        f'| {ck[k[8]]} |',
        '| NaN / absurd measurements | unit tests `tests/unit/test_ekf_extended.py` | rejected '
        'with a reason, state unchanged | see tests |', '',
        'NEES per state (mean of e_i^2 / P_ii, 1 = consistent): ' +
        ', '.join(f'{l} {v:.2f}' for l, v in zip(r['labels'], r['nees_per_state'])) + '.', '',
        'Truth body accelerations, RMS over the runs [u v w r]: ' +
        ', '.join(f'{v:.3f}' for v in r['truth_accel_rms']) + '; max ' +
        ', '.join(f'{v:.3f}' for v in r['truth_accel_max']) + ' (m/s^2, rad/s^2).', '',
    ]
    if c:
        ok = c['nees_band'][0] <= c['nees_avg'] <= c['nees_band'][1]
        lines += [
            f'Comparison, **{c["model"]}** ({c["n_states"]} states, config `{c["config"]}`): '
            f'average NEES {c["nees_avg"]:.2f} in [{c["nees_band"][0]:.2f}, '
            f'{c["nees_band"][1]:.2f}]: {"in band" if ok else "OUT of band"}; RMSE_h '
            f'{c["rmse_h_m"]:.3f} m. NEES per state: ' +
            ', '.join(f'{v:.2f}' for v in c['nees_per_state']) + '.', '']
    lines += ['Plots: `ekf_errors.png` (error and 3-sigma of every state, run 0), '
              '`ekf_dropout_nees.png` (RMS error, sigma and average NEES over time, nominal and '
              'dropout).', '']
    with open(os.path.join(OUT, 'ekf.md'), 'w') as f:
        f.write('\n'.join(lines))


if __name__ == '__main__':
    sys.exit(main())
