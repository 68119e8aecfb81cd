"""Measurements shared by the benchmarks (scripts/bench_graph.py): the nodes' callback times and the
sensor-to-command latency of a run from the files its nodes write (ROV_CALLBACK_TIMES_DIR,
ROV_STAMP_LOG_DIR), and the per-step cost of the pure cores (the law against the paper's law in
plain numpy, the EKF, the allocation pipeline)."""

import json
import os
import time

import numpy as np
import yaml

FRAME_S = 0.02


def callback_times(directory, frames) -> dict:
    """The nodes' callback times of a run (rov_msgs_py.instrumentation.CallbackTimes files) ->
    {node: {``us_per_frame``: all its callbacks' wall time / frames, ``cpu_us_per_frame``: their
    CPU time / frames (when recorded), ``callbacks``: {name: {``calls``, ``median_us``,
    ``median_cpu_us``}}}}."""
    out = {}
    for name in sorted(os.listdir(directory)):
        if name.endswith('.cpu.json'):
            continue
        with open(os.path.join(directory, name)) as f:
            calls = {k: np.array(v) for k, v in json.load(f).items() if v}
        cpu_path = os.path.join(directory, name[: -len('.json')] + '.cpu.json')
        cpu = {}
        if os.path.exists(cpu_path):
            with open(cpu_path) as f:
                cpu = {k: np.array(v) for k, v in json.load(f).items() if v}
        node = out[name[: -len('.json')]] = {
            'us_per_frame': sum(float(v.sum()) for v in calls.values()) * 1e-3 / frames,
            'callbacks': {
                k: {'calls': int(v.size), 'median_us': float(np.median(v)) * 1e-3}
                for k, v in calls.items()
            },
        }
        if cpu:
            node['cpu_us_per_frame'] = sum(float(v.sum()) for v in cpu.values()) * 1e-3 / frames
            for k, v in cpu.items():
                if k in node['callbacks']:
                    node['callbacks'][k]['median_cpu_us'] = float(np.median(v)) * 1e-3
    return out


def latency_from_logs(stamp_dir, skip_s=2.0):
    def load(name):
        path = os.path.join(stamp_dir, name)
        if not os.path.exists(path):
            return {}
        a = np.loadtxt(path, delimiter=',', skiprows=1, dtype=np.int64, ndmin=2)
        out = {}
        for stamp, mono in a:  # the first time a stamp was seen
            out.setdefault(int(stamp), int(mono))
        return out

    frames, cmds = load('sim_frame.csv'), load('allocator_command.csv')
    lat = [
        (cmds[s] - t) * 1e-6
        for s, t in frames.items()
        if s in cmds and s >= skip_s * 1e9 and cmds[s] >= t
    ]
    lat = np.array(lat)
    if lat.size == 0:
        return {'p50': None, 'p99': None, 'max': None, 'frames': 0}, lat
    return {
        'p50': float(np.percentile(lat, 50)),
        'p99': float(np.percentile(lat, 99)),
        'max': float(lat.max()),
        'frames': int(lat.size),
        'frames_published': len(frames),
    }, lat


# --------------------------------------------------------------------------------------------
# the pure cores
# --------------------------------------------------------------------------------------------
def _controller_params():
    from rov_msgs_py.node_utils import find_config

    with open(find_config('rov_dp_controller', 'controller.yaml')) as f:
        return next(iter(yaml.safe_load(f).values()))['ros__parameters']


def _median_us(fn, inputs, repeat=3):
    best = None
    for _ in range(repeat):
        ts = np.empty(len(inputs))
        for i, x in enumerate(inputs):
            t0 = time.perf_counter_ns()
            fn(*x)
            ts[i] = time.perf_counter_ns() - t0
        m = float(np.median(ts)) * 1e-3
        best = m if best is None else min(best, m)
    return best


def _law_inputs(n, seed=3):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        eta = np.array([1.0, 1.0, 5.0, 0.2]) + rng.normal(size=4) * [0.05, 0.05, 0.02, 0.01]
        nu = rng.normal(size=4) * [0.02, 0.02, 0.01, 0.005]
        ref = (np.array([1.0, 1.0, 5.0, 0.2]), np.zeros(4), np.zeros(4))
        out.append((eta, nu, ref, FRAME_S))
    return out


