#!/usr/bin/env python3
"""Measures the "Must show" figures of the end-to-end DP loop and records them.

Runs the main job (the launcher, what `./scripts/run` executes) for 120 sim-seconds with
field noise and the EKF in the loop: one process and multiprocess, each at --speed 0 (as fast as
possible) and --speed 1 (real time), same seed. Prints every figure, checks it against its
target, writes docs/results/acceptance.json + .md and a DP footprint PNG.

    .venv/bin/python scripts/acceptance.py [--duration 120] [--seed 1] [--skip-realtime] [--out DIR]
"""

import json
import os
import sys

import cli_common as cli

from rov_bringup.results import exit_code, footprint_png, run_row, write_checks
from rov_bringup.results import run as _run

ROOT = cli.ROOT
OUT = cli.RESULTS


def run(name, args, duration, seed, prefix='acceptance', out=OUT):
    """One launcher run (rov_bringup.results.run), its report and trace in `out`."""
    return _run(name, args, duration, seed, prefix=prefix, out=out, cwd=ROOT)


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_duration(ap, 120.0, help='sim-seconds of each run')
    cli.add_seed(ap, 1, help='noise seed')
    ap.add_argument('--skip-realtime', action='store_true', help='skip the --speed 1 runs')
    cli.add_out(ap, OUT, help='directory of the reports, traces, acceptance.json/.md and the PNG')
    a = ap.parse_args(argv)
    cli.check_duration(ap, a, allow_zero=False)
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    out = a.out
    os.makedirs(out, exist_ok=True)
    runs = {
        'one_process_speed0': run(
            'one_process_speed0', ['--speed', '0'], a.duration, a.seed, out=out
        ),
        'multiprocess_speed0': run(
            'multiprocess_speed0', ['--speed', '0', '--multiprocess'], a.duration, a.seed, out=out
        ),
    }
    if not a.skip_realtime:
        runs['one_process_speed1'] = run(
            'one_process_speed1', ['--speed', '1'], a.duration, a.seed, out=out
        )
        runs['multiprocess_speed1'] = run(
            'multiprocess_speed1', ['--speed', '1', '--multiprocess'], a.duration, a.seed, out=out
        )
    checks = []

    def check(what, value, target, ok):
        checks.append(dict(what=what, value=value, target=target, ok=bool(ok)))
        print(f'[acceptance] {"PASS" if ok else "FAIL"} {what}: {value} (target {target})')

    for name in ('one_process_speed0', 'multiprocess_speed0'):
        r = runs[name]
        check(f'{name} exit code', r['exit_code'], 0, r['exit_code'] == 0)
        check(f'{name} ne_mean_m', round(r['ne_mean_m'], 4), '<= 0.114', r['ne_mean_m'] <= 0.114)
        check(
            f'{name} heading_rms_deg',
            round(r['heading_rms_deg'], 3),
            '<= 2',
            r['heading_rms_deg'] <= 2.0,
        )
        ratio = r['wall_time_s'] / r['sim_time_s']
        if name.startswith('one_process'):
            check(f'{name} wall/sim', round(ratio, 4), '<= 0.2', ratio <= 0.2)
        else:
            # the issue sets the wall-time limit for the one-process main job; for --multiprocess
            # it asks for exit 0 and the same accuracy. Reported, not judged.
            print(f'[acceptance] INFO {name} wall/sim: {ratio:.4f} (one-process limit 0.2)')
            checks.append(
                dict(
                    what=f'{name} wall/sim (informational)',
                    value=round(ratio, 4),
                    target='(0.2 applies to one process)',
                    ok=True,
                )
            )
    if not a.skip_realtime:
        for mode in ('one_process', 'multiprocess'):
            r0, r1 = runs[f'{mode}_speed0'], runs[f'{mode}_speed1']
            rel = abs(r1['ne_mean_m'] - r0['ne_mean_m']) / r0['ne_mean_m']
            check(
                f'{mode} ne_mean speed 1 vs 0 relative difference',
                round(rel, 4),
                '<= 0.05',
                rel <= 0.05,
            )
    footprint_png(
        [
            (n, os.path.join(out, f'acceptance_{n}_trace.csv'))
            for n in ('one_process_speed0', 'multiprocess_speed0')
        ],
        os.path.join(out, 'acceptance_footprint.png'),
    )
    with open(os.path.join(out, 'acceptance.json'), 'w') as f:
        json.dump(dict(runs=runs, checks=checks), f, indent=2)
    with open(os.path.join(out, 'acceptance.md'), 'w') as f:
        f.write(
            '# End-to-end DP loop: measured figures\n\n'
            f'Written by `scripts/acceptance.py` ({a.duration:g} sim-s, seed {a.seed}, '
            'field noise, EKF in the loop, field-trial gains).\n\n'
            '| run | exit | ne_mean_m | ne_std_m | ne_max_m | down_rms_m | heading_rms_deg '
            '| sim s | wall s | wall/sim |\n|---|---|---|---|---|---|---|---|---|---|\n'
        )
        for n, r in runs.items():
            sim, wall = r['sim_time_s'], r['wall_time_s']
            f.write(run_row(n, r) + f' {sim:.1f} | {wall:.1f} | {wall / sim:.3f} |\n')
        write_checks(f, checks)
        f.write('\n![DP footprint](acceptance_footprint.png)\n')
    return exit_code(checks)


if __name__ == '__main__':
    sys.exit(main())
