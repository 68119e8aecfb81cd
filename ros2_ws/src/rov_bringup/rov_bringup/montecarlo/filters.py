"""The filters of the Monte Carlo and how each sees a truth run.

Configurations (:data:`CONFIGS`): ``kinematic`` is the EKF node's default (config/ekf.yaml, the
kinematic model with the DVL bias states) with the tuned process noise of rov_ekf; the other two
are compared on the nominal variant only. Variants (:data:`VARIANTS`), same truth and noise:
nominal; 5 % USBL outliers of 3-10 m; USBL delayed 1 s (re-filtered at its stamp); USBL delayed
1 s, applied at arrival (no compensation); a 20 s DVL dropout.
"""

import math
import time

import numpy as np

from rov_ekf.ekf import (
    COMPASS,
    DEFAULT_PROCESS_NOISE,
    DEPTH,
    DVL,
    EXTRA_CURRENT,
    EXTRA_DVL_BIAS,
    EXTRA_NONE,
    KINEMATIC,
    MODEL_AIDED,
    USBL,
    DpEkf,
    wrap,
)
from rov_msgs_py.vehicle import load_vehicle

from . import truth

#: filter configurations (the tuned values; see docs/results/ekf.md for how). `kinematic` is the
#: EKF node's default (config/ekf.yaml): the kinematic model with the DVL bias states.
KINEMATIC_NO_BIAS = 'kinematic-no-dvl-bias'
#: kinematic process noise = the defaults of rov_ekf (DpEkf, ekf_node SPECS, config/ekf.yaml);
#: derived from the truth in docs/results/ekf.md ("Process noise")
_KIN = dict(process_model=KINEMATIC, **DEFAULT_PROCESS_NOISE)
CONFIGS = {
    KINEMATIC: dict(_KIN, extra_states=EXTRA_DVL_BIAS),
    KINEMATIC_NO_BIAS: dict(_KIN, extra_states=EXTRA_NONE),
    MODEL_AIDED: dict(
        process_model=MODEL_AIDED,
        extra_states=EXTRA_CURRENT,
        accel_sigma=(0.0005, 0.0005, 0.0005),
        yaw_accel_sigma=0.0001,
        extra_sigma=0.005,
        init_extra_sigma=100.0,
        max_step_s=0.1,
    ),
}

VARIANTS = ('nominal', 'outliers', 'delay', 'delay_nocomp', 'dropout')
#: USBL delay of the `delay` variants (s)
DELAY_S = 1.0
#: the DVL samples dropped by the `dropout` variant: [start, end) (s)
DROPOUT = (60.0, 80.0)


def config_json(model):
    """The configuration of `model` as JSON (tuples as lists)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in CONFIGS[model].items()}


def events_for(sim, variant, seed, with_inputs=True):
    """-> sorted list of (arrival_t, order, kind, payload)."""
    rng = np.random.default_rng([seed, 99])
    ev = []
    for t, s, z, R in sim['meas']:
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
    for t, tau in sim['inputs'] if with_inputs else ():
        ev.append((t, 1, 'input', (t, tau)))
    ev.sort(key=lambda e: (e[0], e[1]))
    return ev


def run_filter(sim, variant, model, seed, settle):
    """Filter `model` over the `variant` of one truth run. Rows every 0.5 s: t, NEES, error
    (n), sigma (n), estimated and true heading."""
    cfg = dict(CONFIGS[model])
    aided = cfg['process_model'] == MODEL_AIDED
    if aided:
        cfg['vehicle'] = load_vehicle()
    ekf = DpEkf(**cfg)
    feed = {
        USBL: ekf.update_usbl,
        DVL: ekf.update_dvl,
        DEPTH: ekf.update_depth,
        COMPASS: ekf.update_heading,
    }
    ev = events_for(sim, variant, seed, with_inputs=aided)
    i = 0
    rows = []
    n_out = n_out_rej = 0
    for te, xt in sim['truth']:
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
    cnt = ekf.counters()
    return dict(
        rows=np.array(rows),
        n=ekf.n,
        labels=ekf.labels,
        counters=cnt,
        outliers=n_out,
        outliers_rejected=n_out_rej,
        replays=ekf.n_replays,
    )


def run_seed(args):
    """One seed: the truth, then every variant of the first model and the nominal variant of
    the others (a pool worker: one tuple argument)."""
    seed, duration, settle, models, model_error, dvl_bias_sigma0 = args
    t0 = time.monotonic()
    sim = truth.simulate(seed, duration, model_error, dvl_bias_sigma0)
    out = {
        'seed': seed,
        'acc_rms': sim['acc_rms'],
        'acc_max': sim['acc_max'],
        'res': {},
        'dv2': truth.velocity_increments(sim, settle),
    }
    for m in models:
        vs = VARIANTS if m == models[0] else ('nominal',)
        for v in vs:
            out['res'][(m, v)] = run_filter(sim, v, m, seed, settle)
    out['wall'] = time.monotonic() - t0
    return out
