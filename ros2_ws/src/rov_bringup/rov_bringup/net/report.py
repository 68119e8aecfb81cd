"""The net-inspection results: net_inspection.json ({"cases": [...]}), net_inspection.md (the
table, limits and measured numbers), the PNGs (per case and plant: the plan view with the net
and the distance over time; the coverage map of the sector) and the MCAP of the coverage
(the fraction over time, the map, the truth distance)."""

import math
import os

import numpy as np

from rov_bringup.missions.report import _fmt, case_table, write_json  # noqa: F401 (write_json: the CLI's)
from rov_bringup.net import metrics as nm
from rov_bringup.net.cases import CASES, NET_T, mean_current

SKIP = ('case', 'plant', 'engine', 'pass', 'limits', 'wall_s', 'reasons', 'estimator')


def _limit(op_v):
    op, v = op_v
    return f'must be {_fmt(v)}' if op == 'is' else f'{op} {_fmt(v)}'


def summary_table(rows) -> str:
    """The net cases' :func:`rov_bringup.missions.report.case_table` (their (op, value) limits)."""
    return case_table(rows, CASES, lambda case, per: CASES[case].limits, _limit)


def markdown(rows, meta, figures, mcap=None) -> str:
    out = [
        '# Net inspection: net-relative navigation, net following and coverage (issue 28)',
        '',
        f'Written by `{meta["command"]}` ({meta["engine"]} engine, field noise, seed '
        f"{meta['seed']}); metrics on ground truth against the simulator's net (rov_sim/net.py, "
        'deformed by the current as config/net.yaml says; the controller does not know that '
        "shape). The chain is the twin's: the forward DVL's 4 beams by ray intersection with "
        'the net (noise, grazing incidence, faults) -> the net-relative estimator (the plane '
        "fit, lock and loss) -> the supervisor's net modes -> the DP law -> the plant. Every "
        'number below is in [net_inspection.json](net_inspection.json). `pass`: every metric '
        'within its limit.',
        '',
        summary_table(rows),
    ]
    fails = [r for r in rows if not r['pass']]
    if fails:
        out += ['## Not met', '']
        for r in fails:
            c = CASES[r['case']]
            bad = [
                f'`{k}` {_fmt(r.get(k))} (limit {_limit(v)})'
                for k, v in c.limits.items()
                if not c.within(k, r.get(k))
            ]
            out.append(f'- `{r["case"]}` on {r["plant"]}: ' + ', '.join(bad) + '.')
        out.append('')
    out += ['## The cases', '']
    for name, c in CASES.items():
        out.append(f'- `{name}` ({c.duration_s:g} s): {c.description}.')
    out += [
        '',
        "The metrics: `distance_err_rms_m` (the body origin's distance to the real net minus "
        "d, over the follower's `follow` state), `relative_heading_rms_deg` (the heading "
        "minus the heading of the net's normal there, same samples), `speed_err_rms_frac` "
        '(the speed along the net against U while the reference cruises at U), '
        '`distance_min_m` (from the start of the net mode on), `contacts` (entries of the '
        f'body origin within {nm.CONTACT_CLEARANCE_M:g} m of the net), `coverage_frac` (the '
        "share of the sector's azimuth x depth cells that the camera saw: rov_bringup/net/"
        'coverage.py, 5 camera frames per second from the true pose), `resumes` (net '
        'following again, within 0.15 m rms of d over the last 10 s, after the lock came '
        'back), `all_refused_or_limited` (each command toward the net refused or limited, '
        'with a reason naming the keep-out or the cage: `reasons`).',
        '',
    ]
    extra = []
    for r in rows:
        keys = [k for k in r if k not in SKIP and k not in CASES[r['case']].limits]
        extra.append(
            f'- `{r["case"]}` {r["plant"]}: '
            + ', '.join(f'{k} {_fmt(r[k])}' for k in keys)
            + f'; estimator {r.get("estimator")}; {r.get("wall_s")} s wall'
        )
    out += ['## Other measured values', ''] + extra + ['']
    ko = [r for r in rows if r['case'] == 'keep-out']
    if ko:
        out += ["## The keep-out's reasons", '']
        for r in ko:
            out.append(f'- {r["plant"]}:')
            out += [f'  - {x}' for x in r.get('reasons', [])]
        out.append('')
    if mcap:
        out += [
            '## The coverage in an MCAP',
            '',
            f'[{os.path.basename(mcap["file"])}]({os.path.basename(mcap["file"])}) '
            f'({mcap["size_kb"]} kB): `{mcap["case"]}` on {mcap["plant"]}, '
            '`net/coverage_fraction` (std_msgs/Float64, each camera frame), '
            '`net/distance_truth` (std_msgs/Float64) and the final `net/coverage_map` '
            '(sensor_msgs/Image, mono8, azimuth across, depth down), stamped in sim time; '
            f'final fraction {mcap["fraction"]:.3f}.',
            '',
        ]
    out += ['## Figures', '']
    for fig in figures:
        out.append(f'![{os.path.basename(fig)}]({os.path.basename(fig)})')
        out.append('')
    return '\n'.join(out) + '\n'


