"""One net-inspection case on the twin with the net (twin.NetTwin: sim beams -> estimator ->
supervisor) -> its data (the mission FlightLog arrays plus the net fields of dp/state and the
estimator's log) and metrics."""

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


def net_model(deformation=True):
    """The simulator's net (the packaged site and config/net.yaml)."""
    from rov_sim.net import load_net

    net = load_net()
    return net if deformation else net.with_config(deformation=False)


def run_headless(case, plant: str, seed: int = 1):
    """-> data of the case on the twin with the net."""
    from rov_bringup.net.twin import NetTwin

    with tempfile.TemporaryDirectory() as tmp:
        site = site_file_with_margin(case.site_margin_m, tmp) if case.site_margin_m else ''
        sc = case.scenario(site)
        per_node = suite.run_overrides(sc, seed=seed, speed=0.0, plant=plant)
        values = headless.resolve(per_node, label=sc.name)
        net = net_model()
        twin = NetTwin(
            sc,
            values,
            case.duration_s,
            net,
            current_ne=case.current_ne,
            beam_faults=case.beam_faults,
            noisy=values['sim']['noise'] != 'none',
            seed=seed,
        )
        twin.op.flight = NetFlightLog()
        twin.run()
    d = twin.op.flight.arrays()
    d['outcomes'] = [list(o) for o in twin.op.outcomes]
    d['controller_log'] = [list(x) for x in twin.op.controller_log]
    d.update(twin.net_arrays())
    d['net_model'] = net
    d['estimator'] = dict(locks=twin.estimator.locks, losses=twin.estimator.losses)
    return d


def run_case(case, plant: str, engine: str = 'headless', seed: int = 1):
    """-> (row, data): the row {'case', 'plant', 'engine', 'pass', <metrics>, 'limits'}."""
    if engine != 'headless':
        raise ValueError(
            f'engine {engine}: the net chain runs on the headless twin (net.twin.NetTwin); the '
            'graph needs the forward DVL and the net estimator as nodes'
        )
    wall = time.monotonic()
    data = run_headless(case, plant, seed)
    m = case.measure(data, case)
    row = dict(case=case.name, plant=plant, engine=engine, **{'pass': case.judge(m)})
    row.update(m)
    row['estimator'] = data['estimator']
    row['limits'] = {k: list(v) for k, v in case.limits.items()}
    row['wall_s'] = round(time.monotonic() - wall, 1)
    return row, data
