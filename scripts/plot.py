#!/usr/bin/env python3
"""From a recording to pictures: the standard figures and the --report metrics of an MCAP file.

    scripts/plot RUN.mcap [--out DIR] [--json FILE] [--metrics-from S]

RUN.mcap is a recording of `./scripts/run --record` (simulator or `--vehicle bridge`) or of any
rosbag2 MCAP recording of the suite's topics. The messages are replayed in the order they were
received (the file order) through `rov_bringup.mission.RunMetrics`, the class the operator node
computes the --report with, so a simulated run gives the --report's numbers and a recording
from the real vehicle gets the same analysis. Without ground truth (a vehicle) the metrics are
computed on the EKF estimate (`odometry/filtered`) and say so (`pose_source`).

Figures (PNG in DIR, default RUN_plots/ next to the file):

* footprint.png: N-E deviation from the setpoint from ``metrics_from_s`` on (truth, estimate);
* errors.png: N-E, depth and heading error against the setpoint over time;
* estimates.png: the adaptive estimates (``dp/estimates``);
* thrust.png: the six normalized thruster commands (``thrusters/command``);
* ekf.png: the estimate's standard deviations (odometry covariance), the sensor residuals
  (USBL, depth, compass minus the estimate at the measurement stamp) and the EKF's gated counts
  (``/diagnostics``).

``metrics_from_s`` comes from the recording's metadata (the scenario of the run), else
``--metrics-from``, else 20 s after DP first engaged.
"""

import json
import math
import os
import sys

import cli_common as cli
import numpy as np

FIGURES = ('footprint', 'errors', 'estimates', 'thrust', 'ekf')


def parse_args(argv=None):
    ap = cli.parser(__doc__, prog='scripts/plot')
    ap.add_argument('mcap', metavar='RUN.mcap', help='the recording')
    ap.add_argument('--out', metavar='DIR', default=None, help='figure directory')
    cli.add_json(ap, help='write the metrics (the --report keys) to this JSON file')
    ap.add_argument(
        '--metrics-from',
        metavar='S',
        type=float,
        default=None,
        help='metrics from this time (s) on (default: the recording metadata, else DP engage '
        '+ 20 s)',
    )
    ap.add_argument('--no-figures', action='store_true', help='only the metrics')
    a = ap.parse_args(argv)
    if not os.path.exists(a.mcap):
        ap.error(f'{a.mcap}: no such file')
    if a.out is None:
        a.out = os.path.splitext(a.mcap)[0] + '_plots'
    return a


