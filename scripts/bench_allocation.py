#!/usr/bin/env python3
"""Benchmark of the thrust allocation (issue 7, "Thrust allocation that respects the thrusters").

Measures, with the allocator configured as in rov_dp_controller/config/allocator.yaml
(dof_priority, dof_weights) and the vehicle file rov_msgs_py/config/argus_mini.yaml:

1. feasible_max_rel_err: 10,000 random feasible wrenches (tau = B f, f uniform within the
   thruster limits): max ||B f_alloc - tau|| / ||tau|| of 'bounded-lsq'.
2. 10,000 random infeasible wrenches (classified by scipy's bounded least squares, an independent
   solver): the error in the allocator's priority-weighted norm (Allocator.weighted_error) against
   clip-after-pseudo-inverse ('pseudo-inverse' with its common scale factor):
   infeasible_never_worse, infeasible_mean_improvement (mean of 1 - e_blsq / e_pinv); and the
   priority-1 DOFs (depth, heading) met exactly whenever they are feasible alone (checked with
   scipy on the priority rows only): priority_feasible_alone / priority_met, plus the largest
   excess of the level-1 error over scipy's level-1 optimum (lexicographic exactness).
3. slew limit measured on the output of the whole node path (AllocationPipeline) for a step
   command at 10, 50 and 200 Hz command rates: slew_rate_measured_per_s {hz: rate}.
4. alloc_median_us: median wall time of one bounded-lsq allocation over all 20,000 wrenches
   (also per set and the 99th percentile).

    .venv/bin/python scripts/bench_allocation.py [--json FILE] [--md docs/results/allocation.md]
                                                 [-n N] [--seed N]
"""

import json
import os
import sys
import time

import cli_common as cli
import numpy as np
import yaml
from scipy.optimize import lsq_linear

from rov_dp_controller.allocation import AllocationPipeline, make_allocator
from rov_msgs_py.vehicle import load_vehicle

ROOT = cli.ROOT
SRC = os.path.join(ROOT, 'ros2_ws', 'src')
CONFIG = os.path.join(SRC, 'rov_dp_controller', 'config', 'allocator.yaml')
MD = os.path.join(cli.RESULTS, 'allocation.md')


def _config():
    with open(CONFIG) as f:
        d = yaml.safe_load(f)
    return next(iter(d.values()))['ros__parameters']


def _lsq(A, b, lo, hi):
    return lsq_linear(A, b, bounds=(lo, hi), method='bvls', tol=1e-13, lsq_solver='exact')


