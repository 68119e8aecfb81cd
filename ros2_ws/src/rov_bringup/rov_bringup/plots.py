"""From a recording to pictures, without ROS but for the reader: an MCAP recording of the suite
(``./scripts/run --record``, also from the real vehicle) replayed in its file order through
``rov_bringup.mission.RunMetrics`` (the operator's --report), the series of the standard
figures and their statistics, and the figures themselves. The command line is scripts/plot.py.

* :func:`read_run` (path) -> dict: ``metrics`` (RunMetrics), ``series``, ``counts``, ``meta``,
  ``run`` (the recording's run metadata), ``has_truth``, ``psi_labels``, ``rejected``;
* :func:`metrics_from` (run, override) -> s; :func:`report` (run, t0) -> the --report keys plus
  the footprint's circle, the net cage and the /rosout summary;
* :func:`make_figures` (run, t0) -> {name: Figure} and :func:`figures` (run, t0, out) -> the PNG
  paths (names :data:`FIGURES`). matplotlib is imported only there.
"""

import json
import math
import os

import numpy as np

from rov_bringup.console_state import Cage

ROSOUT = '/rosout'
FIGURES = ('footprint', 'pose', 'errors', 'estimates', 'thrust', 'ekf')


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
            'log',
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

    def on_log(msg):  # rcl_interfaces/msg/Log; its stamp is the system time: the log time
        s['log'].append((log_t[0], int(msg.level), msg.name, msg.msg))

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
    handlers[ROSOUT] = on_log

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
    # beyond the --report: the footprint's circle, the net cage, the nodes' log (/rosout)
    fp = ne_footprint(run['series']['truth'], run['series']['sp'], t0)
    r[f'ne_p{fp["percentile"]:g}_m'] = fp['p_m'] if fp['samples'] else None
    r['net_cage'] = dict(NET_CAGE, min_margin_m=cage_margin(run['series']['truth']))
    r['rosout'] = log_records(run['series']['log'])
    return r


def _arr(rows, width):
    return np.asarray(rows, dtype=float).reshape(-1, width)


# ------------------------------------------------------------------ pure: series and statistics
# (numpy only, no rclpy: tests/unit/test_plot_series.py calls them directly)

#: The net cage drawn in footprint.png: a circle of ``radius_m`` around ``centre_ne_m`` (N, E in
#: map_ned, m), the console's cage (rov_bringup.console_state.Cage: the site file's defaults,
#: rov_msgs_py.site.Cage), so that both draw the same net.
_CAGE = Cage()
NET_CAGE = {'centre_ne_m': (_CAGE.centre_n, _CAGE.centre_e), 'radius_m': _CAGE.radius_m}
#: the percentile of the horizontal error drawn as a circle around the setpoint
FOOTPRINT_PERCENTILE = 95.0
#: EKF sensors whose gate counts (``<sensor>_gated`` in /diagnostics) ekf.png draws
GATED_SENSORS = ('usbl', 'dvl', 'depth', 'compass')
#: rcl_interfaces/msg/Log levels
LOG_LEVELS = {10: 'DEBUG', 20: 'INFO', 30: 'WARN', 40: 'ERROR', 50: 'FATAL'}


def ne_footprint(truth, sp, t0: float, percentile: float = FOOTPRINT_PERCENTILE) -> dict:
    """The N-E error of the pose samples from ``t0`` on that have a setpoint (the --report's
    metrics window): ``dn``, ``de`` (m, pose - setpoint), ``ne`` (their norm), ``mean_m``,
    ``p_m`` (the ``percentile``-th percentile of ``ne``: the radius of the circle that holds
    that share of the samples), ``samples`` and the distinct setpoints ``setpoints_ne`` (N, E)
    of the window. ``truth``, ``sp``: rows [t, N, E, D, psi], the same times (NaN setpoint =
    DP off)."""
    truth, sp = _arr(truth, 5), _arr(sp, 5)
    sel = (truth[:, 0] >= t0) & np.isfinite(sp[:, 1]) & np.isfinite(sp[:, 2])
    dn = truth[sel, 1] - sp[sel, 1]
    de = truth[sel, 2] - sp[sel, 2]
    ne = np.hypot(dn, de)
    any_ = bool(len(ne))
    return dict(
        dn=dn,
        de=de,
        ne=ne,
        samples=int(len(ne)),
        mean_m=float(np.mean(ne)) if any_ else math.nan,
        p_m=float(np.percentile(ne, percentile)) if any_ else math.nan,
        percentile=float(percentile),
        setpoints_ne=np.unique(sp[sel][:, 1:3], axis=0) if any_ else np.empty((0, 2)),
    )


