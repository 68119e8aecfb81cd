"""Gain tuning on top of campaigns (scripts/tune.py, scripts/reproduce.py --fair): Optuna, TPE
sampler, median pruning after each run of a trial's training set, the study in a journal file
(resumes; parallel processes on a shared file share it). Each trial is a campaign of TRAINING
runs through the campaign backend (local workers or Dask), scored by campaigns.objective; the
best gains are then scored on a HELD-OUT set, next to the default gains.

    tune(law, trials, out, backend, train=TRAIN, test=TEST, ...) -> summary dict
"""

import json
import os
import threading
import time
import warnings

import yaml

from . import engine, objective
from . import spec as cs
from . import store as st

#: (scenario, vehicle variation, seed, duration sim-s): the default training and held-out sets.
#: Training: short field-1 runs on the nominal vehicle and two variations; held-out: other
#: seeds, full-length field-1 runs, the nominal vehicle and another variation.
TRAIN = (
    ('field-1', 'nominal', 11, 60.0),
    ('field-1', 'mass+40', 12, 60.0),
    ('field-1', 'current-0.25-SE', 13, 60.0),
)
TEST = (
    ('field-1', 'nominal', 101, 300.0),
    ('field-1', 'damping-40', 102, 300.0),
)


def law_setup(law: str, nominal_model: bool = False) -> dict:
    """dp_controller parameters that set a law up for field-1 (as scripts/reproduce.py's
    field-1 table; the same for default and tuned gains): disturbance-adaptive's Sec. 4.3.1
    nominal model prior. ``nominal_model``: every law starts from the nominal (Appendix A)
    model, Psi_hat(0) = Psi_0 (the fixed-model laws use it as their feedforward), as
    reproduce.py's paper-4.1-nominal runs."""
    if law == 'disturbance-adaptive' or nominal_model:
        from rov_bringup.mission import NOMINAL_PSI

        return {'psi_hat_initial': list(NOMINAL_PSI)}
    return {}


def params_text(law, gains=None, vehicle_file=None, nominal_model=False) -> str:
    p = dict(law_setup(law, nominal_model), **(gains or {}))
    doc = {'/**/dp_controller': {'ros__parameters': dict(p, controller=law)}}
    if vehicle_file:  # the user's vehicle: the model the controller and the allocator use
        vf = os.path.abspath(vehicle_file)
        doc['/**/dp_controller']['ros__parameters']['vehicle_file'] = vf
        doc['/**/thrust_allocator'] = {'ros__parameters': {'vehicle_file': vf}}
    return yaml.safe_dump(doc, sort_keys=True)


def make_runs(
    law,
    runs_def,
    gains,
    tag,
    plant=None,
    vehicle_file=None,
    vcache=None,
    nominal_model=False,
    engine=cs.ENGINE,
) -> list:
    vcache = {} if vcache is None else vcache
    text = params_text(law, gains, vehicle_file, nominal_model)
    out = []
    for sc, veh, seed, dur in runs_def:
        if veh not in vcache:
            vcache[veh] = cs.vehicle_files(veh, plant, os.getcwd())
        vf = vcache[veh]
        if vehicle_file and veh == 'nominal':
            doc = {'/**/sim': {'ros__parameters': {'vehicle_file': os.path.abspath(vehicle_file)}}}
            vf = [('veh_params.yaml', yaml.safe_dump(doc))]
        out.append(
            cs.make_run(
                sc,
                law,
                tag,
                [('params_gains.yaml', text)],
                veh,
                vf,
                seed,
                dur,
                plant,
                tags={'law': law, 'gains': tag},
                engine=engine,
            )
        )
    return out


def evaluate(runs, backend, store, timeout_s=None, weights=None):
    """Run a set (in parallel, resumable) -> (cost, records)."""
    summary = engine.run(runs, backend, store, timeout_s=timeout_s, progress=False)
    recs = [store.get(r['rid']) for r in runs]
    return objective.set_cost(recs, weights), recs, summary