def run(n=10_000, seed=7):
    p = _config()
    veh = load_vehicle()
    B, lo, hi = veh.B, veh.f_min, veh.f_max
    kw = dict(priority=p['dof_priority'], weights=p['dof_weights'])
    blsq = make_allocator('bounded-lsq', B, lo, hi, **kw)
    pinv = make_allocator('pseudo-inverse', B, lo, hi, **kw)
    rng = np.random.default_rng(seed)
    out = {
        'vehicle': veh.name,
        'dof_priority': list(p['dof_priority']),
        'dof_weights': list(p['dof_weights']),
        'n_feasible': n,
        'n_infeasible': n,
    }

    # 1. feasible
    feas = [B @ (rng.uniform(lo, hi) * rng.uniform(0.0, 1.0)) for _ in range(n)]
    rel, viol = [], 0.0
    for tau in feas:
        f = blsq.allocate(tau).f
        rel.append(np.linalg.norm(B @ f - tau) / max(np.linalg.norm(tau), 1e-12))
        viol = max(viol, float(np.max(np.maximum(f - hi, lo - f))))
    out['feasible_max_rel_err'] = float(max(rel))
    out['feasible_max_bound_violation_n'] = max(viol, 0.0)

    # 2. infeasible
    w = np.asarray(p['dof_weights'], dtype=float)
    lvl1 = np.flatnonzero(np.asarray(p['dof_priority']) == min(p['dof_priority']))
    span = np.abs(B).sum(axis=1) * np.maximum(hi, -lo).max()  # rough per-DOF reach
    infe = []
    while len(infe) < n:
        if rng.uniform() < 0.5:
            tau = rng.uniform(-1.0, 1.0, 4) * span * rng.uniform(0.3, 1.5)
        else:
            tau = B @ rng.uniform(lo, hi) * rng.uniform(1.02, 3.0)
        r = _lsq(B, tau, lo, hi)
        if np.linalg.norm(r.fun) > 1e-6 * np.linalg.norm(tau):
            infe.append(tau)
    e_b, e_p, never_worse = [], [], True
    feas_alone = met = 0
    lvl1_excess = 0.0
    for tau in infe:
        fb, fp = blsq.allocate(tau).f, pinv.allocate(tau).f
        eb, ep = blsq.weighted_error(tau, fb), pinv.weighted_error(tau, fp)
        e_b.append(eb)
        e_p.append(ep)
        if eb > ep * (1.0 + 1e-9) + 1e-9:
            never_worse = False
        r1 = _lsq(w[lvl1, None] * B[lvl1], w[lvl1] * tau[lvl1], lo, hi)
        e1_ref = float(np.linalg.norm(r1.fun))
        e1 = float(blsq.level_errors(tau, fb)[0])
        scale1 = max(float(np.linalg.norm(w[lvl1] * tau[lvl1])), 1.0)
        lvl1_excess = max(lvl1_excess, (e1 - e1_ref) / scale1)
        if e1_ref <= 1e-9 * scale1:
            feas_alone += 1
            met += e1 <= 1e-6 * scale1
    e_b, e_p = np.array(e_b), np.array(e_p)
    out['infeasible_never_worse'] = bool(never_worse)
    out['infeasible_mean_improvement'] = float(np.mean(1.0 - e_b / e_p))
    out['infeasible_min_improvement'] = float(np.min(1.0 - e_b / e_p))
    out['priority_feasible_alone'] = int(feas_alone)
    out['priority_met'] = int(met)
    out['priority_level1_max_excess_rel'] = float(lvl1_excess)

    # 3. slew on the output of the node's path
    rates = {}
    tau_step = np.array([400.0, 0.0, 200.0, 0.0])  # saturating: targets |u| = 1
    for hz in (10, 50, 200):
        pipe = AllocationPipeline(
            make_allocator('bounded-lsq', B, lo, hi, **kw), float(p['slew_rate']), p['max_wrench']
        )
        dt = 1.0 / hz
        ts, us = [], []
        for k in range(int(round(1.0 / dt)) + 1):  # 1 s of commands
            t = 1000.0 + k * dt
            u, _, reason = pipe.step(t, tau_step)
            assert reason is None
            ts.append(t)
            us.append(u)
        ts, us = np.array(ts), np.array(us)
        target = pipe.alloc.normalize(pipe.alloc.allocate(tau_step).f)
        j = int(np.argmax(np.abs(target)))
        ramp = np.abs(us[:, j]) < abs(target[j]) - 1e-12  # still slewing
        kk = np.flatnonzero(ramp)
        k1 = kk[-1]
        rates[str(hz)] = float(abs(us[k1, j] - us[0, j]) / (ts[k1] - ts[0]))
        rates[f'{hz}_max_step'] = float(np.max(np.abs(np.diff(us, axis=0))) / dt)
    out['slew_rate_configured_per_s'] = float(p['slew_rate'])
    out['slew_rate_measured_per_s'] = {k: v for k, v in rates.items() if '_' not in k}
    out['slew_rate_max_step_per_s'] = {k.split('_')[0]: v for k, v in rates.items() if '_' in k}
    out['slew_within_1pct'] = bool(
        all(abs(v / p['slew_rate'] - 1.0) <= 0.01 for k, v in rates.items())
    )

    # 4. timing
    def times(alloc, taus, reps=1):
        ts = []
        for _ in range(reps):
            for tau in taus:
                t0 = time.perf_counter()
                alloc.allocate(tau)
                ts.append(time.perf_counter() - t0)
        return np.array(ts) * 1e6

    for a in (blsq, pinv):  # warm up
        times(a, feas[:200] + infe[:200])
    tf, ti = times(blsq, feas), times(blsq, infe)
    out['alloc_median_us'] = float(np.median(np.concatenate([tf, ti])))
    out['alloc_median_us_feasible'] = float(np.median(tf))
    out['alloc_median_us_infeasible'] = float(np.median(ti))
    out['alloc_p99_us_infeasible'] = float(np.percentile(ti, 99))
    out['pinv_median_us'] = float(np.median(times(pinv, feas + infe)))
    out['scipy_lsq_linear_median_us'] = float(
        np.median([_t(lambda tau=tau: _lsq(B, tau, lo, hi)) for tau in infe[:500]])
    )
    out['pass'] = bool(
        out['feasible_max_rel_err'] <= 1e-6
        and out['infeasible_never_worse']
        and out['infeasible_mean_improvement'] >= 0.30
        and out['priority_met'] == out['priority_feasible_alone']
        and out['slew_within_1pct']
        and out['alloc_median_us'] <= 200.0
    )
    return out


def _t(fn):
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e6


