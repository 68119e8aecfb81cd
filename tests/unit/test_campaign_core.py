"""The pure parts of campaigns (rov_bringup.campaigns): the expansion of a campaign into runs, the
resumable result store, the engine's bookkeeping (retry of a killed run, failure of one run
never losing the others, resume) on a fake backend, the tuning objective and the laws' search
spaces (inside the bounds the controller declares)."""

import concurrent.futures
import json
import math
import os

import pytest

from rov_bringup.campaigns import engine, fair, objective, tuning
from rov_bringup.campaigns import spec as cs
from rov_bringup.campaigns import store as st

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _doc(**kw):
    d = dict(
        name='t',
        scenarios=['station-keeping', 'field-1'],
        controllers=['pd-bias', 'adaptive-backstepping'],
        params={'default': None, 'stiff': {'dp_controller': {'Kp': [60.0, 60.0, 40.0, 10.0]}}},
        seeds={'first': 3, 'count': 2},
        duration=2,
    )
    d.update(kw)
    return d


def test_expansion_is_the_product_with_stable_unique_ids():
    runs = cs.expand(_doc())
    assert len(runs) == 2 * 2 * 2 * 2
    assert len({r['rid'] for r in runs}) == len(runs)
    assert [r['rid'] for r in runs] == [r['rid'] for r in cs.expand(_doc())]
    r = next(r for r in runs if r['axes']['params'] == 'stiff')
    assert r['axes']['seed'] in (3, 4)
    i = r['args'].index('--params')
    assert r['args'][i + 1] == '@RUNDIR@/params_stiff.yaml'
    assert '--speed' in r['args'] and r['args'][r['args'].index('--duration') + 1] == '2'
    text = r['files']['params_stiff.yaml']
    assert '/**/dp_controller' in text and 'Kp' in text


def test_runs_go_headless_unless_the_campaign_or_the_run_needs_the_graph():
    runs = cs.expand(_doc())
    assert {r['engine'] for r in runs} == {'headless'} and cs.ENGINE == 'headless'
    graph = cs.expand(_doc(engine='graph'))
    assert {r['engine'] for r in graph} == {'graph'}
    # the engine is not part of a run's identity: the twin gives the graph's report
    assert [r['rid'] for r in graph] == [r['rid'] for r in runs]
    kill = cs.expand(_doc(extra_args=['--multiprocess', '--kill', 'ekf@1']))
    assert {r['engine'] for r in kill} == {'graph'}
    assert all('--multiprocess' in r['engine_note'] for r in kill)
    assert all('engine_note' not in r for r in runs + graph)
    with pytest.raises(ValueError, match='graph or headless'):
        cs.expand(_doc(engine='ros'))
    # what the worker is given, and what the store keeps
    assert engine.spec_of(runs[0])['engine'] == 'headless'
    assert engine.spec_of(kill[0])['engine'] == 'graph'


def test_tuning_runs_follow_the_engine():
    train = [('station-keeping', 'nominal', 1, 2.0)]
    assert tuning.make_runs('pd-bias', train, None, 'x')[0]['engine'] == 'headless'
    assert tuning.make_runs('pd-bias', train, None, 'x', engine='graph')[0]['engine'] == 'graph'


def test_changed_parameters_are_a_new_run():
    a = cs.expand(_doc())
    b = cs.expand(_doc(params={'stiff': {'dp_controller': {'Kp': [61.0, 60.0, 40.0, 10.0]}}}))
    a_stiff = {r['rid'] for r in a if r['axes']['params'] == 'stiff'}
    assert not a_stiff & {r['rid'] for r in b}


def test_parameter_and_vehicle_files(tmp_path):
    pf = tmp_path / 'g.yaml'
    pf.write_text('/**/dp_controller:\n  ros__parameters:\n    K1: [1.0, 1.0, 1.0, 10.0]\n')
    vf = tmp_path / 'veh.yaml'
    vf.write_text('name: mine\n')
    camp = tmp_path / 'c.yaml'
    camp.write_text('scenarios: [station-keeping]\nparams: [g.yaml]\nvehicles: [veh.yaml]\n')
    (r,) = cs.expand(cs.load(str(camp)))
    assert r['axes']['params'] == 'g' and r['files']['params_g_0.yaml'] == pf.read_text()
    assert r['files']['veh_vehicle.yaml'] == 'name: mine\n'
    ps = [r['args'][i + 1] for i, a in enumerate(r['args']) if a == '--params']
    # the vehicle first, then the campaign's parameters (applied last)
    assert ps == ['@RUNDIR@/veh_params.yaml', '@RUNDIR@/params_g_0.yaml']
    with pytest.raises(ValueError):
        cs.expand(dict(scenarios=['station-keeping'], vehicles=['no-such-thing.yaml']))


