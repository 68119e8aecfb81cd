"""One mission case on an engine -> its data (FlightLog arrays, the answers, the controller's
warnings) and metrics. Headless: headless.Twin on the run's resolved parameters (the default).
Graph: the one-process suite (suite.InProcessSuite, the launcher's own graph) on a DDS domain of
this process's (runs.claim_domain), optionally with the recorder (an MCAP of every topic)."""

import time

from rov_bringup import headless, suite
from rov_bringup.missions.flight import FlightLog

_DOMAIN = None  # the graph engine's domain lock (the rest of the process)


def _data(op) -> dict:
    d = op.flight.arrays()
    d['outcomes'] = [list(o) for o in op.outcomes]
    d['controller_log'] = [list(x) for x in op.controller_log]
    return d


def _overrides(case, plant, seed):
    return suite.run_overrides(case.scenario(), seed=seed, speed=0.0, plant=plant)


def run_headless(case, plant: str, seed: int = 1):
    """-> (data, FlightLog) of the case on the headless twin."""
    sc = case.scenario()
    values = headless.resolve(_overrides(case, plant, seed), label=sc.name)
    twin = headless.Twin(sc, values, case.duration_s)
    twin.op.flight = FlightLog()
    twin.run()
    return _data(twin.op), twin.op.flight


def run_graph(
    case,
    plant: str,
    seed: int = 1,
    record: str = None,
    timeout_s: float = 1800.0,
    scenario=None,
    overrides=None,
    flight=None,
):
    """-> (data, FlightLog) of the case on the one-process graph (record: an MCAP file;
    scenario / overrides / flight: instead of the case's scenario, its run_overrides and a
    FlightLog)."""
    global _DOMAIN
    from rov_bringup import launcher, runs

    if _DOMAIN is None:
        _DOMAIN = runs.claim_domain()
    sc = scenario or case.scenario()
    over = overrides or _overrides(case, plant, seed)
    s = suite.InProcessSuite(sc, over, duration_s=case.duration_s)
    try:
        op = s.operator
        op.core.flight = flight or FlightLog()
        rec = None
        if record:
            from rov_bringup import recorder_node

            run = dict(vehicle='sim', scenario=sc.name, metrics_from_s=sc.metrics_from_s)
            rec = recorder_node.attach(s, record, run=run)
        if not launcher._release(s, op, {'signal': None}, recorder=rec):
            raise RuntimeError('the graph did not come up within 60 s')
        t_end = time.monotonic() + timeout_s
        while not op.done:
            if time.monotonic() > t_end:
                raise RuntimeError(f'{sc.name}: not done after {timeout_s:g} s wall')
            s.executor.spin_once(timeout_sec=0.05)
        data = _data(op.core)
        if rec is not None:
            rec.finish()
            st = rec.stats()
            keep = ('written', 'channels', 'dropped', 'lost')
            data['recording'] = {k: st[k] for k in keep if k in st}
        return data, op.core.flight
    finally:
        s.close()


def run_case(case, plant: str, engine: str = 'headless', seed: int = 1, record: str = None):
    """-> (row, data): the row {'case', 'plant', 'engine', 'pass', <metrics>, 'limits'}."""
    wall = time.monotonic()
    if engine == 'graph':
        data, _log = run_graph(case, plant, seed, record)
    else:
        data, _log = run_headless(case, plant, seed)
    m = case.measure(data)
    row = dict(case=case.name, plant=plant, engine=engine, **{'pass': case.judge(m)})
    row.update(m)
    if 'recording' in data:
        row['recording'] = data['recording']
    row['limits'] = dict(case.limits)
    row['wall_s'] = round(time.monotonic() - wall, 1)
    return row, data