def setpoint_changes(sp) -> np.ndarray:
    """Rows [t, N, E, D, psi] of ``sp`` (rows [t, N, E, D, psi], NaN = no setpoint) where a
    setpoint starts: the first sample of DP and every change of the setpoint."""
    sp = _arr(sp, 5)
    out, last = [], None
    for row in sp:
        if not np.all(np.isfinite(row[1:5])):
            last = None
            continue
        if last is None or np.any(row[1:5] != last):
            out.append(row)
            last = row[1:5]
    return _arr(out, 5)


def with_breaks(t, yaw_rad):
    """(t, yaw_deg) with a NaN sample between two samples whose wrapped yaw jumps > 180 deg."""
    from rov_msgs_py.kinematics import ssa

    t = np.asarray(t, dtype=float)
    y = np.degrees(ssa(np.asarray(yaw_rad, dtype=float)))
    y = np.atleast_1d(y)
    if len(y) < 2:
        return t, y
    jumps = np.nonzero(np.abs(np.diff(y)) > 180.0)[0] + 1
    return np.insert(t, jumps, np.nan), np.insert(y, jumps, np.nan)


def gate_events(t, cumulative):
    """Gate rejections as events, from a counter sampled at times ``t`` (the EKF's cumulative
    ``<sensor>_gated`` of /diagnostics): (start, end, count) arrays of the intervals between
    two samples in which the counter rose by ``count`` > 0. A counter that falls (the EKF was
    reset or restarted) starts again from zero: the new value is the count of its interval.
    NaN samples (no such key) are skipped."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(cumulative, dtype=float)
    ok = np.isfinite(t) & np.isfinite(v)
    t, v = t[ok], v[ok]
    if not len(t):
        return np.empty(0), np.empty(0), np.empty(0)
    prev_t = np.concatenate(([t[0]], t[:-1]))
    prev_v = np.concatenate(([0.0], v[:-1]))
    inc = np.where(v >= prev_v, v - prev_v, v)
    sel = inc > 0
    return prev_t[sel], t[sel], inc[sel]


def log_records(rows, min_level: int = 30) -> dict:
    """The /rosout records (rows (log_time_s, level, node name, text)): counts per level name
    and node, and the records at ``min_level`` (WARN) or above."""
    by_level, by_node, worst = {}, {}, []
    for t, level, name, text in rows:
        lv = LOG_LEVELS.get(int(level), str(level))
        by_level[lv] = by_level.get(lv, 0) + 1
        by_node[name] = by_node.get(name, 0) + 1
        if int(level) >= min_level:
            worst.append([round(float(t), 6), lv, name, text])
    return dict(
        records=len(rows),
        by_level=dict(sorted(by_level.items())),
        by_node=dict(sorted(by_node.items())),
        warnings=worst,
    )


def cage_margin(truth, cage=None):
    """The smallest distance (m) of the poses (rows [t, N, E, ...]) to the net cage's circle,
    negative when outside; None without poses."""
    cage = NET_CAGE if cage is None else cage
    a = np.asarray(truth, dtype=float)
    if not a.size:
        return None
    a = a.reshape(len(a), -1)
    cn, ce = cage['centre_ne_m']
    return float(cage['radius_m'] - np.max(np.hypot(a[:, 1] - cn, a[:, 2] - ce)))


def cage_outline(cage=None, n: int = 361):
    """(east, north) of the net cage circle (``NET_CAGE`` by default)."""
    cage = NET_CAGE if cage is None else cage
    th = np.linspace(0.0, 2.0 * np.pi, n)
    cn, ce = cage['centre_ne_m']
    r = float(cage['radius_m'])
    return ce + r * np.sin(th), cn + r * np.cos(th)


# ------------------------------------------------------------------ figures
def make_figures(run: dict, t0: float) -> dict:
    """The figures of a replayed run (``read_run``'s dict; only ``series``, ``has_truth`` and
    ``psi_labels`` are used): name -> matplotlib Figure. No ROS: the tests give it series."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from rov_msgs_py import contract as c
    from rov_msgs_py.kinematics import ssa

    s = run['series']
    truth, sp = _arr(s['truth'], 5), _arr(s['sp'], 5)
    est, sig = _arr(s['est'], 5), _arr(s['est_sig'], 5)
    who = 'truth' if run['has_truth'] else 'estimate'
    figs = {}
    th = np.linspace(0, 2 * np.pi, 200)

    # setpoint per estimate sample (nearest earlier pose sample): the estimate's own errors
    def sp_at(t):
        if not len(sp):
            return np.full((len(t), 5), np.nan)
        i = np.clip(np.searchsorted(sp[:, 0], t, side='right') - 1, 0, len(sp) - 1)
        return sp[i]

    e_sp = sp_at(est[:, 0]) if len(est) else np.empty((0, 5))

    # footprint: the plan view with the cage, and the N-E error around the setpoint
    fp = ne_footprint(truth, sp, t0)
    changes = setpoint_changes(sp)
    pct = f'{fp["percentile"]:g} %'
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 7))
    ce, cn = cage_outline()
    ax0.plot(
        ce, cn, color='saddlebrown', lw=1.5, label=f'net cage (r = {NET_CAGE["radius_m"]:g} m)'
    )
    ax0.plot(truth[:, 2], truth[:, 1], lw=0.8, label=f'{who} (whole run)')
    if run['has_truth'] and len(est):
        ax0.plot(est[:, 2], est[:, 1], lw=0.5, alpha=0.6, label='EKF estimate')
    if len(changes):
        ax0.plot(changes[:, 2], changes[:, 1], 'kx', ms=9, mew=2, label='setpoint(s)')
    for n_sp, e_sp_ in fp['setpoints_ne']:
        ax0.plot(e_sp_ + fp['p_m'] * np.sin(th), n_sp + fp['p_m'] * np.cos(th), 'r-', lw=1.0)
    if len(fp['setpoints_ne']):
        ax0.plot([], [], 'r-', lw=1.0, label=f'{pct} circle ({fp["p_m"]:.3f} m)')
    if len(truth):
        ax0.set_title(f'plan view: closest to the net {cage_margin(truth):.2f} m', fontsize=10)
    ax0.set_aspect('equal')
    ax0.set_xlabel('East (m)')
    ax0.set_ylabel('North (m)')
    ax0.grid(True)
    ax0.legend(fontsize=8, loc='upper center', bbox_to_anchor=(0.5, -0.09), ncol=3)
    if fp['samples']:
        ax1.plot(fp['de'], fp['dn'], lw=0.8, label=who)
    if run['has_truth'] and len(est):
        esel = (est[:, 0] >= t0) & np.isfinite(e_sp[:, 1])
        ax1.plot(
            est[esel, 2] - e_sp[esel, 2],
            est[esel, 1] - e_sp[esel, 1],
            lw=0.5,
            alpha=0.6,
            label='EKF estimate',
        )
    if fp['samples']:
        ax1.plot(0.0, 0.0, 'kx', ms=10, mew=2, label='setpoint')
        ax1.plot(
            fp['p_m'] * np.sin(th),
            fp['p_m'] * np.cos(th),
            'r-',
            lw=1.2,
            label=(f'{pct} of {who}: {fp["p_m"]:.3f} m'),
        )
        ax1.plot(
            fp['mean_m'] * np.sin(th),
            fp['mean_m'] * np.cos(th),
            'k--',
            lw=0.8,
            label=f'mean: {fp["mean_m"]:.3f} m',
        )
    sp_txt = ', '.join(f'({n:.2f}, {e:.2f})' for n, e in fp['setpoints_ne'][:3])
    ax1.set_title(
        f'N-E error from t = {t0:g} s around the setpoint (N, E) = {sp_txt} m', fontsize=10
    )
    ax1.set_aspect('equal')
    ax1.set_xlabel('East error (m)')
    ax1.set_ylabel('North error (m)')
    ax1.grid(True)
    ax1.legend(fontsize=8, loc='upper center', bbox_to_anchor=(0.5, -0.09), ncol=3)
    fig.suptitle(f'DP footprint ({fp["samples"]} samples of {who} in the metrics window)')
    figs['footprint'] = fig

    # pose: N, E, D, yaw over time with the setpoint
    fig, axs = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for j, (a, lab) in enumerate(zip(axs, ('N (m)', 'E (m)', 'D (m, down)', 'yaw (deg)'))):
        series = [(truth, who, dict(lw=0.9))]
        if run['has_truth'] and len(est):
            series.append((est, 'EKF estimate', dict(lw=0.6, alpha=0.7)))
        series.append((sp, 'setpoint', dict(color='k', ls='--', lw=1.0)))
        for arr, name, kw in series:
            if not len(arr):
                continue
            if j < 3:
                a.plot(arr[:, 0], arr[:, 1 + j], label=name, **kw)
            else:
                a.plot(*with_breaks(arr[:, 0], arr[:, 4]), label=name, **kw)
        a.set_ylabel(lab)
        a.axvline(t0, color='k', lw=0.5, ls=':')
        a.grid(True)
    axs[2].invert_yaxis()  # deeper is lower
    axs[0].legend(fontsize=8, ncol=3)
    axs[0].set_title(f'pose and setpoint (metrics from t = {t0:g} s, dotted)')
    axs[-1].set_xlabel('time (s)')
    figs['pose'] = fig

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
    figs['errors'] = fig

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
    figs['estimates'] = fig

    # thrust: one panel per thruster (2/3 and 5/6 get the same commands by symmetry)
    cmd = _arr(s['cmd'], 7)
    n_thr = cmd.shape[1] - 1
    # one scale for all (comparable panels), as large as the largest command needs
    umax = float(np.max(np.abs(cmd[:, 1:]))) if cmd.size else 1.0
    lim_y = min(1.1, max(0.1, 1.15 * umax))
    fig, axs = plt.subplots(n_thr, 1, figsize=(9, 1.45 * n_thr + 1.0), sharex=True, sharey=True)
    for i, a in enumerate(np.atleast_1d(axs)):
        a.plot(cmd[:, 0], cmd[:, 1 + i], lw=0.6, color=f'C{i}')
        for lim in (-1.0, 1.0):
            if abs(lim) <= lim_y:
                a.axhline(lim, color='r', lw=0.6, ls=':')
        a.set_ylabel(f'thruster_{i + 1}', fontsize=9)
        a.set_ylim(-lim_y, lim_y)
        a.grid(True)
        if len(cmd):
            a.text(
                0.995,
                0.92,
                f'max |u| {np.max(np.abs(cmd[:, 1 + i])):.2f}',
                transform=a.transAxes,
                ha='right',
                va='top',
                fontsize=8,
            )
    np.atleast_1d(axs)[-1].set_xlabel('time (s)')
    fig.suptitle(
        'normalized command u per thruster (thrusters/command; full scale +-1, dotted when in view)'
    )
    figs['thrust'] = fig

    # EKF: covariance (m | deg), residuals (m | deg), gate rejections as events
    fig, axs = plt.subplots(5, 1, figsize=(9, 13), sharex=True)
    if len(sig):
        for i, (lab, ls) in enumerate((('N', '-'), ('E', '--'), ('D', '-'))):
            axs[0].plot(sig[:, 0], sig[:, 1 + i], lw=0.8, ls=ls, label=f'sigma {lab}')
        axs[1].plot(sig[:, 0], np.degrees(sig[:, 4]), lw=0.8, color='C3', label='sigma yaw')
        axs[0].set_yscale('log')
        axs[1].set_yscale('log')
    axs[0].set_ylabel('std dev (m)')
    axs[1].set_ylabel('std dev (deg)')
    axs[0].set_title('odometry/filtered covariance: standard deviations', fontsize=10)
    if len(est) > 1:
        te = est[:, 0]
        z = _arr(s['usbl'], 4)
        for j, lab in enumerate(('USBL N', 'USBL E', 'USBL D')):
            axs[2].plot(
                z[:, 0],
                z[:, 1 + j] - np.interp(z[:, 0], te, est[:, 1 + j]),
                '.',
                ms=3,
                label=lab,
            )
        z = _arr(s['depth'], 2)
        axs[2].plot(z[:, 0], z[:, 1] - np.interp(z[:, 0], te, est[:, 3]), '.', ms=1, label='depth')
        z = _arr(s['compass'], 2)
        yaw = np.unwrap(est[:, 4])
        axs[3].plot(
            z[:, 0],
            np.degrees(ssa(z[:, 1] - np.interp(z[:, 0], te, yaw))),
            '.',
            ms=1,
            color='C3',
            label='compass',
        )
    axs[2].set_ylabel('residual (m)')
    axs[3].set_ylabel('residual (deg)')
    axs[2].set_title('sensor residuals: measurement - EKF estimate at its stamp', fontsize=10)
    diag = s['diag']
    td = np.array([d[0] for d in diag], dtype=float)
    total = 0
    for k, sensor in enumerate(GATED_SENSORS):
        vals = [float(d[1].get(f'{sensor}_gated', 'nan')) for d in diag]
        t_a, t_b, cnt = gate_events(td, vals)
        total += int(np.sum(cnt))
        if len(cnt):
            axs[4].bar(
                t_a,
                cnt,
                width=np.maximum(t_b - t_a, 0.2),
                align='edge',
                color=f'C{k}',
                alpha=0.5,
                edgecolor=f'C{k}',
                label=f'{sensor} gated (/diagnostics, per interval)',
            )
    ekf = c.NODE_EKF
    logs = [r for r in s.get('log', ()) if r[2].endswith(f'.{ekf}') or r[2] == ekf]
    rej = [r for r in logs if 'rejected' in r[3]]  # at any level (WARN, or INFO if throttled)
    if rej:
        ax = axs[4]
        ax.plot(
            [r[0] for r in rej],
            np.full(len(rej), 0.5),
            'kv',
            ms=7,
            label='EKF rejection logged (/rosout)',
        )
    axs[4].set_ylabel('rejections')
    axs[4].set_ylim(bottom=0)
    axs[4].yaxis.set_major_locator(MaxNLocator(integer=True))
    axs[4].set_title(f'EKF gate rejections: {total} in the run', fontsize=10)
    for a in axs:
        a.grid(True)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8, ncol=4)
    axs[-1].set_xlabel('time (s)')
    figs['ekf'] = fig
    for f in figs.values():
        f.tight_layout()
    return figs


def figures(run: dict, t0: float, out: str, prefix: str = '') -> list:
    """Write the figures as PNG into ``out`` (``<prefix><name>.png``); their paths."""
    import matplotlib.pyplot as plt

    os.makedirs(out, exist_ok=True)
    written = []
    for name, fig in make_figures(run, t0).items():
        p = os.path.join(out, f'{prefix}{name}.png')
        fig.savefig(p, dpi=110, bbox_inches='tight')  # the legends below the axes
        plt.close(fig)
        written.append(p)
    return written