def _message_class(schema_name: str):
    import importlib

    pkg, ns, name = schema_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def read_run(path: str) -> dict:
    """Replay a recording: the RunMetrics of its messages and the series for the figures."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message

    from rov_bringup.mission import RunMetrics
    from rov_msgs_py import contract as c
    from rov_msgs_py import convert as cv

    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        meta = {}
        for rec in reader.iter_metadata():
            meta[rec.name] = dict(rec.metadata)
        topics = {ch.topic for ch in summary.channels.values()} if summary else set()
    ns = meta.get('rov_dp', {}).get('namespace', c.DEFAULT_NAMESPACE).rstrip('/')

    def full(t):
        return t if t.startswith('/') else f'{ns}/{t}'

    truth_topic = full(c.TOPIC_GROUND_TRUTH)
    has_truth = truth_topic in topics
    pose_topic = truth_topic if has_truth else full(c.TOPIC_ODOM_FILTERED)
    m = RunMetrics()
    s = {
        k: []
        for k in (
            'truth',
            'sp',
            'est',
            'est_sig',
            'psi',
            'cmd',
            'usbl',
            'depth',
            'compass',
            'diag',
        )
    }
    counts = {}
    psi_labels = None
    handlers = {}

    def on_pose(msg):
        t, eta, _nu, _ = cv.odometry_from_msg(msg)
        sp = m.on_truth(t, eta)
        s['truth'].append([t, *eta])
        s['sp'].append([t, *(sp if sp is not None else [math.nan] * 4)])

    def on_est(msg):
        t, eta, _nu, P = cv.odometry_from_msg(msg)
        s['est'].append([t, *eta])
        s['est_sig'].append([t, *np.sqrt(np.maximum(np.diag(P)[:4], 0.0))])

    def on_state(msg):
        m.on_state(cv.dp_state_from_msg(msg))

    def on_estimates(msg):
        nonlocal psi_labels
        d = cv.estimates_from_msg(msg)
        psi_labels = list(d)
        m.on_estimates(list(d.values()))
        s['psi'].append([log_t[0], *d.values()])

    def on_cmd(msg):
        t, u = cv.thruster_command_from_msg(msg)
        m.on_command(t, u)
        s['cmd'].append([t, *u])

    def on_usbl(msg):
        t, z, _R = cv.usbl_from_msg(msg)
        s['usbl'].append([t, *z[:3]])

    def on_pressure(msg):
        t, d, _v = cv.pressure_from_msg(msg)
        s['depth'].append([t, d])

    def on_compass(msg):
        t, psi, _v = cv.compass_from_msg(msg)
        s['compass'].append([t, float(psi)])

    def on_diag(msg):
        for st in msg.status:
            if st.name.endswith('/' + c.NODE_EKF) or st.name == c.NODE_EKF:
                v = {kv.key: kv.value for kv in st.values}
                t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                s['diag'].append((t, v))

    handlers[pose_topic] = on_pose
    if has_truth:
        handlers[full(c.TOPIC_ODOM_FILTERED)] = on_est
    else:
        handlers[full(c.TOPIC_ODOM_FILTERED)] = lambda msg: (on_pose(msg), on_est(msg))
    handlers[full(c.TOPIC_DP_STATE)] = on_state
    handlers[full(c.TOPIC_DP_ESTIMATES)] = on_estimates
    handlers[full(c.TOPIC_THRUSTER_CMD)] = on_cmd
    handlers[full(c.TOPIC_USBL)] = on_usbl
    handlers[full(c.TOPIC_PRESSURE)] = on_pressure
    handlers[full(c.TOPIC_COMPASS)] = on_compass
    handlers[c.TOPIC_DIAGNOSTICS] = on_diag

    end = meta.get('rov_dp_end', {})
    # the operator stops at the ground truth of sim_end_s: what was received after it is not
    # in its --report (the recorder takes what is left at the end)
    t_end = json.loads(end['sim_end_s']) if 'sim_end_s' in end else None
    classes = {}
    bad = 0
    log_t = [0.0]  # the log time (s) of the message being handled (dp/estimates has no stamp)
    with open(path, 'rb') as f:
        reader = make_reader(f)
        # file order = the recorder's receive order (the order the operator node works in)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            log_t[0] = message.log_time * 1e-9
            h = handlers.get(channel.topic)
            if h is None:
                continue
            cls = classes.get(schema.name)
            if cls is None:
                cls = classes[schema.name] = _message_class(schema.name)
            msg = deserialize_message(message.data, cls)
            try:
                h(msg)
            except cv.MessageError:
                bad += 1
            if t_end is not None and channel.topic == pose_topic:
                st = msg.header.stamp
                if abs(st.sec + st.nanosec * 1e-9 - t_end) < 1e-7:
                    break
    run = {}
    try:
        run = {k: json.loads(v) for k, v in meta.get('rov_dp_run', {}).items()}
    except ValueError:
        pass
    return dict(
        metrics=m,
        series={k: v for k, v in s.items()},
        counts=counts,
        meta=meta,
        run=run,
        has_truth=has_truth,
        psi_labels=psi_labels or list(c.PSI_LABELS),
        rejected=bad,
    )


def metrics_from(run: dict, override=None) -> float:
    if override is not None:
        return float(override)
    if 'metrics_from_s' in run['run']:
        return float(run['run']['metrics_from_s'])
    sp = np.asarray(run['series']['sp'], dtype=float).reshape(-1, 5)
    on = sp[np.isfinite(sp[:, 1])]
    return float(on[0, 0] + 20.0) if len(on) else 0.0


def report(run: dict, t0: float) -> dict:
    r = run['metrics'].report(t0, run['run'].get('checkpoints_s', ()))
    r['pose_source'] = 'ground_truth' if run['has_truth'] else 'odometry/filtered (estimate)'
    r['messages'] = dict(sorted(run['counts'].items()))
    r['scenario'] = run['run'].get('scenario')
    return r


def _arr(rows, width):
    return np.asarray(rows, dtype=float).reshape(-1, width)


def figures(run: dict, t0: float, out: str) -> list:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from rov_msgs_py.kinematics import ssa

    os.makedirs(out, exist_ok=True)
    s = run['series']
    truth, sp = _arr(s['truth'], 5), _arr(s['sp'], 5)
    est, sig = _arr(s['est'], 5), _arr(s['est_sig'], 5)
    who = 'truth' if run['has_truth'] else 'estimate'
    written = []

    def save(fig, name):
        p = os.path.join(out, f'{name}.png')
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)

    # setpoint per estimate sample (nearest earlier pose sample): the estimate's own errors
    def sp_at(t):
        i = np.clip(np.searchsorted(sp[:, 0], t, side='right') - 1, 0, max(len(sp) - 1, 0))
        return sp[i] if len(sp) else np.full((len(t), 5), np.nan)

    e_sp = sp_at(est[:, 0]) if len(est) else np.empty((0, 5))

    # footprint
    fig, ax = plt.subplots(figsize=(6, 6))
    sel = (truth[:, 0] >= t0) & np.isfinite(sp[:, 1])
    if np.any(sel):
        dn, de = truth[sel, 1] - sp[sel, 1], truth[sel, 2] - sp[sel, 2]
        ax.plot(de, dn, lw=0.8, label=who)
        ne = np.hypot(dn, de)
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(ne.mean() * np.sin(th), ne.mean() * np.cos(th), 'k--', lw=0.8, label='mean')
    if run['has_truth'] and len(est):
        esel = (est[:, 0] >= t0) & np.isfinite(e_sp[:, 1])
        ax.plot(
            est[esel, 2] - e_sp[esel, 2],
            est[esel, 1] - e_sp[esel, 1],
            lw=0.5,
            alpha=0.6,
            label='EKF estimate',
        )
    ax.set_aspect('equal')
    ax.set_xlabel('East error (m)')
    ax.set_ylabel('North error (m)')
    ax.set_title(f'DP footprint from t = {t0:g} s')
    ax.grid(True)
    ax.legend()
    save(fig, 'footprint')

    # errors over time
    fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    ok = np.isfinite(sp[:, 1])
    t = truth[ok, 0]
    err = truth[ok, 1:5] - sp[ok, 1:5]
    axs[0].plot(t, np.hypot(err[:, 0], err[:, 1]), lw=0.8, label=who)
    axs[1].plot(t, err[:, 2], lw=0.8, label=who)
    axs[2].plot(t, np.degrees(ssa(err[:, 3])), lw=0.8, label=who)
    if run['has_truth'] and len(est):
        eo = np.isfinite(e_sp[:, 1])
        ee = est[eo, 1:5] - e_sp[eo, 1:5]
        te = est[eo, 0]
        axs[0].plot(te, np.hypot(ee[:, 0], ee[:, 1]), lw=0.5, alpha=0.6, label='estimate')
        axs[1].plot(te, ee[:, 2], lw=0.5, alpha=0.6, label='estimate')
        axs[2].plot(te, np.degrees(ssa(ee[:, 3])), lw=0.5, alpha=0.6, label='estimate')
    for a, lab in zip(axs, ('N-E error (m)', 'depth error (m)', 'heading error (deg)')):
        a.set_ylabel(lab)
        a.axvline(t0, color='k', lw=0.5, ls=':')
        a.grid(True)
    axs[0].legend()
    axs[-1].set_xlabel('time (s)')
    save(fig, 'errors')

    # adaptive estimates
    psi = np.asarray(s['psi'], dtype=float)
    labels = run['psi_labels']
    n = psi.shape[1] - 1 if psi.ndim == 2 and len(psi) else len(labels)
    cols = 5
    fig, axs = plt.subplots(math.ceil(n / cols), cols, figsize=(14, 2.2 * math.ceil(n / cols)))
    axs = np.atleast_1d(axs).ravel()
    for i in range(len(axs)):  # dp/estimates has no stamp: over the log time (receive time)
        a = axs[i]
        if i < n and psi.ndim == 2 and len(psi):
            a.plot(psi[:, 0], psi[:, 1 + i], lw=0.8)
            a.set_title(labels[i] if i < len(labels) else f'psi_{i}', fontsize=9)
            a.grid(True)
        else:
            a.axis('off')
    fig.suptitle('adaptive estimates (dp/estimates) over the log time (s)')
    save(fig, 'estimates')

    # thrust
    cmd = _arr(s['cmd'], 7)
    fig, ax = plt.subplots(figsize=(9, 4))
    for i in range(6):
        ax.plot(cmd[:, 0], cmd[:, 1 + i], lw=0.6, label=f'thruster_{i + 1}')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('normalized command u')
    ax.set_ylim(-1.05, 1.05)
    ax.grid(True)
    ax.legend(ncol=6, fontsize=8)
    ax.set_title('thrust per thruster (thrusters/command)')
    save(fig, 'thrust')

    # EKF: covariance, residuals, gating
    fig, axs = plt.subplots(3, 1, figsize=(9, 9))
    if len(sig):
        for i, lab in enumerate(('N', 'E', 'D')):
            axs[0].plot(sig[:, 0], sig[:, 1 + i], lw=0.8, label=f'sigma {lab} (m)')
        axs[0].plot(sig[:, 0], np.degrees(sig[:, 4]), lw=0.8, label='sigma psi (deg)')
    axs[0].set_yscale('log')
    axs[0].set_title('odometry/filtered covariance: standard deviations')
    axs[0].legend(fontsize=8)
    if len(est) > 1:
        te = est[:, 0]
        for key, cols_, lab in (('usbl', (1, 2, 3), ('USBL N', 'USBL E', 'USBL D')),):
            z = _arr(s[key], 4)
            for j, col in enumerate(cols_):
                axs[1].plot(
                    z[:, 0],
                    z[:, col] - np.interp(z[:, 0], te, est[:, col]),
                    '.',
                    ms=2,
                    label=f'{lab[j]} (m)',
                )
        z = _arr(s['depth'], 2)
        axs[1].plot(
            z[:, 0], z[:, 1] - np.interp(z[:, 0], te, est[:, 3]), '.', ms=1, label='depth (m)'
        )
        z = _arr(s['compass'], 2)
        yaw = np.unwrap(est[:, 4])
        axs[1].plot(
            z[:, 0],
            np.degrees(ssa(z[:, 1] - np.interp(z[:, 0], te, yaw))),
            '.',
            ms=1,
            label='compass (deg)',
        )
    axs[1].set_title('sensor residuals: measurement - EKF estimate at its stamp')
    axs[1].legend(fontsize=8, ncol=3)
    diag = s['diag']
    if diag:
        td = np.array([d[0] for d in diag])
        for sensor in ('usbl', 'dvl', 'depth', 'compass'):
            key = f'{sensor}_gated'
            vals = [float(d[1].get(key, 'nan')) for d in diag]
            if np.any(np.isfinite(vals)):
                axs[2].plot(td, vals, lw=0.8, label=f'{sensor} gated')
    axs[2].set_title('EKF gating (/diagnostics, cumulative)')
    axs[2].legend(fontsize=8)
    for a in axs:
        a.grid(True)
        a.set_xlabel('time (s)')
    save(fig, 'ekf')
    return written


def main(argv=None) -> int:
    a = parse_args(argv)
    run = read_run(a.mcap)
    t0 = metrics_from(run, a.metrics_from)
    r = report(run, t0)
    keys = ('ne_mean_m', 'ne_std_m', 'ne_max_m', 'down_rms_m', 'heading_rms_deg')
    print(
        f'[plot] {a.mcap}: {sum(run["counts"].values())} messages on {len(run["counts"])} '
        f'topics; metrics from {t0:g} s on {r["pose_source"]}: '
        + ' '.join(f'{k}={r[k]:.6g}' if r[k] is not None else f'{k}=None' for k in keys),
        flush=True,
    )
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(r, f, indent=2)
    if not a.no_figures:
        for p in figures(run, t0, a.out):
            print(f'[plot] wrote {p}', flush=True)
    run['metrics'].close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
