#!/usr/bin/env python3
"""Monte Carlo consistency and accuracy of the EKF (rov_ekf.ekf.DpEkf), headless on the core.

Each run (seed k): the 4-DOF plant rov_sim.dynamics.Paper4DofPlant of the vehicle file, with a
random constant NED current force, is driven by a simple PD controller on the TRUE state (the
estimator is not in the loop, so every filter variant sees the same truth) through the
pseudo-inverse allocation. Schedule: station keeping, then a manoeuvre (a 6 m box with 0.25 m/s
legs and a heading turn through +-180 deg), then station keeping again. Sensors (own seeded
generator with the rov_sim `field` figures): USBL 1 Hz sigma 0.15 m (0.30 m vertical), DVL 5 Hz
0.01 m/s plus the `field` profile's DVL bias (a random walk of rov_sim FIELD_SPECS['dvl'].bias_rw
on u, v and w, from an initial value drawn with --dvl-bias-sigma0, default the profile's: none),
depth 10 Hz 0.02 m, compass 10 Hz 0.5 deg. The achieved wrench (B f of the applied
thrust) is the model-aided filter's input at 100 Hz.

Variants per run, same truth and noise: nominal; 5 % USBL outliers of 3-10 m; USBL delayed 1 s
(re-filtered at its stamp); USBL delayed 1 s, applied at arrival (no compensation); a 20 s DVL
dropout. NEES is evaluated every 0.5 s after `--settle` seconds on the full filter state.

    .venv/bin/python scripts/ekf_montecarlo.py --runs 50 --json docs/results/ekf.json
    .venv/bin/python scripts/ekf_montecarlo.py --runs 50 --dvl-bias-sigma0 0.003 --no-md \
        --json docs/results/ekf_bias0.json        # a DVL with an initial bias as well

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

from rov_ekf.ekf import (DEFAULT_ACCEL_SIGMA, DEFAULT_ACCEL_SIGMA_AIDED,  # noqa
                         DEFAULT_AIDED_RAMP_S, DEFAULT_YAW_ACCEL_SIGMA,  # noqa
                         DEPTH, DVL, EXTRA_CURRENT, EXTRA_DVL_BIAS, EXTRA_NONE,  # noqa
                         HEADING, KINEMATIC, MODEL_AIDED, USBL, DpEkf, wrap)
from rov_msgs_py.vehicle import load_vehicle  # noqa: E402
from rov_sim.dynamics import Paper4DofPlant  # noqa: E402
from rov_sim.sensors import FIELD_SPECS  # noqa: E402

OUT = os.path.join(ROOT, 'docs', 'results')
DT = 0.01
SIG_USBL = (0.15, 0.15, 0.30)
SIG_DVL = 0.01
SIG_DEPTH = 0.02
SIG_HDG = math.radians(0.5)
EVAL_EVERY = 50                         # frames (0.5 s)
#: the truth's DVL bias: the sim's `field` profile (random walk per component, m/s/sqrt(s);
#: initial sigma per component, m/s)
DVL_BIAS_RW = np.asarray(FIELD_SPECS['dvl'].bias_rw or (0.0,) * 3, dtype=float)
DVL_BIAS_SIGMA0 = np.asarray(FIELD_SPECS['dvl'].bias_sigma0 or (0.0,) * 3, dtype=float)
DELAY_S = 1.0
DROPOUT = (60.0, 80.0)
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


#: kinematic process noise = the defaults of rov_ekf (DpEkf, ekf_node SPECS, config/ekf.yaml);
#: derived from the truth in docs/results/ekf.md ("Process noise")
ACCEL_SIGMA = DEFAULT_ACCEL_SIGMA
YAW_ACCEL_SIGMA = DEFAULT_YAW_ACCEL_SIGMA
ACCEL_SIGMA_AIDED = DEFAULT_ACCEL_SIGMA_AIDED
AIDED_RAMP_S = DEFAULT_AIDED_RAMP_S

#: filter configurations (the tuned values; see docs/results/ekf.md for how). `kinematic` is the
#: EKF node's default (config/ekf.yaml): the kinematic model with the DVL bias states.
KINEMATIC_NO_BIAS = 'kinematic-no-dvl-bias'
_KIN = dict(process_model=KINEMATIC, accel_sigma=ACCEL_SIGMA, yaw_accel_sigma=YAW_ACCEL_SIGMA,
            accel_sigma_aided=ACCEL_SIGMA_AIDED, aided_ramp_s=AIDED_RAMP_S)
CONFIGS = {
    KINEMATIC: dict(_KIN, extra_states=EXTRA_DVL_BIAS),
    KINEMATIC_NO_BIAS: dict(_KIN, extra_states=EXTRA_NONE),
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


def simulate(seed, duration, model_error, dvl_bias_sigma0=None):
    """One truth run. The truth vector (every 0.5 s): eta (4), nu (4), the NED current force
    (2), the DVL bias on u and v (2)."""
    rng = np.random.default_rng([seed, 7])
    brng = np.random.default_rng([seed, 11])
    s0 = DVL_BIAS_SIGMA0 if dvl_bias_sigma0 is None else np.full(3, float(dvl_bias_sigma0))
    bias = s0 * brng.standard_normal(3)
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
            if k > 0:
                bias = bias + DVL_BIAS_RW * math.sqrt(20 * DT) * brng.standard_normal(3)
            meas.append((t, DVL, nu[:3] + bias + srng[DVL].standard_normal(3) * SIG_DVL,
                         np.eye(3) * SIG_DVL ** 2))
        if k % 10 == 0:
            meas.append((t, DEPTH, np.array([eta[2] + srng[DEPTH].standard_normal() * SIG_DEPTH]),
                         np.array([[SIG_DEPTH ** 2]])))
            meas.append((t, HEADING,
                         np.array([wrap(eta[3] + srng[HEADING].standard_normal() * SIG_HDG)]),
                         np.array([[SIG_HDG ** 2]])))
        if k % EVAL_EVERY == 0:
            truth.append((t, np.concatenate([eta, nu, tau_c, bias[:2]])))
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
    aided = cfg['process_model'] == MODEL_AIDED
    if aided:
        cfg['vehicle'] = load_vehicle()
    ekf = DpEkf(**cfg)
    feed = {USBL: ekf.update_usbl, DVL: ekf.update_dvl, DEPTH: ekf.update_depth,
            HEADING: ekf.update_heading}
    ev = events_for(sim, variant, seed, with_inputs=aided)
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
        elif ekf.extra_states == EXTRA_DVL_BIAS:
            xt_full[8:10] = xt[10:12]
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
    seed, duration, settle, models, model_error, dvl_bias_sigma0 = args
    t0 = time.monotonic()
    sim = simulate(seed, duration, model_error, dvl_bias_sigma0)
    out = {'seed': seed, 'acc_rms': sim['acc_rms'], 'acc_max': sim['acc_max'], 'res': {},
           'dv2': velocity_increments(sim, settle)}
    for m in models:
        vs = VARIANTS if m == models[0] else ('nominal',)
        for v in vs:
            out['res'][(m, v)] = run_filter(sim, v, m, seed, settle)
    out['wall'] = time.monotonic() - t0
    return out


#: horizons (s) of the equivalent white-acceleration density of the truth
Q_HORIZONS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


def velocity_increments(sim, settle):
    """Sum of squared truth velocity increments over each horizon T and their count (u v w r),
    from `settle` on: the equivalent white-noise density at T is sqrt(E[dv_T^2] / T), the
    process noise that makes a white-acceleration model's velocity spread match the truth's
    over T."""
    t = np.array([x[0] for x in sim['truth']])
    V = np.array([x[1][4:8] for x in sim['truth']])
    V = V[t >= settle]
    out = []
    for T in Q_HORIZONS:
        k = int(round(T / (EVAL_EVERY * DT)))
        d = V[k:] - V[:-k]
        out.append(((d ** 2).sum(axis=0).tolist(), int(d.shape[0])))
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


def window_per_state(d, w):
    t = d['t']
    s = (t >= w[0]) & (t < w[1])
    A, n = d['A'], d['n_states']
    return np.mean((A[:, s, 2:2 + n] / A[:, s, 2 + n:2 + 2 * n]) ** 2, axis=(0, 1)).tolist()


def window(d, w):
    t = d['t']
    s = (t >= w[0]) & (t < w[1])
    A = d['A']
    eh2 = A[:, s, 2] ** 2 + A[:, s, 3] ** 2
    n = d['n_states']
    sh = np.sqrt(A[:, s, 2 + n] ** 2 + A[:, s, 3 + n] ** 2)
    return dict(rmse_h_m=float(np.sqrt(eh2.mean())), sigma_h_m=float(sh.mean()),
                sigma_h_end_m=float(sh[:, -1].mean()), nees_avg=float(d['nees_t'][s].mean()))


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
    sm = lambda v: np.convolve(v, ker, mode='full')[:len(v)]   # trailing average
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
    w = (t >= DROPOUT[1] + RECOVERY_WITHIN_S)
    return dict(recovery_time_s=t_rec, recovery_time_err_s=t_e, recovery_time_sigma_s=t_s,
                rmse_after=float(np.sqrt(out['drop'][0][w].mean())),
                rmse_after_nom=float(np.sqrt(out['nom'][0][w].mean())),
                sigma_after=float(out['drop'][1][w].mean()),
                sigma_after_nom=float(out['nom'][1][w].mean()),
                err_ratio_peak=float(np.max(re[after])), window=[DROPOUT[1] + RECOVERY_WITHIN_S,
                                                               float(t[-1])])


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
    step = wr(np.diff(est, axis=1)) - wr(np.diff(tru, axis=1))        # runs x (T-1)
    epsi = A[:, :, 2 + 3]
    cross = np.abs(np.diff(tru, axis=1)) > math.pi                       # runs x (T-1)
    near = np.zeros_like(epsi, dtype=bool)
    kk = int(round(CROSSING_NEAR_S / (EVAL_EVERY * DT)))
    for i, j in zip(*np.nonzero(cross)):
        near[i, max(0, j - kk + 1):j + kk + 2] = True
    near_step = near[:, :-1] & near[:, 1:]
    sel = t >= 0.0
    in_range = bool(np.all((est > -math.pi - 1e-12) & (est <= math.pi + 1e-12)))
    return dict(
        crossings=int(cross.sum()), estimate_in_range=in_range,
        step_max_deg=math.degrees(float(np.max(np.abs(step)))),
        step_max_near_deg=math.degrees(float(np.max(np.abs(step[near_step])))),
        step_max_elsewhere_deg=math.degrees(float(np.max(np.abs(step[~near_step])))),
        step_rms_deg=math.degrees(float(np.sqrt(np.mean(step ** 2)))),
        err_rms_near_deg=math.degrees(float(np.sqrt(np.mean(epsi[near] ** 2)))),
        err_max_near_deg=math.degrees(float(np.max(np.abs(epsi[near])))),
        err_rms_deg=math.degrees(float(np.sqrt(np.mean(epsi[:, sel] ** 2)))),
        err_max_deg=math.degrees(float(np.max(np.abs(epsi[:, sel])))))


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
    ap.add_argument('--duration', type=float, default=140.0)
    ap.add_argument('--settle', type=float, default=20.0, help='evaluate from this time (s)')
    ap.add_argument('--model', choices=tuple(CONFIGS), default=KINEMATIC,
                    help='the filter all figures are measured on (kinematic = the node default, '
                    'with the DVL bias states)')
    ap.add_argument('--compare', action='store_true', default=True,
                    help='also run the other filter configurations (nominal only)')
    ap.add_argument('--no-compare', dest='compare', action='store_false')
    ap.add_argument('--model-error', type=float, default=0.0,
                    help='relative 1-sigma error of M, D_l, D_n of the truth vs the file')
    ap.add_argument('--dvl-bias-sigma0', type=float, default=None,
                    help='initial DVL bias sigma of the truth (m/s; default: the field '
                    'profile\'s)')
    ap.add_argument('--jobs', type=int, default=max(1, os.cpu_count() or 1))
    ap.add_argument('--no-md', action='store_true',
                    help='do not write docs/results/ekf.md or its PNGs')
    a = ap.parse_args()
    os.makedirs(OUT, exist_ok=True)
    models = [a.model] + ([m for m in CONFIGS if m != a.model] if a.compare else [])
    t0 = time.monotonic()
    jobs = [(s, a.duration, a.settle, models, a.model_error, a.dvl_bias_sigma0)
            for s in range(a.runs)]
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
    rec = recovery(drop, nom)
    hd = heading_check(nom)
    acc_rms = np.mean([r['acc_rms'] for r in results], axis=0)
    q_eq = []
    for j, T in enumerate(Q_HORIZONS):
        s2 = np.sum([r['dv2'][j][0] for r in results], axis=0)
        cnt = sum(r['dv2'][j][1] for r in results)
        q_eq.append(np.sqrt(s2 / cnt / T).tolist())
    acc_max = np.max([r['acc_max'] for r in results], axis=0)
    rep = dict(
        model=m, runs=N, duration_s=a.duration, settle_s=a.settle, model_error=a.model_error,
        truth_dvl_bias_rw=DVL_BIAS_RW.tolist(),
        truth_dvl_bias_sigma0=(DVL_BIAS_SIGMA0.tolist() if a.dvl_bias_sigma0 is None
                               else [a.dvl_bias_sigma0] * 3),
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
        dropout_nees_per_state=window_per_state(drop, DROPOUT),
        dropout_recovery_def=dict(tol=RECOVERY_TOL, smooth_s=RECOVERY_SMOOTH_S,
                                  within_s=RECOVERY_WITHIN_S),
        dropout_recovery_time_s=rec['recovery_time_s'],
        dropout_recovery_time_error_s=rec['recovery_time_err_s'],
        dropout_recovery_time_sigma_s=rec['recovery_time_sigma_s'],
        dropout_recovery_err_ratio_peak=rec['err_ratio_peak'],
        dropout_recovery_window_s=rec['window'],
        dropout_recovery_rmse_h_m=rec['rmse_after'],
        dropout_recovery_rmse_h_nominal_m=rec['rmse_after_nom'],
        dropout_recovery_sigma_h_m=rec['sigma_after'],
        dropout_recovery_sigma_h_nominal_m=rec['sigma_after_nom'],
        heading_crossings_pm180=hd['crossings'],
        heading_estimate_in_range=hd['estimate_in_range'],
        heading_step_max_deg=hd['step_max_deg'],
        heading_step_max_near_crossing_deg=hd['step_max_near_deg'],
        heading_step_max_elsewhere_deg=hd['step_max_elsewhere_deg'],
        heading_step_rms_deg=hd['step_rms_deg'],
        heading_err_rms_near_crossing_deg=hd['err_rms_near_deg'],
        heading_err_max_near_crossing_deg=hd['err_max_near_deg'],
        heading_err_rms_deg=hd['err_rms_deg'], heading_err_max_deg=hd['err_max_deg'],
        truth_accel_rms=acc_rms.tolist(), truth_accel_max=acc_max.tolist(),
        truth_white_equiv_horizons_s=list(Q_HORIZONS), truth_white_equiv_sigma=q_eq,
        config={k: (list(v) if isinstance(v, tuple) else v) for k, v in CONFIGS[m].items()},
        wall_s=None)
    rep['compare'] = []
    for o in models[1:]:
        on = summarize(results, o, 'nominal', a.settle, N)
        rep['compare'].append(dict(
            model=o, n_states=on['n_states'], nees_avg=on['nees_avg'], nees_band=on['nees_band'],
            nees_frac_in_band=on['nees_frac_in_band'], nees_per_state=on['nees_per_state'],
            rmse_h_m=on['rmse_h_m'], labels=list(results[0]['res'][(o, 'nominal')]['labels']),
            config={k: (list(v) if isinstance(v, tuple) else v)
                    for k, v in CONFIGS[o].items()}))
    rep['wall_s'] = time.monotonic() - t0
    if not a.no_md:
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
        f'DVL dropout: recovers (error and sigma within {RECOVERY_TOL:.0%} of nominal '
        f'<= {RECOVERY_WITHIN_S:.0f} s after)':
            r['dropout_recovery_time_s'] <= RECOVERY_WITHIN_S,
        # a wrap bug steps by tens to ~360 deg; no jump = the steps near the crossings are no
        # larger than elsewhere (the error's own noise) and the error there is not larger
        'heading through +-180 without a jump': r['heading_crossings_pm180'] > 0 and
            r['heading_estimate_in_range'] and
            r['heading_step_max_near_crossing_deg'] <= r['heading_step_max_elsewhere_deg'] and
            r['heading_err_rms_near_crossing_deg'] <= 1.5 * r['heading_err_rms_deg'],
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
          f'recovered {r["dropout_recovery_time_s"]:.1f} s after (error '
          f'{r["dropout_recovery_time_error_s"]:.1f}, sigma {r["dropout_recovery_time_sigma_s"]:.1f}; '
          f'target <= {RECOVERY_WITHIN_S:.0f}), RMSE_h {r["dropout_recovery_window_s"][0]:.0f}-{r["dropout_recovery_window_s"][1]:.0f}'
          f' s {r["dropout_recovery_rmse_h_m"]:.3f} m (nominal '
          f'{r["dropout_recovery_rmse_h_nominal_m"]:.3f}), sigma_h {r["dropout_recovery_sigma_h_m"]:.3f}'
          f' (nominal {r["dropout_recovery_sigma_h_nominal_m"]:.3f})')
    print('  dropout NEES per state ' + ' '.join(f'{l}:{v:.2f}' for l, v in
                                                 zip(r['labels'], r['dropout_nees_per_state'])))
    print(f'  heading: {r["heading_crossings_pm180"]} crossings of +-180, estimate in (-pi, pi] '
          f'{r["heading_estimate_in_range"]}; max step wrap(d est) - wrap(d truth) '
          f'{r["heading_step_max_deg"]:.2f} deg (near crossings '
          f'{r["heading_step_max_near_crossing_deg"]:.2f}, elsewhere '
          f'{r["heading_step_max_elsewhere_deg"]:.2f}, rms {r["heading_step_rms_deg"]:.2f}); error rms '
          f'{r["heading_err_rms_near_crossing_deg"]:.2f} near / {r["heading_err_rms_deg"]:.2f} deg all, '
          f'max {r["heading_err_max_near_crossing_deg"]:.2f} near / {r["heading_err_max_deg"]:.2f}')
    for c in r.get('compare', []):
        print(f'  compare {c["model"]} ({c["n_states"]} states): NEES {c["nees_avg"]:.2f} band '
              f'[{c["nees_band"][0]:.2f}, {c["nees_band"][1]:.2f}], RMSE_h {c["rmse_h_m"]:.3f} m')
        print('    NEES per state ' + ' '.join(f'{l}:{v:.2f}' for l, v in
                                             zip(c['labels'], c['nees_per_state'])))
    print('  truth accel rms ' + ' '.join(f'{v:.3f}' for v in r['truth_accel_rms']) +
          '  max ' + ' '.join(f'{v:.3f}' for v in r['truth_accel_max']))
    for k, ok in r['checks'].items():
        print(f'  [{"PASS" if ok else "FAIL"}] {k}')


def dvl_bias_section(r):
    """The DVL bias states: why they are the default, and the same Monte Carlo with an initial
    DVL bias (docs/results/ekf_bias0.json, when it has been run)."""
    lines = [
        '## DVL bias states (the default filter)', '',
        'The `field` DVL (rov_sim) has a bias that walks at '
        f'{r["truth_dvl_bias_rw"][0]:g} m/s/sqrt(s); the truth above has it. The default filter '
        '(`extra_states: dvl_bias`, rov_ekf.ekf.DEFAULT_DVL_BIAS_RW / DEFAULT_DVL_BIAS_SIGMA0: '
        'that random walk as the bias stability, 3 mm/s initial sigma, a calibrated DVL\'s '
        'residual bias and ~1 deg misalignment at 0.2 m/s) carries the horizontal bias as two '
        'body-frame states; `kinematic-no-dvl-bias` in the comparisons is the same filter '
        'without them. Over 140 s the bias stays small, so both have about the same RMSE, but the '
        'filter without the states is overconfident in N and E (per-state NEES above); over a '
        '300 s station keeping the unmodelled bias makes the estimate lag the USBL (closed loop: '
        'docs/results/table2.md and plant.md).', '']
    path = os.path.join(OUT, 'ekf_bias0.json')
    if not os.path.exists(path):
        return lines
    with open(path) as f:
        b = json.load(f)
    rows = [('default (`kinematic`, DVL bias states)', b)] + [
        (f'`{c["model"]}`', c) for c in b.get('compare', [])]
    lines += [
        f'The same {b["runs"]} runs with an initial DVL bias of sigma '
        f'{b["truth_dvl_bias_sigma0"][0]:g} m/s per component as well (`--dvl-bias-sigma0 '
        f'{b["truth_dvl_bias_sigma0"][0]:g}`, docs/results/ekf_bias0.json):', '',
        '| filter | states | average NEES | 95 % band | RMSE_h (m) |', '|---|---|---|---|---|']
    lines += [f'| {name} | {d["n_states"]} | {d["nees_avg"]:.2f} | [{d["nees_band"][0]:.2f}, '
              f'{d["nees_band"][1]:.2f}] | {d["rmse_h_m"]:.3f} |' for name, d in rows]
    return lines + ['']


def write_md(r, a):
    lines = [
        '# EKF Monte Carlo (issue 5)', '',
        f'Generated by `scripts/ekf_montecarlo.py --runs {r["runs"]} --json {os.path.relpath(a.json, ROOT)}` '
        f'({r["runs"]} seeded runs x {r["duration_s"]:.0f} s, evaluated every 0.5 s from '
        f'{r["settle_s"]:.0f} s; wall {r["wall_s"]:.0f} s). Truth: `Paper4DofPlant` of the vehicle '
        'file with a random 20-60 N current, PD(+I) on the true state, station keeping then a 6 m '
        'box with heading turns through +-180 deg, then station keeping. Sensors: USBL 1 Hz 0.15 m '
        '(0.30 m vertical), DVL 5 Hz 0.01 m/s plus a bias (random walk '
        f'{r["truth_dvl_bias_rw"][0]:g} m/s/sqrt(s) per component, the sim\'s field profile; '
        f'initial sigma {r["truth_dvl_bias_sigma0"][0]:g} m/s), depth 10 Hz 0.02 m, compass '
        '10 Hz 0.5 deg. '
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
        f'| dropout recovery | error and sigma back within {RECOVERY_TOL:.0%} of the nominal run '
        f'(same truth and noise; run-averaged, {RECOVERY_SMOOTH_S:g} s trailing mean) and staying '
        f'there: {r["dropout_recovery_time_s"]:.1f} s after the dropout (error '
        f'{r["dropout_recovery_time_error_s"]:.1f} s, sigma {r["dropout_recovery_time_sigma_s"]:.1f} s); then '
        f'({r["dropout_recovery_window_s"][0]:.0f}-{r["dropout_recovery_window_s"][1]:.0f} s) RMSE_h '
        f'{r["dropout_recovery_rmse_h_m"]:.3f} m vs {r["dropout_recovery_rmse_h_nominal_m"]:.3f}, sigma_h '
        f'{r["dropout_recovery_sigma_h_m"]:.3f} vs {r["dropout_recovery_sigma_h_nominal_m"]:.3f} nominal '
        f'| <= {RECOVERY_WITHIN_S:.0f} s (the ~30-fix USBL averaging time of the nominal filter) | {ck[k[7]]} |',
        f'| heading through +-180 | {r["heading_crossings_pm180"]} crossings; largest step of the '
        f'wrapped estimate minus the wrapped truth step between 0.5 s outputs '
        f'{r["heading_step_max_deg"]:.2f} deg (within {CROSSING_NEAR_S:g} s of a crossing '
        f'{r["heading_step_max_near_crossing_deg"]:.2f}, elsewhere '
        f'{r["heading_step_max_elsewhere_deg"]:.2f}; a wrap bug gives tens to ~360); heading error '
        f'RMS {r["heading_err_rms_near_crossing_deg"]:.2f} deg near the crossings vs '
        f'{r["heading_err_rms_deg"]:.2f} overall (max {r["heading_err_max_near_crossing_deg"]:.2f} vs '
        f'{r["heading_err_max_deg"]:.2f}); estimate always in (-180, 180]: '
        f'{r["heading_estimate_in_range"]} | no jump: steps near the crossings no larger than '
        f'elsewhere, error near them <= 1.5 x overall | {ck[k[8]]} |',
        '| NaN / absurd measurements | unit tests `tests/unit/test_ekf_extended.py` | rejected '
        'with a reason, state unchanged | see tests |', '',
        'NEES per state (mean of e_i^2 / P_ii, 1 = consistent): ' +
        ', '.join(f'{l} {v:.2f}' for l, v in zip(r['labels'], r['nees_per_state'])) + '.', '',
        'Dropout-window NEES per state: ' + ', '.join(
            f'{l} {v:.2f}' for l, v in zip(r['labels'], r['dropout_nees_per_state'])) + '.', '',
        '## Process noise', '',
        'White-acceleration density of the truth that reproduces its velocity spread over a '
        'horizon T, sqrt(E[(nu(t+T) - nu(t))^2] / T), over all runs [u v w (m/s^2/sqrt(Hz)), r '
        '(rad/s^2/sqrt(Hz))]:', '',
        '| T (s) | u | v | w | r |', '|---|---|---|---|---|'] + [
        f'| {T:g} | ' + ' | '.join(f'{v:.4f}' for v in q) + ' |'
        for T, q in zip(r['truth_white_equiv_horizons_s'], r['truth_white_equiv_sigma'])] + [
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
        'Truth body accelerations, RMS over the runs [u v w r]: ' +
        ', '.join(f'{v:.3f}' for v in r['truth_accel_rms']) + '; max ' +
        ', '.join(f'{v:.3f}' for v in r['truth_accel_max']) + ' (m/s^2, rad/s^2).', '',
    ]
    for c in r.get('compare', []):
        ok = c['nees_band'][0] <= c['nees_avg'] <= c['nees_band'][1]
        lines += [
            f'Comparison, **{c["model"]}** ({c["n_states"]} states, config `{c["config"]}`): '
            f'average NEES {c["nees_avg"]:.2f} in [{c["nees_band"][0]:.2f}, '
            f'{c["nees_band"][1]:.2f}]: {"in band" if ok else "OUT of band"}; RMSE_h '
            f'{c["rmse_h_m"]:.3f} m. NEES per state: ' +
            ', '.join(f'{l} {v:.2f}' for l, v in zip(c['labels'], c['nees_per_state'])) + '.',
            '']
    lines += dvl_bias_section(r)
    lines += ['Plots: `ekf_errors.png` (error and 3-sigma of every state, run 0), '
              '`ekf_dropout_nees.png` (RMS error, sigma and average NEES over time, nominal and '
              'dropout).', '']
    with open(os.path.join(OUT, 'ekf.md'), 'w') as f:
        f.write('\n'.join(lines))


if __name__ == '__main__':
    sys.exit(main())
