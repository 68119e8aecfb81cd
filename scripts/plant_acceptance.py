#!/usr/bin/env python3
"""Measures the plant-and-sensors "Must show" figures and records them (docs/results/plant.md).

DP with the unchanged default gains and filter on the 6-DOF plant, 300 sim-s of station keeping
in the 50 N-equivalent current (plus its Gauss-Markov variation), EKF in the loop, once with the
`field` and once with the `harsh` sensor profile; the paper's 4-DOF plant under the same two
profiles for reference; then the headless simulator speed (`scripts/bench_sim.py`). Prints every
figure with its target, writes docs/results/plant.json + .md and footprint / error PNGs.

    .venv/bin/python scripts/plant_acceptance.py [--duration 300] [--seed 1] [--no-bench] \
        [--out DIR]
"""

import json
import os
import sys

import cli_common as cli
from acceptance import OUT, exit_code, footprint_png, run, run_row, write_checks

from rov_sim.plants import PAPER4DOF, SIXDOF

ROOT = cli.ROOT

TARGETS = {'6dof_field': 0.10, '6dof_harsh': 0.30, '6dof_harsh_ekf-dvl-bias': 0.30}


def error_png(traces, path):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name, csv in traces:
        d = np.genfromtxt(csv, delimiter=',', names=True)
        ne = np.hypot(d['n'] - d['sp_n'], d['e'] - d['sp_e'])
        ax[0].plot(d['t'], ne, lw=0.8, label=name)
        if 'est_n' in d.dtype.names:
            ax[1].plot(
                d['t'], np.hypot(d['est_n'] - d['n'], d['est_e'] - d['e']), lw=0.8, label=name
            )
    ax[0].axvline(d['metrics_from_s'][0], color='k', lw=0.6, ls=':')
    ax[0].set_ylabel('N-E distance to setpoint (m)')
    ax[1].set_ylabel('EKF N-E error (m)')
    ax[1].set_xlabel('sim time (s)')
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
        a.set_ylim(bottom=0)
    ax[0].set_title('Station keeping, default gains and filter (dotted: metrics start)')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print(f'[plant] wrote {path}')


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_duration(ap, 300.0, help='sim-seconds of each run')
    cli.add_seed(ap, 1, help='noise seed')
    ap.add_argument('--no-bench', action='store_true', help='skip scripts/bench_sim.py')
    cli.add_out(
        ap,
        OUT,
        help='directory of the reports, traces, plant.json/.md, sim_bench.json and the PNGs',
    )
    a = ap.parse_args(argv)
    cli.check_duration(ap, a, allow_zero=False)
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    out = a.out
    os.makedirs(out, exist_ok=True)
    runs = {}
    preset = os.path.join(ROOT, 'ros2_ws', 'src', 'rov_ekf', 'config', 'ekf_dvl_bias.yaml')
    for plant in (SIXDOF, PAPER4DOF):
        for noise in ('field', 'harsh'):
            name = f'{plant}_{noise}'
            runs[name] = run(
                name,
                ['--speed', '0', '--plant', plant, '--noise', noise],
                a.duration,
                a.seed,
                prefix='plant',
                out=out,
            )
        # harsh sensors with the EKF preset for a fast-wandering DVL bias (harsh DVL figures)
        name = f'{plant}_harsh_ekf-dvl-bias'
        runs[name] = run(
            name,
            ['--speed', '0', '--plant', plant, '--noise', 'harsh', '--params', preset],
            a.duration,
            a.seed,
            prefix='plant',
            out=out,
        )
    checks = []

    def check(what, value, target, ok):
        checks.append(dict(what=what, value=value, target=target, ok=bool(ok)))
        print(f'[plant] {"PASS" if ok else "FAIL"} {what}: {value} (target {target})', flush=True)

    for name, lim in TARGETS.items():
        r = runs[name]
        check(f'{name} exit code', r['exit_code'], 0, r['exit_code'] == 0)
        check(f'{name} ne_mean_m', round(r['ne_mean_m'], 4), f'<= {lim}', r['ne_mean_m'] <= lim)
    bench = None
    if not a.no_bench:
        import subprocess

        bj = os.path.join(out, 'sim_bench.json')
        subprocess.run(
            [
                sys.executable,
                os.path.join(ROOT, 'scripts', 'bench_sim.py'),
                '--json',
                bj,
                '--md',
                os.path.join(out, 'sim.md'),
            ],
            cwd=ROOT,
            check=True,
        )
        with open(bj) as f:
            bench = json.load(f)
        for k in ('rt_factor_6dof', 'rt_factor_paper4dof'):
            check(k, bench[k], '>= 2000', bench[k] >= 2000.0)
    traces = [(n, os.path.join(out, f'plant_{n}_trace.csv')) for n in runs]
    footprint_png(traces[:3], os.path.join(out, 'plant_footprint.png'))
    error_png(traces, os.path.join(out, 'plant_error.png'))
    with open(os.path.join(out, 'plant.json'), 'w') as f:
        json.dump(dict(runs=runs, bench=bench, checks=checks), f, indent=2)
    with open(os.path.join(out, 'plant.md'), 'w') as f:
        f.write(
            '# Plant and sensors: measured figures\n\n'
            f'Written by `scripts/plant_acceptance.py`: {a.duration:g} sim-s of station '
            f'keeping, seed {a.seed}, default gains (field trial) and the default EKF, '
            'DP engaged at 5 s, metrics from 25 s. `_ekf-dvl-bias`: the same with '
            '`--params ros2_ws/src/rov_ekf/config/ekf_dvl_bias.yaml` (the default '
            "filter's DVL bias states with the harsh DVL's bias random walk, 1e-3 "
            "m/s/sqrt(s), instead of the field DVL's 2e-4).\n\n"
            '| run | exit | ne_mean_m | ne_std_m | ne_max_m | down_rms_m | heading_rms_deg '
            '| wall s |\n|---|---|---|---|---|---|---|---|\n'
        )
        for n, r in runs.items():
            f.write(run_row(n, r, heading_digits=2) + f' {r["wall_time_s"]:.1f} |\n')
        write_checks(f, checks)
        f.write('\n![footprints](plant_footprint.png)\n\n![errors](plant_error.png)\n')
    return exit_code(checks)


if __name__ == '__main__':
    sys.exit(main())
