#!/usr/bin/env python3
"""Monte Carlo consistency and accuracy of the EKF (rov_ekf.ekf.DpEkf), headless on the core.

Each run (seed k): the 4-DOF plant rov_sim.dynamics.Paper4DofPlant of the vehicle file, with a
random constant NED current force, is driven by a PID on the TRUE state (the estimator is not in
the loop, so every filter variant sees the same truth) through the pseudo-inverse allocation.
Schedule: station keeping, then a manoeuvre (a 6 m box with 0.25 m/s legs and a heading turn
through +-180 deg), then station keeping again. Sensors (own seeded generator): the rates and
white noise of rov_sim's `field` profile (rov_sim.sensors.FIELD_SPECS; the USBL sigma at its 5 m
slant range), the DVL with that profile's bias random walk on u, v and w, from an initial value
drawn with --dvl-bias-sigma0 (default the profile's: none). The achieved wrench (B f of the
applied thrust) is the model-aided filter's input at 100 Hz.

Variants per run, same truth and noise: nominal; 5 % USBL outliers of 3-10 m; USBL delayed 1 s
(re-filtered at its stamp); USBL delayed 1 s, applied at arrival (no compensation); a 20 s DVL
dropout. NEES is evaluated every 0.5 s after `--settle` seconds on the full filter state.
The parts: rov_bringup.montecarlo (truth, filters, metrics, report).

    .venv/bin/python scripts/ekf_montecarlo.py --runs 50 --json docs/results/ekf.json
    .venv/bin/python scripts/ekf_montecarlo.py --runs 50 --dvl-bias-sigma0 0.003 --no-md \
        --json docs/results/ekf_bias0.json        # a DVL with an initial bias as well

Writes FILE (sections: run, sensors, truth, filter, nominal, outliers, delay,
delay_uncompensated, dropout, heading, compare, checks) and, into --out (default docs/results),
ekf.md and the PNGs ekf_errors.png, ekf_dropout_nees.png.
"""

import json
import multiprocessing as mp
import os
import sys
import time

import cli_common as cli

from rov_bringup.montecarlo import filters, metrics, report


def parse_args(argv=None):
    ap = cli.parser(__doc__.split('\n')[0])
    ap.add_argument('--runs', metavar='N', type=int, default=50, help='seeded runs (default 50)')
    cli.add_seed(ap, 0, help='seed of the first run; the runs are seeds SEED .. SEED + N - 1')
    cli.add_json(
        ap,
        os.path.join(cli.RESULTS, 'ekf.json'),
        help='write the report here (default docs/results/ekf.json)',
    )
    cli.add_out(
        ap,
        cli.RESULTS,
        help='directory of ekf.md and the PNGs (and of ekf_bias0.json, read for ekf.md)',
    )
    cli.add_duration(ap, 140.0, help='simulated seconds per run')
    ap.add_argument(
        '--settle', metavar='S', type=float, default=20.0, help='evaluate from this time (s)'
    )
    ap.add_argument(
        '--model',
        choices=tuple(filters.CONFIGS),
        default=filters.KINEMATIC,
        help='the filter all figures are measured on (kinematic = the node default, '
        'with the DVL bias states)',
    )
    ap.add_argument(
        '--compare',
        action='store_true',
        default=True,
        help='also run the other filter configurations (nominal only)',
    )
    ap.add_argument('--no-compare', dest='compare', action='store_false')
    ap.add_argument(
        '--model-error',
        metavar='X',
        type=float,
        default=0.0,
        help='relative 1-sigma error of M, D_l, D_n of the truth vs the file',
    )
    ap.add_argument(
        '--dvl-bias-sigma0',
        metavar='SIGMA',
        type=float,
        default=None,
        help="initial DVL bias sigma of the truth (m/s; default: the field profile's)",
    )
    cli.add_jobs(ap, max(1, os.cpu_count() or 1), help='worker processes')
    ap.add_argument('--no-md', action='store_true', help='do not write ekf.md or its PNGs')
    a = ap.parse_args(argv)
    if a.runs < 1:
        ap.error('--runs must be >= 1')
    cli.check_jobs(ap, a)
    cli.check_duration(ap, a, allow_zero=False)
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    models = [a.model] + ([m for m in filters.CONFIGS if m != a.model] if a.compare else [])
    t0 = time.monotonic()
    jobs = [
        (s, a.duration, a.settle, models, a.model_error, a.dvl_bias_sigma0)
        for s in range(a.seed, a.seed + a.runs)
    ]
    results = []
    with mp.Pool(a.jobs) as pool:
        for r in pool.imap(filters.run_seed, jobs):
            results.append(r)
            print(report.run_line(r, models, a.settle, a.runs, a.seed), flush=True)
    rep, nom, drop = metrics.build_report(
        results,
        models,
        a.settle,
        duration_s=a.duration,
        model_error=a.model_error,
        dvl_bias_sigma0=a.dvl_bias_sigma0,
        first_seed=a.seed,
    )
    rep['run']['wall_s'] = time.monotonic() - t0
    if not a.no_md:
        report.plots(nom, drop, models[0], a.settle, a.out)
    rep['checks'] = metrics.checks(rep)
    with open(a.json, 'w') as f:
        json.dump(rep, f, indent=1)
    report.print_report(rep)
    if not a.no_md:
        report.write_md(rep, os.path.relpath(a.json, cli.ROOT), a.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