def oracle_law(K1, K2, Gamma, psi0):
    """The paper's law (Theorem 1, eqs. 11-17, 28, 15 and an Euler step of 16) in plain numpy:
    the yardstick of law_step_us."""
    state = {'psi_hat': np.array(psi0, dtype=float)}

    def step(eta, nu, ref, dt):
        eta_d, eta_d_dot, eta_d_ddot = ref
        psi, r = eta[3], nu[3]
        c, s = np.cos(psi), np.sin(psi)
        JT = np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
        Sr = np.array([[0, -r, 0, 0], [r, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0.0]])
        d = eta - eta_d
        d[3] = (d[3] + np.pi) % (2 * np.pi) - np.pi
        e1 = JT @ d
        nu_d = JT @ eta_d_dot
        nu_d_dot = JT @ eta_d_ddot - Sr @ nu_d
        e1_dot = nu - nu_d - Sr @ e1
        nu_v_dot = nu_d_dot - K1 @ e1_dot
        e2 = nu - (nu_d - K1 @ e1)
        Phi = np.zeros((15, 4))
        Phi[0:4] = np.diag(nu_v_dot)
        Phi[4:8] = np.diag(nu)
        Phi[8:12] = np.diag(np.abs(nu) * nu)
        Phi[12, 2] = 1.0
        Phi[13:15, 0:2] = -np.array([[c, -s], [s, c]])
        tau = -K2 @ e2 - e1 + Phi.T @ state['psi_hat']
        state['psi_hat'] = state['psi_hat'] - dt * (Gamma @ (Phi @ e2))
        return tau

    return step


def bench_law(n=2000):
    from rov_dp_controller.laws import GAIN_KEYS, make_law
    from rov_dp_controller.laws.base import diag4

    p = _controller_params()
    gains = {k: p[k] for k in GAIN_KEYS if k in p}
    law = make_law(p.get('controller', 'adaptive-backstepping'), gains)
    inputs = _law_inputs(n)
    law.set_achieved(np.array([10.0, 5.0, 0.0, 1.0]), np.array([10.0, 5.0, 0.0, 1.0]))
    for x in inputs[:50]:  # JIT and caches warm
        law.compute(*x)
    t_law = _median_us(law.compute, inputs)
    oracle = oracle_law(
        diag4(gains['K1']), diag4(gains['K2']), np.diag(gains['gamma']), gains['psi_hat_initial']
    )
    for x in inputs[:50]:
        oracle(*x)
    t_oracle = _median_us(oracle, inputs)
    return t_law, t_oracle, type(law).__name__, getattr(law, 'disturbance_model', '')


def bench_ekf(n=1500, seed=5):
    from rov_ekf.ekf import DpEkf

    rng = np.random.default_rng(seed)
    ekf = DpEkf()
    R3 = np.eye(3) * 0.15**2
    ekf.update_usbl(0.0, [1.0, 1.0, 5.0], R3)
    ekf.update_heading(0.0, 0.2, 1e-4)
    ekf.update_usbl(0.02, [1.0, 1.0, 5.0], R3)
    steps = []
    for k in range(n):
        t = 0.04 + k * FRAME_S
        kind = k % 3
        if kind == 0:
            z = rng.normal(size=3) * 0.01
            steps.append((t, lambda t, z=z: ekf.update_dvl(t, z, np.eye(3) * 1e-4)))
        elif kind == 1:
            d = 5.0 + rng.normal() * 0.02
            steps.append((t, lambda t, d=d: ekf.update_depth(t, d, 4e-4)))
        else:
            h = 0.2 + rng.normal() * 0.01
            steps.append((t, lambda t, h=h: ekf.update_heading(t, h, 1e-4)))

    def one(t, upd):
        ekf.predict_to(t)
        upd(t)

    half = n // 3
    for x in steps[:half]:
        one(*x)
    return _median_us(one, steps[half:], repeat=1)


def bench_alloc(n=2000, seed=9):
    from rov_dp_controller.allocation import AllocationPipeline, make_allocator
    from rov_msgs_py.node_utils import find_config
    from rov_msgs_py.vehicle import load_vehicle

    with open(find_config('rov_dp_controller', 'allocator.yaml')) as f:
        p = next(iter(yaml.safe_load(f).values()))['ros__parameters']
    veh = load_vehicle()
    alloc = make_allocator(
        'bounded-lsq',
        veh.B,
        veh.f_min,
        veh.f_max,
        priority=p['dof_priority'],
        weights=p['dof_weights'],
    )
    pipe = AllocationPipeline(alloc, p['slew_rate'], p['max_wrench'])
    rng = np.random.default_rng(seed)
    base = np.array([40.0, 40.0, -10.0, 0.0])
    inputs = [(k * FRAME_S, base + rng.normal(size=4) * [5, 5, 3, 1]) for k in range(n)]
    for x in inputs[:50]:
        pipe.step(*x)
    return _median_us(pipe.step, inputs[50:])