def _result(run, status='ok', ne=0.1):
    rep = dict(ne_mean_m=ne, down_rms_m=0.05, heading_rms_deg=1.0, l2=[1.0, 2.0])
    return dict(rid=run['rid'], status=status, rc=0 if status == 'ok' else 1, wall_s=1.0,
                report=rep, trace=dict(thrust_usage=0.1))  # fmt: skip


class FakeBackend:
    """Completed futures from a function of the spec (no processes)."""

    name = 'fake'
    remote = False

    def __init__(self, fn, workers=2):
        self.fn, self.workers, self.calls = fn, workers, []

    def submit(self, spec, workdir):
        self.calls.append(spec['rid'])
        f = concurrent.futures.Future()
        try:
            f.set_result(self.fn(spec, self.calls.count(spec['rid'])))
        except Exception as e:  # noqa: BLE001
            f.set_exception(e)
        return f

    def close(self):
        pass


def test_engine_records_failures_retries_killed_and_resumes(tmp_path):
    runs = cs.expand(_doc())
    bad, killed, lost = runs[1]['rid'], runs[2]['rid'], runs[3]['rid']

    def fn(spec, attempt):
        rid = spec['rid']
        run = next(r for r in runs if r['rid'] == rid)
        if rid == bad:
            return _result(run, 'timeout')
        if rid == killed and attempt == 1:
            return _result(run, 'killed')
        if rid == lost:
            raise RuntimeError('worker died')
        return _result(run)

    store = st.Store(str(tmp_path / 's'))
    be = FakeBackend(fn)
    s = engine.run(runs, be, store, retries=1, progress=False)
    assert s['runs'] == len(runs) and s['executed'] == len(runs)
    assert sorted(s['failed_rids']) == sorted([bad, lost])
    assert store.get(killed)['status'] == 'ok' and store.get(killed)['attempts'] == 2
    assert store.get(lost)['status'] == 'worker-lost' and be.calls.count(lost) == 2
    assert be.calls.count(bad) == 1  # a timeout is not re-run
    # resume: nothing runs again
    be2 = FakeBackend(fn)
    s2 = engine.run(runs, be2, store, progress=False)
    assert be2.calls == [] and s2['skipped'] == len(runs) and s2['runs'] == len(runs)
    rows = store.table([r['rid'] for r in runs])
    assert len(rows) == len(runs)
    row = next(x for x in rows if x['rid'] == runs[0]['rid'])
    assert row['ne_mean_m'] == 0.1 and row['l2_1'] == 2.0 and row['thrust_usage'] == 0.1
    assert row['arg_controller'] == 'pd-bias' and '--scenario' in row['args']
    paths = store.write_table(rows, str(tmp_path / 'results'))
    with open(paths[0]) as f:
        assert len(f.read().strip().splitlines()) == len(runs) + 1
    rec = json.loads(open(store.rec_path(runs[0]['rid'])).read())
    assert rec['axes']['scenario'] == 'station-keeping' and rec['engine'] == 'headless'


def test_run_cost():
    rec = dict(status='ok', report=dict(ne_mean_m=0.1, down_rms_m=0.2, heading_rms_deg=3.0),
               trace=dict(thrust_usage=0.5))  # fmt: skip
    w = objective.WEIGHTS
    want = w['ne'] * 0.1 + w['depth'] * 0.2 + w['heading'] * 3.0 + w['thrust'] * 0.5
    assert math.isclose(objective.run_cost(rec), want)
    assert math.isclose(objective.run_cost(rec, dict(thrust=0.0, heading=0.0)), 0.1 + 0.5 * 0.2)
    assert objective.run_cost(dict(rec, status='timeout')) == objective.FAIL_COST
    assert objective.run_cost(None) == objective.FAIL_COST
    nan = dict(rec, report=dict(rec['report'], ne_mean_m=float('nan')))
    assert objective.run_cost(nan) == objective.FAIL_COST
    big = dict(rec, report=dict(rec['report'], ne_mean_m=1e6))
    assert objective.run_cost(big) == objective.FAIL_COST
    assert math.isclose(objective.set_cost([rec, None]), (want + objective.FAIL_COST) / 2)