def tune(
    law,
    trials,
    out,
    backend,
    train=TRAIN,
    test=TEST,
    weights=None,
    seed=0,
    timeout_s=None,
    plant=None,
    vehicle_file=None,
    startup_trials=8,
    prune_startup=5,
    progress=True,
    test_store=None,
    log=print,
    suffix='',
    nominal_model=False,
    engine=cs.ENGINE,
) -> dict:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings('ignore', category=optuna.exceptions.ExperimentalWarning)
    os.makedirs(out, exist_ok=True)
    store = st.Store(os.path.join(out, 'train'))
    vcache = {}
    t0 = time.monotonic()
    storage = JournalStorage(JournalFileBackend(os.path.join(out, 'study.journal')))
    study = optuna.create_study(
        study_name=f'tune-{law}',
        storage=storage,
        load_if_exists=True,
        direction='minimize',
        sampler=optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=prune_startup, n_warmup_steps=0),
    )
    space = objective.SPACES[law]
    _check_space(study, space, out)
    default_point = objective.defaults(law)
    if not study.trials:  # the default gains first: the tuned ones can only be better in training
        study.enqueue_trial(default_point)
    states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    n_have = len([t for t in study.trials if t.state in states])
    remaining = max(0, trials - n_have)
    bar = None
    if progress and remaining:
        from tqdm import tqdm

        bar = tqdm(total=trials, initial=n_have, unit='trial', desc=f'tune {law}')
    lock = threading.Lock()

    def obj(trial):
        point = {d.name: trial.suggest_float(d.name, d.lo, d.hi, log=True) for d in space}
        gains = objective.to_params(law, point)
        runs = make_runs(
            law, train, gains, 'gains', plant, vehicle_file, vcache, nominal_model, engine
        )
        costs = []
        for k, r in enumerate(runs):
            rec = engine.run_one(r, backend, store, timeout_s)
            costs.append(objective.run_cost(rec, weights))
            trial.set_user_attr(f'run{k}', r['rid'])
            trial.report(sum(costs) / len(costs), k)
            if k < len(runs) - 1 and trial.should_prune():
                raise optuna.TrialPruned()
        return sum(costs) / len(costs)

    def cb(study_, trial_):
        if bar is not None:
            with lock:
                bar.update(1)
                try:
                    bar.set_postfix(best=f'{study_.best_value:.4f}')
                except ValueError:
                    pass

    if remaining:
        study.optimize(
            obj,
            n_trials=remaining,
            n_jobs=max(1, backend.workers),
            callbacks=[cb, optuna.study.MaxTrialsCallback(trials, states=states)],
            catch=(Exception,),
        )
    if bar is not None:
        bar.close()
    # the budget: the first `trials` finished trials (a study run longer before, e.g. by
    # scripts/tune.py --trials 40, gives the result of a `trials`-trial study: TPE's n-th
    # suggestion does not depend on the total)
    budget = sorted((t for t in study.trials if t.state in states), key=lambda t: t.number)
    budget = budget[:trials]
    complete = [t for t in budget if t.state == optuna.trial.TrialState.COMPLETE]
    pruned = [t for t in budget if t.state == optuna.trial.TrialState.PRUNED]
    if not complete:
        raise RuntimeError(f'tune {law}: no complete trial')
    best = min(complete, key=lambda t: t.value)
    best_gains = objective.to_params(law, best.params)
    default_train = next(
        (t.value for t in complete if t.number == 0 and t.params == default_point), None
    )
    # held-out: the default gains (the law's set-up only) and the tuned ones
    ts = test_store or st.Store(os.path.join(out, 'test'))
    d_runs = make_runs(
        law, test, None, 'default', plant, vehicle_file, vcache, nominal_model, engine
    )
    b_runs = make_runs(
        law, test, best_gains, 'tuned', plant, vehicle_file, vcache, nominal_model, engine
    )
    log(f'[tune {law}] held-out: {len(d_runs) + len(b_runs)} runs')
    evaluate(b_runs + d_runs, backend, ts, timeout_s, weights)
    test_score, b_recs, _ = evaluate(b_runs, backend, ts, timeout_s, weights)
    default_test, d_recs, _ = evaluate(d_runs, backend, ts, timeout_s, weights)

    def _m(recs):
        keys = ('ne_mean_m', 'ne_max_m', 'down_rms_m', 'heading_rms_deg')
        return [
            dict(
                rid=r['rid'],
                status=r['status'],
                cost=objective.run_cost(r, weights),
                **{k: (r.get('report') or {}).get(k) for k in keys},
                thrust_usage=(r.get('trace') or {}).get('thrust_usage'),
            )
            for r in recs
        ]

    params_path = os.path.join(out, f'{law}_tuned{suffix}.yaml')
    with open(params_path, 'w') as f:
        f.write(f'# scripts/tune.py --law {law}: best of {len(budget)} trials\n')
        f.write(params_text(law, best_gains, vehicle_file))
    res = dict(
        law=law,
        best_params=best_gains,
        best_point=best.params,
        best_trial=best.number,
        train_score=best.value,
        default_train_score=default_train,
        test_score=test_score,
        default_test_score=default_test,
        improved=test_score < default_test,
        trials=len(budget),
        study_trials=len(study.trials),
        complete=len(complete),
        pruned=len(pruned),
        budget=dict(
            trials=trials,
            train=[list(x) for x in train],
            test=[list(x) for x in test],
            weights=dict(objective.WEIGHTS, **(weights or {})),
            sampler='TPE',
            startup_trials=startup_trials,
            pruner=f'median (n_startup_trials={prune_startup}, after each training run)',
            nominal_model=bool(nominal_model),
        ),
        test_runs=dict(tuned=_m(b_recs), default=_m(d_recs)),
        params_file=params_path,
        wall_s=time.monotonic() - t0,
        study_wall_s=_span_s(budget),
        workers=backend.workers,
    )
    shown = optuna.create_study(direction='minimize')  # the budget's trials only
    shown.add_trials(budget)
    res['plots'] = plots(shown, out, law, suffix)
    with open(os.path.join(out, f'tune{suffix}.json'), 'w') as f:
        json.dump(res, f, indent=2)
    return res


