#!/usr/bin/env python3
"""Headless speed of the simulator: each plant plus all sensor models stepped at 100 Hz (dt =
0.01 s) exactly as the sim node does per step (plant step, then the sensors that are due), with a
fixed non-zero thruster command, no ROS. Prints and writes the real-time factors (sim seconds per
wall second).

    scripts/bench_sim.py [--json FILE] [--duration SIM_S] [--noise field|harsh|none] [--seed N]
                         [--md FILE]
"""

import json
import os
import platform
import sys
import time

import cli_common as cli
import numpy as np

from rov_msgs_py.vehicle import load_vehicle
from rov_sim._jit import HAVE_NUMBA
from rov_sim.dynamics import Paper4DofPlant
from rov_sim.plant6dof import SixDofPlant
from rov_sim.plants import PAPER4DOF, SIXDOF
from rov_sim.sensors import SensorSuite

ROOT = cli.ROOT
#: the plants measured, in the order of the results page
BENCH_PLANTS = (SIXDOF, PAPER4DOF)

DT_NS = 10_000_000


def make(plant, vehicle, seed=1):
    if plant == SIXDOF:
        p = SixDofPlant(vehicle, current_ned=[0.16, 0.19, 0.0], current_sigma=0.02, seed=seed)
    elif plant == PAPER4DOF:
        p = Paper4DofPlant(vehicle, tau_c_ned=[50.0, 50.0, 0.0, 0.0])
    else:
        raise ValueError(f'unknown plant "{plant}"')
    return p


def run(plant, vehicle, sim_s, noise, seed=1):
    p = make(plant, vehicle, seed)
    s = SensorSuite(noise, seed)
    u = np.array([0.3, 0.3, 0.3, 0.3, 0.45, 0.45])
    n = int(round(sim_s * 1e9 / DT_NS))
    # warm-up (JIT compilation / caches), not timed
    for _ in range(200):
        p.step(0.01, u)
    t_ns = 0
    msgs = 0
    t0 = time.perf_counter()
    for _ in range(n):
        p.step(0.01, u)
        t_ns += DT_NS
        if t_ns >= s.next_event_ns:
            msgs += len(s.sample(t_ns, p.eta, p.nu))
    wall = time.perf_counter() - t0
    assert np.all(np.isfinite(p.eta))
    return sim_s / wall, wall, msgs


def parse_args(argv=None):
    ap = cli.parser(__doc__)
    cli.add_json(ap, help='write {' + ', '.join(f'"rt_factor_{p}"' for p in BENCH_PLANTS) + '}')
    cli.add_duration(ap, 1800.0, help='sim seconds per plant', aliases=('--seconds',))
    cli.add_noise(ap, 'field')
    cli.add_seed(ap, 1, help='seed of the sensor noise and the 6-DOF current')
    ap.add_argument('--repeats', metavar='N', type=int, default=3, help='best of N')
    ap.add_argument(
        '--md',
        metavar='FILE',
        default=os.path.join(cli.RESULTS, 'sim.md'),
        help='write the results page here ("" = do not)',
    )
    a = ap.parse_args(argv)
    cli.check_duration(ap, a, allow_zero=False)
    if a.repeats < 1:
        ap.error('--repeats must be >= 1')
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    vehicle = load_vehicle()
    res = {}
    detail = {}
    for plant in BENCH_PLANTS:
        runs = [run(plant, vehicle, a.duration, a.noise, a.seed) for _ in range(a.repeats)]
        best = max(runs, key=lambda r: r[0])
        res[f'rt_factor_{plant}'] = round(best[0], 1)
        detail[plant] = dict(
            all=[round(r[0], 1) for r in runs], wall_s=round(best[1], 3), messages=best[2]
        )
        print(
            f'{plant:10s}: {best[0]:8.0f}x real time ({a.duration:g} sim s in {best[1]:.3f} s '
            f'wall, {best[2]} sensor messages; runs {detail[plant]["all"]})'
        )
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=1)
    if a.md:
        os.makedirs(os.path.dirname(a.md), exist_ok=True)
        with open(a.md, 'w') as f:
            f.write(f"""# Simulator speed (`scripts/bench_sim.py`)

Headless, no ROS: plant plus all four sensor models (`{a.noise}` profile) stepped at 100 Hz
(dt = 0.01 s, RK4) exactly as the sim node steps them, a constant thruster command,
{a.duration:g} sim s per plant, best of {a.repeats}. Target: >= 2000x real time.

| plant | real-time factor | runs |
|---|---|---|
| `6dof` | {res['rt_factor_6dof']:.0f}x | {detail['6dof']['all']} |
| `paper4dof` | {res['rt_factor_paper4dof']:.0f}x | {detail['paper4dof']['all']} |

Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python
{platform.python_version()}, numba JIT {'on' if HAVE_NUMBA else 'OFF (pure Python fallback)'}.
The kernels (RK4 step, Coriolis, damping, restoring, thruster model, Gauss-Markov current) are
scalar code compiled by numba when it is installed; without numba the same code runs as plain
Python, much slower. The ROS graph, not the plant, limits a closed-loop run.
""")
    return 0


if __name__ == '__main__':
    sys.exit(main())