@pytest.mark.parametrize('law', sorted(objective.SPACES))
def test_search_spaces_inside_the_declared_bounds(law):
    from rov_dp_controller.controller_params import controller_specs
    from rov_dp_controller.laws import law_names

    assert set(objective.SPACES) == set(law_names())
    specs = {p.name: p for p in controller_specs()}
    pt = objective.defaults(law)
    for d in objective.SPACES[law]:
        assert 0.0 < d.lo < d.hi
        assert d.lo <= pt[d.name] <= d.hi
    for corner in ('lo', 'hi'):
        params = objective.to_params(
            law, {d.name: getattr(d, corner) for d in objective.SPACES[law]}
        )
        for name, vec in params.items():
            p = specs[name]
            assert len(vec) == len(p.default)
            assert p.check(vec) is None, (law, name, vec)
    # the defaults give back the base gains where they lie inside the ranges
    base = objective.to_params(law, pt)
    assert base['K1' if 'K1' in base else 'Kp'] == (
        objective.BASE['K1'] if 'K1' in base else objective.BASE['Kp']
    )


def test_fair_table_says_when_the_proposed_law_no_longer_wins(tmp_path):

    def row(law, ne, score):
        return dict(law=law, default_ne_mean_m=1.0, tuned_ne_mean_m=ne, tuned_heading_rms_deg=1.0,
                    tuned_down_rms_m=0.1, default_test_score=1.0, test_score=score, complete=3,
                    pruned=1, holds_field1=ne <= fair.HOLD_NE_M, params_file='tuned/x.yaml',
                    ratio_ne=0.05 / ne, ratio_score=0.1 / score)  # fmt: skip

    rows = [row('adaptive-backstepping', 0.05, 0.1), row('pd-bias', 0.04, 0.09)]
    s = dict(trials=4, budget=None, rows=rows, proposed='adaptive-backstepping',
             proposed_wins_ne=False, proposed_wins_score=False, all_hold=True)  # fmt: skip
    md = fair.markdown(s)
    assert '**no longer wins**' in md and 'pd-bias (0.0400 m against 0.0500 m) holds closer' in md
    assert '| pd-bias | 1.000 | 0.040 |' in md
    fair.figure(rows, str(tmp_path / 'f.png'), 4)
    assert (tmp_path / 'f.png').stat().st_size > 0


def test_nominal_model_set_up_reaches_the_params_file():
    import yaml

    def ctl(law, **kw):
        return yaml.safe_load(tuning.params_text(law, **kw))['/**/dp_controller']['ros__parameters']

    assert 'psi_hat_initial' not in ctl('sliding-mode')
    assert 'psi_hat_initial' in ctl('disturbance-adaptive')  # its field-1 set-up, always
    p = ctl('sliding-mode', nominal_model=True)
    assert p['controller'] == 'sliding-mode' and len(p['psi_hat_initial']) == 15
    assert p['psi_hat_initial'][0] > 0.0  # the Appendix A mass, not zeros


def test_a_study_resumes_only_with_its_own_search_space(tmp_path):
    """tuning refuses a journal made with another search space (e.g. the sliding-mode boundary
    layer before it was split into m/s and rad/s) instead of mixing its trials in."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    space = objective.SPACES['sliding-mode']

    def study():
        storage = JournalStorage(JournalFileBackend(str(tmp_path / 'study.journal')))
        return optuna.create_study(study_name='t', storage=storage, load_if_exists=True)

    s = study()
    tuning._check_space(s, space, str(tmp_path))  # a new study records its space
    s.enqueue_trial(objective.defaults('sliding-mode'))
    s.optimize(lambda t: sum(t.suggest_float(d.name, d.lo, d.hi, log=True) for d in space), 1)
    tuning._check_space(study(), space, str(tmp_path))  # and resumes with it
    other = space[:-1] + (objective.Dim('smc_boundary', 'smc_boundary', 0.005, 1.0, (0, 1)),)
    with pytest.raises(RuntimeError, match='another search space'):
        tuning._check_space(study(), other, str(tmp_path))
    # a journal of the old layout (no recorded space, trials naming other dimensions)
    old = JournalStorage(JournalFileBackend(str(tmp_path / 'old.journal')))
    o = optuna.create_study(study_name='o', storage=old)
    o.optimize(lambda t: t.suggest_float('smc_boundary', 0.005, 1.0), 1)
    with pytest.raises(RuntimeError, match='another search space'):
        tuning._check_space(o, space, str(tmp_path))
