#!/usr/bin/env python3
"""Tune one control law's gains for a vehicle with Optuna on top of campaigns: TPE sampler,
median pruning after each run of a trial, the study in a journal file (a second invocation
resumes it; several processes on a shared file share it). The objective is a weighted sum of
the N-E, depth and heading errors and the thrust usage over a TRAINING set of scenarios, seeds
and vehicle variations (rov_bringup/campaigns/objective.py); the best gains are scored on a
HELD-OUT set next to the default gains.

    scripts/tune.py --law NAME [--trials N] [--json FILE] [--out DIR] [--workers N]
                    [--scheduler tcp://HOST:8786] [--vehicle-file FILE] [--train-duration S]
                    [--test-duration S] [--weights ne=1,depth=0.5,heading=0.01,thrust=0.2]
                    [--nominal-model] [--engine headless|graph]

The runs go headless (rov_bringup.headless, equal to the graph) unless ``--engine graph``.

Writes to --out (default docs/results/runs/tune/LAW): LAW_tuned.yaml (the best gains as a
--params file for scripts/launch.py), tune.json, tune.md, history.png, importance.png, the
study journal and the runs' result stores.
"""

import json
import os
import sys

import cli_common as cli

from rov_bringup.campaigns import engine, objective, tuning


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    ap.add_argument('--law', required=True, choices=sorted(objective.SPACES))
    ap.add_argument('--trials', type=int, default=40, help='trials of the study (40)')
    cli.add_json(ap)
    ap.add_argument('--out', metavar='DIR', default=None)
    ap.add_argument('--workers', '--jobs', dest='workers', type=int, default=2)
    ap.add_argument('--scheduler', metavar='ADDR', default=None, help='Dask scheduler address')
    ap.add_argument('--vehicle-file', metavar='FILE', default=None, help='vehicle to tune for')
    ap.add_argument('--plant', default=None, choices=cli.plants())
    ap.add_argument('--train-duration', type=float, default=None, help='sim-s per training run')
    ap.add_argument('--test-duration', type=float, default=None, help='sim-s per held-out run')
    ap.add_argument('--weights', default=None, help='objective weights, e.g. ne=1,thrust=0.1')
    ap.add_argument('--seed', type=int, default=0, help='sampler seed (0)')
    ap.add_argument('--timeout', type=float, default=900.0, help='per-run wall limit (900 s)')
    ap.add_argument(
        '--nominal-model',
        action='store_true',
        help='the law starts from the nominal (Appendix A) model: psi_hat_initial, the '
        "fixed-model laws' feedforward (default: only disturbance-adaptive, as field-1)",
    )
    ap.add_argument('--no-progress', action='store_true')
    cli.add_engine(ap, help="the runs' engine")
    a = ap.parse_args(argv)
    if a.trials < 1:
        ap.error('--trials must be >= 1')
    w = {}
    if a.weights:
        for kv in a.weights.split(','):
            k, _, v = kv.partition('=')
            if k not in objective.WEIGHTS:
                ap.error(f'--weights: unknown term {k}; known {list(objective.WEIGHTS)}')
            w[k] = float(v)
    a.weights = w
    return a


def sets(a):
    train = [(s, v, n, a.train_duration if a.train_duration else d) for s, v, n, d in tuning.TRAIN]
    test = [(s, v, n, a.test_duration if a.test_duration else d) for s, v, n, d in tuning.TEST]
    return train, test


def main(argv=None) -> int:
    a = parse_args(argv)
    out = a.out or os.path.join(cli.RESULTS, 'runs', 'tune', a.law)
    train, test = sets(a)
    backend = engine.make_backend(a.workers, a.scheduler)
    try:
        res = tuning.tune(
            a.law,
            a.trials,
            out,
            backend,
            train=train,
            test=test,
            weights=a.weights,
            seed=a.seed,
            timeout_s=a.timeout,
            plant=a.plant,
            vehicle_file=a.vehicle_file,
            progress=not a.no_progress,
            nominal_model=a.nominal_model,
            engine=a.engine,
        )
    finally:
        backend.close()
    with open(os.path.join(out, 'tune.md'), 'w') as f:
        f.write(tuning.report_md(res))
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=2)
    print(
        json.dumps({k: res[k] for k in ('law', 'train_score', 'test_score', 'default_test_score')})
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