def _check_space(study, space, out):
    """A study resumes only with the search space it was made with: its journal records the
    space (a study user attribute); a journal of another space (or of an older layout, whose
    trials name other dimensions) is refused, with what to do."""
    sig = [[d.name, d.param, d.lo, d.hi, list(d.idx), d.kind] for d in space]
    have = study.user_attrs.get('space')
    names = {d.name for d in space}
    stale = have is not None and have != sig
    stale = stale or any(set(t.params) - names for t in study.trials)
    if stale:
        raise RuntimeError(
            f'the study in {out} was made with another search space for {study.study_name}: '
            'delete that directory (or tune into another one) to start a new study'
        )
    if have is None:
        study.set_user_attr('space', sig)


def plots(study, out, law, suffix=''):
    """Optuna's optimisation history and parameter importances -> the paths written."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    paths = []
    for name, fn in (
        ('history', ovm.plot_optimization_history),
        ('importance', ovm.plot_param_importances),
    ):
        try:
            ax = fn(study)
            ax.set_title(f'{law}: {ax.get_title()}')
            ax.figure.set_size_inches(8, 5)
            ax.figure.tight_layout()
            path = os.path.join(out, f'{name}{suffix}.png')
            ax.figure.savefig(path, dpi=80)
            plt.close(ax.figure)
            paths.append(path)
        except Exception as e:  # noqa: BLE001 - e.g. too few trials for importances
            print(f'[tune {law}] {name} plot: {e}')
    return paths


def _span_s(trials):
    """Wall time from the first trial's start to the last one's end (from the study journal:
    the tuning's time even when this invocation only re-read a finished study), or None."""
    starts = [t.datetime_start for t in trials if t.datetime_start]
    ends = [t.datetime_complete for t in trials if t.datetime_complete]
    return (max(ends) - min(starts)).total_seconds() if starts and ends else None


def report_md(res) -> str:
    def f(x):
        return '-' if x is None else f'{x:.4f}'

    lines = [
        f'# Tuning {res["law"]} (scripts/tune.py)',
        '',
        f'{res["trials"]} trials ({res["complete"]} complete, {res["pruned"]} pruned), TPE, '
        f'median pruning after each training run; {res["wall_s"]:.0f} s wall on '
        f'{res["workers"]} workers.',
        '',
        '| set | default gains | tuned gains |',
        '|---|---|---|',
        f'| training (score) | {f(res["default_train_score"])} | {f(res["train_score"])} |',
        f'| held-out (score) | {f(res["default_test_score"])} | {f(res["test_score"])} |',
        '',
        f'Tuned better on the held-out set: **{"yes" if res["improved"] else "NO"}**.',
        '',
        '| held-out run | gains | cost | ne_mean_m | down_rms_m | heading_rms_deg | thrust |',
        '|---|---|---|---|---|---|---|',
    ]
    for g in ('default', 'tuned'):
        for r in res['test_runs'][g]:
            lines.append(
                f'| {r["rid"]} | {g} | {f(r["cost"])} | {f(r["ne_mean_m"])} | '
                f'{f(r["down_rms_m"])} | {f(r["heading_rms_deg"])} | {f(r["thrust_usage"])} |'
            )
    lines += ['', 'Best gains:', '', '```yaml', yaml.safe_dump(res['best_params']).strip(), '```']
    return '\n'.join(lines) + '\n'
