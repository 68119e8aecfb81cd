#!/usr/bin/env python3
"""Headless speed of the simulator: each plant plus all sensor models stepped at 100 Hz (dt =
0.01 s) exactly as the sim node does per step (plant step, then the sensors that are due), with a
fixed non-zero thruster command, no ROS. Prints and writes the real-time factors (sim seconds per
wall second).

    scripts/bench_sim.py [--json FILE] [--seconds SIM_S] [--noise field|harsh|none] [--md FILE]
"""
import argparse
import json
import os
import platform
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for _p in ('rov_msgs_py', 'rov_sim'):
    sys.path.insert(0, os.path.join(ROOT, 'ros2_ws', 'src', _p))

import numpy as np  # noqa: E402

from rov_msgs_py.vehicle import load_vehicle  # noqa: E402
from rov_sim._jit import HAVE_NUMBA  # noqa: E402
from rov_sim.dynamics import Paper4DofPlant  # noqa: E402
from rov_sim.plant6dof import SixDofPlant  # noqa: E402
from rov_sim.sensors import SensorSuite  # noqa: E402

DT_NS = 10_000_000


def make(plant, vehicle):
    if plant == '6dof':
        p = SixDofPlant(vehicle, current_ned=[0.16, 0.19, 0.0], current_sigma=0.02, seed=1)
    else:
        p = Paper4DofPlant(vehicle, tau_c_ned=[50.0, 50.0, 0.0, 0.0])
    return p


def run(plant, vehicle, sim_s, noise):
    p = make(plant, vehicle)
    s = SensorSuite(noise, 1)
    u = np.array([0.3, 0.3, 0.3, 0.3, 0.45, 0.45])
    n = int(round(sim_s * 1e9 / DT_NS))
    # warm-up (JIT compilation / caches), not timed
    for k in range(200):
        p.step(0.01, u)
    t_ns = 0
    msgs = 0
    t0 = time.perf_counter()
    for k in range(n):
        p.step(0.01, u)
        t_ns += DT_NS
        if t_ns >= s.next_event_ns:
            msgs += len(s.sample(t_ns, p.eta, p.nu))
    wall = time.perf_counter() - t0
    assert np.all(np.isfinite(p.eta))
    return sim_s / wall, wall, msgs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--json', default=None, help='write {"rt_factor_6dof", "rt_factor_paper4dof"}')
    ap.add_argument('--seconds', type=float, default=1800.0, help='sim seconds per plant')
    ap.add_argument('--noise', default='field', choices=['none', 'field', 'harsh'])
    ap.add_argument('--repeats', type=int, default=3, help='best of N')
    ap.add_argument('--md', default=os.path.join(ROOT, 'docs', 'results', 'sim.md'),
                    help='write the results page here ("" = do not)')
    a = ap.parse_args(argv)
    vehicle = load_vehicle()
    res = {}
    detail = {}
    for plant in ('6dof', 'paper4dof'):
        runs = [run(plant, vehicle, a.seconds, a.noise) for _ in range(a.repeats)]
        best = max(runs, key=lambda r: r[0])
        res[f'rt_factor_{plant}'] = round(best[0], 1)
        detail[plant] = dict(all=[round(r[0], 1) for r in runs], wall_s=round(best[1], 3),
                             messages=best[2])
        print(f'{plant:10s}: {best[0]:8.0f}x real time ({a.seconds:g} sim s in {best[1]:.3f} s '
              f'wall, {best[2]} sensor messages; runs {detail[plant]["all"]})')
    if a.json:
        with open(a.json, 'w') as f:
            json.dump(res, f, indent=1)
    if a.md:
        os.makedirs(os.path.dirname(a.md), exist_ok=True)
        with open(a.md, 'w') as f:
            f.write(f"""# Simulator speed (`scripts/bench_sim.py`)

Headless, no ROS: plant plus all four sensor models (`{a.noise}` profile) stepped at 100 Hz
(dt = 0.01 s, RK4) exactly as the sim node steps them, a constant thruster command,
{a.seconds:g} sim s per plant, best of {a.repeats}. Target: >= 2000x real time.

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
