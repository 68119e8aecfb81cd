"""One net-inspection case on the headless twin with the net (rov_bringup.headless with the
sim's dvl_forward: sim beams -> estimator -> supervisor) -> its data (the mission FlightLog
arrays plus the net fields of dp/state and the estimator's log) and metrics."""

import os
import tempfile
import time

import numpy as np

from rov_bringup import headless, suite
from rov_bringup.missions.flight import FlightLog

#: dp/state's net fields kept per ground truth (strings: net_state)
NET_KEYS = ('net_speed_ref', 'net_distance_m', 'net_lock', 'net_reference_distance_m')


class NetFlightLog(FlightLog):
    """FlightLog with the net fields of the newest dp/state per ground truth."""

    def __init__(self):
        super().__init__()
        self.net_rows = []
        self.net_states = []

    def on_truth(self, t, eta, nu, st):
        super().on_truth(t, eta, nu, st)
        row = []
        for k in NET_KEYS:
            v = st.get(k)
            row.append(float(v) if isinstance(v, (int, float)) else np.nan)
        self.net_rows.append(row)
        mode = str(st.get('mode', ''))
        self.net_states.append(str(st.get('net_state', '')) if mode.startswith('net_') else '')

    def arrays(self) -> dict:
        out = super().arrays()
        a = np.array(self.net_rows, dtype=float).reshape(-1, len(NET_KEYS))
        for i, k in enumerate(NET_KEYS):
            out[k] = a[:, i]
        out['net_state'] = np.array(self.net_states)
        return out


def site_file_with_margin(margin_m: float, directory: str) -> str:
    """A copy of the site file with the cage's margin (and a fade within it) replaced."""
    import yaml

    from rov_msgs_py.site import DEFAULT_SITE_FILE

    with open(DEFAULT_SITE_FILE, encoding='utf-8') as f:
        d = yaml.safe_load(f)
    d['cage']['margin_m'] = float(margin_m)
    d['cage']['fade_m'] = min(float(d['cage'].get('fade_m', 1.0)), float(margin_m))
    path = os.path.join(directory, 'site_keep_out.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(d, f)
    return path


class NetLogTwin(headless.Twin):
    """headless.Twin (the net chain of the suite: SimCore's net and forward DVL -> the EKF side's
    net-relative estimator -> net/locked, net/relative -> the supervisor's on_net) that also
    keeps, per frame, the sim's net truth and the current that deforms the net (for the
    metrics that need the net's shape: the normal's heading, the coverage)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.net_rows = []

    def frame(self, f) -> bool:
        sn = self.sim.net
        if f.net_truth is not None and sn is not None:
            cur = sn.current_ne(self.sim.plant, self.sim._six)
            tr = f.net_truth
            self.net_rows.append([f.t_ns / 1e9, tr.distance_m, tr.contacts, cur[0], cur[1]])
        return super().frame(f)


def _setup(case, plant, seed, tmp):
    """(scenario, per-node overrides) of the case: the net on (the sim's dvl_forward), the
    beam faults, the keep-out case's site file."""
    site = site_file_with_margin(case.site_margin_m, tmp) if case.site_margin_m else ''
    sc = case.scenario(site)
    faults = [f'dvlf_lost@{a:g}+{b - a:g}' for a, b in case.beam_faults]
    per_node = suite.run_overrides(sc, seed=seed, speed=0.0, plant=plant, faults=faults)
    per_node['sim']['dvl_forward'] = True
    return sc, per_node


def run_headless(case, plant: str, seed: int = 1):
    """-> (data, NetFlightLog) of the case on the twin with the net."""
    with tempfile.TemporaryDirectory() as tmp:
        sc, per_node = _setup(case, plant, seed, tmp)
        values = headless.resolve(per_node, label=sc.name)
        twin = NetLogTwin(sc, values, case.duration_s)
        twin.op.flight = NetFlightLog()
        twin.run()
    d = twin.op.flight.arrays()
    d['outcomes'] = [list(o) for o in twin.op.outcomes]
    d['controller_log'] = [list(x) for x in twin.op.controller_log]
    _align_net(d, np.array(twin.net_rows, dtype=float).reshape(-1, 5))
    d['net_model'] = twin.sim.net.net
    est = twin.net_est
    d['estimator'] = dict(locks=est.locks, losses=est.losses) if est is not None else {}
    return d, twin.op.flight


def run_graph(case, plant: str, seed: int = 1):
    """-> (data, NetFlightLog) of the case on the one-process graph (missions.runner.run_graph
    with the net on): the per-frame log only (the net truth's metrics need the twin)."""
    from rov_bringup.missions import runner as mr

    with tempfile.TemporaryDirectory() as tmp:
        sc, per_node = _setup(case, plant, seed, tmp)
        return mr.run_graph(
            case, plant, seed, scenario=sc, overrides=per_node, flight=NetFlightLog()
        )


def _align_net(d, rows):
    """The sim's per-frame net truth on the FlightLog's truth rows (the same frames)."""
    idx = np.searchsorted(rows[:, 0], d['t'] - 1e-6)
    idx = np.clip(idx, 0, len(rows) - 1)
    d['net_truth_distance'] = rows[idx, 1]
    d['net_contacts'] = rows[idx, 2]
    d['net_current_ne'] = rows[idx, 3:5]


def run_case(case, plant: str, engine: str = 'headless', seed: int = 1):
    """-> (row, data): the row {'case', 'plant', 'engine', 'pass', <metrics>, 'limits'}."""
    if engine != 'headless':
        raise ValueError(
            f'engine {engine}: the cases are measured on the twin (the net truth per frame, the '
            'current that deforms the net); the graph is validated against it frame by frame '
            '(run_graph, tests/graph/test_net_twin.py)'
        )
    wall = time.monotonic()
    data, _log = run_headless(case, plant, seed)
    m = case.measure(data, case)
    row = dict(case=case.name, plant=plant, engine=engine, **{'pass': case.judge(m)})
    row.update(m)
    row['estimator'] = data['estimator']
    row['limits'] = {k: list(v) for k, v in case.limits.items()}
    row['wall_s'] = round(time.monotonic() - wall, 1)
    return row, data