def markdown(r) -> str:
    sl = r['slew_rate_measured_per_s']
    mx = r['slew_rate_max_step_per_s']
    ok = lambda b: 'yes' if b else '**NO**'  # noqa: E731
    return f"""# Thrust allocation: measured (issue 7)

Written by `scripts/bench_allocation.py` (vehicle `{r['vehicle']}`, allocator `bounded-lsq`,
`dof_priority` {r['dof_priority']} for [X, Y, Z, N] (1 = first: depth and heading, then
surge/sway), `dof_weights` {r['dof_weights']}). Reference solver for the checks: scipy
`lsq_linear` (BVLS), independent of the allocator. Timing is wall time on this machine.

| claim | required | measured | holds |
|---|---|---|---|
| 10,000 feasible wrenches reproduced (max relative error) | <= 1e-6 | {r['feasible_max_rel_err']:.2e} | {ok(r['feasible_max_rel_err'] <= 1e-6)} |
| 10,000 infeasible: priority-weighted error never above clip-after-pseudo-inverse | true | {str(r['infeasible_never_worse']).lower()} | {ok(r['infeasible_never_worse'])} |
| 10,000 infeasible: mean error improvement over clip-after-pseudo-inverse | >= 30 % | {100 * r['infeasible_mean_improvement']:.1f} % (min {100 * r['infeasible_min_improvement']:.1f} %) | {ok(r['infeasible_mean_improvement'] >= 0.3)} |
| priority DOFs met exactly when feasible alone | all | {r['priority_met']} of {r['priority_feasible_alone']} | {ok(r['priority_met'] == r['priority_feasible_alone'])} |
| slew on the output at 10 / 50 / 200 Hz (1/s) | {r['slew_rate_configured_per_s']} +- 1 % | {sl['10']:.4f} / {sl['50']:.4f} / {sl['200']:.4f} | {ok(r['slew_within_1pct'])} |
| median time of one allocation (all 20,000) | <= 200 us | {r['alloc_median_us']:.1f} us | {ok(r['alloc_median_us'] <= 200)} |

Details:
- thrust limits: largest bound violation over the feasible set {r['feasible_max_bound_violation_n']:.1e} N;
  level-1 error above scipy's level-1-only optimum: at most {r['priority_level1_max_excess_rel']:.1e} (relative).
- the priority-weighted norm is `Allocator.weighted_error`: ||diag(w_j s_j) (B f - tau)||,
  s_j = 1000 for the priority-1 DOFs (1 for the last level); the allocator itself is exactly
  lexicographic (level 1 first, level 2 within it, then minimum thrust norm).
- largest single-step slew rate on the output: {mx['10']:.4f} / {mx['50']:.4f} / {mx['200']:.4f} 1/s.
- timing: feasible (fast path) median {r['alloc_median_us_feasible']:.1f} us, infeasible
  (candidate enumeration) median {r['alloc_median_us_infeasible']:.1f} us, 99th percentile
  {r['alloc_p99_us_infeasible']:.1f} us; pseudo-inverse {r['pinv_median_us']:.1f} us; scipy
  `lsq_linear` (BVLS, one level only) {r['scipy_lsq_linear_median_us']:.0f} us.

How it works (`rov_dp_controller/allocation.py`): fast path when pinv(B) tau is within the
limits (then it is the exact, minimum-norm answer); otherwise B splits into independent blocks
(heave on thrusters 5-6, surge/sway/yaw on 1-4) and each block's exact lexicographic optimum is
picked among its 3^n precomputed active-set candidates (affine maps of tau), in one batched
product. Output path (`AllocationPipeline`): validate (NaN / inf / beyond `max_wrench` -> zero,
reason logged) -> allocate -> normalize (forward / reverse limit, or the `thrust_curve`) ->
1.5 /s slew limiter on the wrench stamps (reset on DP disable, watchdog and gate) -> achieved
wrench of the slewed command (with `thruster_lag_model` on, as the launcher sets for the 6-DOF
plant, through the vehicle file's first-order thruster lag on the stamps).

Thruster gate: `thrusters/enable` (std_srvs/SetBool) on the allocator; while false every
command is zero (each wrench is still acked with a zero command of its stamp, so lockstep holds);
the state is latched on `thrusters/enabled` (std_msgs/Bool). The sim suite starts with the gate
open (`thrusters_enabled_at_start: true`). A bridge to real thrusters must honour
`thrusters/enabled` as well: zero output while it is false or has not been received.
"""


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap, help='write the figures to this JSON file')
    ap.add_argument('--md', metavar='FILE', default=MD, help='markdown results file ("" = none)')
    ap.add_argument(
        '-n',
        metavar='N',
        type=int,
        default=10_000,
        help='random wrenches per set, feasible and infeasible (default 10000)',
    )
    cli.add_seed(ap, 7, help='seed of the random wrenches')
    a = ap.parse_args(argv)
    if a.n < 1:
        ap.error('-n must be >= 1')
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    r = run(a.n, a.seed)
    print(json.dumps(r, indent=2))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(r, f, indent=2)
    if a.md:
        with open(a.md, 'w') as f:
            f.write(markdown(r))
    return 0 if r['pass'] else 1


if __name__ == '__main__':
    sys.exit(main())