def _plt():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def figure(row, data, path):
    """Plan view (the net at the vehicle's depth, the track) and the distance over time."""
    plt = _plt()
    net, case = data['net_model'], CASES[row['case']]
    t, eta = data['t'], data['eta']
    dist = data['net_truth_distance']
    cur = mean_current(data)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.4))
    th = np.linspace(-0.3, math.pi / 2 + 0.3, 300)
    for z, st in ((float(np.median(eta[:, 2])), '-'),):
        r = np.array([net.radius_at(x, z, cur) for x in th])
        a.plot(
            net.centre_e + r * np.sin(th),
            net.centre_n + r * np.cos(th),
            'r' + st,
            lw=1.0,
            label=f'net at {z:.1f} m (truth)',
        )
    r0 = net.radius_m
    a.plot(r0 * np.sin(th), r0 * np.cos(th), 'r:', lw=0.7, label='nominal net')
    a.plot(eta[:, 1], eta[:, 0], lw=1.1, label='vehicle (truth)')
    k = slice(None, None, 500)
    a.quiver(
        eta[k, 1],
        eta[k, 0],
        np.sin(eta[k, 3]),
        np.cos(eta[k, 3]),
        scale=25,
        width=0.004,
        color='k',
        label='heading',
    )
    span = np.ptp(eta[:, :2], axis=0).max() + 4.0
    cn, ce = np.mean(eta[:, 0]), np.mean(eta[:, 1])
    a.set_xlim(ce - span / 2, ce + span / 2)
    a.set_ylim(cn - span / 2, cn + span / 2)
    a.set_aspect('equal')
    a.set_xlabel('E (m)')
    a.set_ylabel('N (m)')
    a.legend(fontsize=7, loc='lower left')
    a.set_title(f'{row["case"]} ({row["plant"]}): plan view')
    sel = t >= NET_T - 2.0
    b.plot(t[sel], dist[sel], lw=1.0, label='distance to the net (truth, m)')
    dref = data.get('net_distance_m')
    if dref is not None:
        b.plot(t[sel], dref[sel], lw=0.7, alpha=0.7, label='estimate (dp/state)')
    b.axhline(1.5, color='g', ls='--', lw=0.8, label='d = 1.5 m')
    b.axhline(1.0, color='r', ls='--', lw=0.8, label='keep-out 1.0 m')
    for a0, a1 in case.beam_faults:
        b.axvspan(a0, a1, color='orange', alpha=0.25, label='all beams dropped')
    b.set_ylim(0.0, max(4.5, float(np.nanmax(dist[sel])) + 0.2))
    b.set_xlabel('t (s)')
    b.set_ylabel('m')
    b.grid(alpha=0.3)
    b.legend(fontsize=7)
    b.set_title('distance over time (' + ('pass' if row['pass'] else 'FAIL') + ')')
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def coverage_figure(row, grid, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 3.6))
    az = np.degrees(grid.az_edges)
    ax.pcolormesh(
        az, grid.depth_edges, grid.covered.T.astype(float), cmap='Greens', vmin=0, vmax=1.3
    )
    ax.invert_yaxis()
    ax.set_xlabel('azimuth from the cage centre (deg)')
    ax.set_ylabel('depth (m)')
    ax.set_title(
        f'{row["case"]} ({row["plant"]}): camera coverage of the net, {100 * grid.fraction:.1f} % '
        'of the sector (green: seen)'
    )
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_mcap(path, row, data, case) -> dict:
    """The coverage of a run in an MCAP (rov_bringup.mcap_record): the fraction over time at
    each camera frame, the truth distance, the final map as an image."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image
    from std_msgs.msg import Float64

    from rov_bringup import mcap_record as mr

    grid = nm.coverage(
        data['eta'][:0], data['net_model'], mean_current(data), [0.0, 90.0], [3.0, 8.0]
    )  # an empty grid of the same sector: filled frame by frame below
    rec = mr.McapRecorder(path, threaded=False, metadata={'net_inspection': _meta(row)})
    ch_f = rec.add_channel(
        '/rov/net/coverage_fraction',
        'std_msgs/msg/Float64',
        mr.full_definition('std_msgs/msg/Float64'),
    )
    ch_d = rec.add_channel(
        '/rov/net/distance_truth',
        'std_msgs/msg/Float64',
        mr.full_definition('std_msgs/msg/Float64'),
    )
    ch_m = rec.add_channel(
        '/rov/net/coverage_map',
        'sensor_msgs/msg/Image',
        mr.full_definition('sensor_msgs/msg/Image'),
    )
    t, eta = data['t'], data['eta']
    dist = data['net_truth_distance']
    for i in range(0, len(t), 10):
        grid.observe(eta[i])
        ns = int(round(t[i] * 1e9))
        rec.push(ch_f, ns, serialize_message(Float64(data=grid.fraction)))
        rec.push(ch_d, ns, serialize_message(Float64(data=float(dist[i]))))
        if len(rec._q) > 1000:
            rec.write_queued()
    img = Image()
    ns = int(round(t[-1] * 1e9))
    img.header.stamp.sec, img.header.stamp.nanosec = ns // 10**9, ns % 10**9
    img.header.frame_id = 'net_azimuth_depth'
    cov = (grid.covered.T * 255).astype(np.uint8)  # rows: depth, columns: azimuth
    img.height, img.width = int(cov.shape[0]), int(cov.shape[1])
    img.encoding, img.is_bigendian, img.step = 'mono8', 0, int(cov.shape[1])
    img.data = cov.tobytes()
    rec.push(ch_m, ns, serialize_message(img))
    rec.write_queued()
    rec.close()
    return dict(
        file=path,
        size_kb=round(os.path.getsize(path) / 1e3, 1),
        case=row['case'],
        plant=row['plant'],
        fraction=grid.fraction,
        written=rec.written,
    )


def _meta(row):
    return {k: str(v) for k, v in row.items() if k not in ('limits', 'reasons')}
