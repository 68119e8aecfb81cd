#!/usr/bin/env python3
"""From a recording to pictures: the standard figures and the --report metrics of an MCAP file.

    scripts/plot RUN.mcap [--out DIR] [--prefix P] [--json FILE] [--metrics-from S]

RUN.mcap is a recording of `./scripts/run --record` (simulator or `--vehicle bridge`) or of any
rosbag2 MCAP recording of the suite's topics. The messages are replayed in the order they were
received (the file order) through `rov_bringup.mission.RunMetrics`, the class the operator node
computes the --report with, so a simulated run gives the --report's numbers and a recording
from the real vehicle gets the same analysis. Without ground truth (a vehicle) the metrics are
computed on the EKF estimate (`odometry/filtered`) and say so (`pose_source`).

Figures (PNG in DIR, default RUN_plots/ next to the file; ``--prefix P``: P<name>.png):

* footprint.png: the plan view (the whole track, the setpoint(s), the net cage ``NET_CAGE``,
  the distance to it) and the N-E error around the setpoint from ``metrics_from_s`` on (truth,
  estimate) with the mean and the 95 % circle (the 95th percentile of the horizontal error);
* pose.png: N, E, D (m) and yaw (deg) over time, truth, estimate and setpoint;
* errors.png: N-E, depth and heading error against the setpoint over time;
* estimates.png: the adaptive estimates (``dp/estimates``);
* thrust.png: one panel per thruster, the normalized commands (``thrusters/command``);
* ekf.png: the estimate's standard deviations (odometry covariance; m and deg on their own
  axes), the sensor residuals (USBL and depth in m, compass in deg, minus the estimate at the
  measurement stamp) and the EKF's gate rejections as events (the rise of each
  ``<sensor>_gated`` counter of ``/diagnostics`` per interval, and the EKF's rejection
  records of ``/rosout`` at their log time).

The --json file has the --report keys plus ``ne_p95_m``, ``net_cage`` (with ``min_margin_m``,
the closest the pose came to the net) and ``rosout`` (the log records per level and node, the
WARN and worse ones listed; also printed).

``metrics_from_s`` comes from the recording's metadata (the scenario of the run), else
``--metrics-from``, else 20 s after DP first engaged.
"""

import json
import os
import sys

import cli_common as cli

from rov_bringup.plots import figures, metrics_from, read_run, report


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
    ap.add_argument(
        '--prefix', metavar='P', default='', help='file name prefix of the figures (P<name>.png)'
    )
    ap.add_argument('--no-figures', action='store_true', help='only the metrics')
    a = ap.parse_args(argv)
    if not os.path.exists(a.mcap):
        ap.error(f'{a.mcap}: no such file')
    if a.out is None:
        a.out = os.path.splitext(a.mcap)[0] + '_plots'
    return a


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
    lg = r['rosout']
    print(
        f'[plot] /rosout: {lg["records"]} log records {lg["by_level"]}'
        + ''.join(f'\n[plot]   {t:9.3f} s {lv} [{n}] {m}' for t, lv, n, m in lg['warnings'][:50]),
        flush=True,
    )
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(r, f, indent=2)
    if not a.no_figures:
        for p in figures(run, t0, a.out, a.prefix):
            print(f'[plot] wrote {p}', flush=True)
    run['metrics'].close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
