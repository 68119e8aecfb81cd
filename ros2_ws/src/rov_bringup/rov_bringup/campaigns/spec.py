"""A campaign: scenarios x controllers x parameter files x vehicle variations x seeds, expanded
into launcher runs. Pure: PyYAML and the standard library (plus, for the vehicle variations,
variations.py).

A campaign file (YAML; every key optional but one of scenarios / controllers)::

    name: my-campaign
    scenarios: [station-keeping, field-1]
    controllers: [adaptive-backstepping, pd-bias]   # null = the scenario's / controller.yaml's
    params:                                          # name -> null | FILE | [FILE...] | inline
      default: null
      stiff: {dp_controller: {K1: [1.0, 1.0, 1.0, 10.0]}}
    vehicles: [nominal, mass+40, path/to/vehicle.yaml]   # robustness.py case names or files
    seeds: [1, 2, 3]                                 # or {first: 1, count: 10}
    duration: 60                                     # sim-s (default: the scenario's length)
    plant: paper4dof
    noise: null
    extra_args: []                                   # more launch.py arguments
    timeout_s: 600                                   # per-run wall timeout
    retries: 1                                       # re-runs of a run whose process was killed
    engine: headless                                 # or graph (scripts/campaign.py --engine)

``engine``: headless (the default: the twin, rov_bringup.headless, equal to the graph) or graph
(the ROS 2 nodes); a run whose arguments only the graph can show (``--multiprocess``,
``--kill``, ``--record``, ...) runs on the graph whatever it says (the run's ``engine_note``
says why). The engine is not part of a run's identity: both give the same report.

A run is identified by a readable name plus a hash of everything that decides its outcome (the
launch arguments and the text of its parameter files), so a changed parameter file is a new
run and an unchanged one is never run twice.
"""

import copy
import hashlib
import itertools
import json
import os
import re

import yaml

RUNDIR = '@RUNDIR@'
#: the engine of a campaign's runs without an ``engine`` key (scripts/campaign.py --engine)
ENGINE = 'headless'
NODE_KEYS = ('sim', 'ekf', 'dp_controller', 'thrust_allocator')

#: the built-in benchmark campaign (scripts/campaign.py without a file): 8 runs of 60 sim-s
BENCHMARK = dict(
    name='benchmark',
    scenarios=['station-keeping'],
    controllers=['adaptive-backstepping', 'pd-bias'],
    seeds=[1, 2, 3, 4],
    duration=60.0,
)


def load(path: str) -> dict:
    with open(path) as f:
        doc = yaml.safe_load(f) or {}
    if not isinstance(doc, dict):
        raise ValueError(f'{path}: a campaign is a mapping')
    base = os.path.dirname(os.path.abspath(path))
    doc = copy.deepcopy(doc)
    doc['_base'] = base
    return doc


def _seeds(v):
    if v is None:
        return [1]
    if isinstance(v, int):
        return [v]
    if isinstance(v, dict):
        return list(range(int(v.get('first', 1)), int(v.get('first', 1)) + int(v['count'])))
    return [int(s) for s in v]


def _list(v, default):
    if v is None:
        return list(default)
    return [v] if isinstance(v, (str, int, float)) else list(v)


def param_doc(inline: dict) -> dict:
    """{node: {param: value}} (node names short or '/**/node') -> a ROS 2 parameter file doc."""
    out = {}
    for node, params in inline.items():
        key = node if node.startswith('/') else f'/**/{node}'
        out[key] = {'ros__parameters': dict(params)}
    return out


def _params(v, base):
    """-> [(name, [(file name, text)])]"""
    if v is None:
        return [('default', [])]
    if isinstance(v, (list, tuple)):
        v = {(os.path.splitext(os.path.basename(p))[0] if p else 'default'): p for p in v}
    out = []
    for name, p in v.items():
        files = []
        if p is None:
            pass
        elif isinstance(p, dict):
            files.append((f'params_{name}.yaml', yaml.safe_dump(param_doc(p), sort_keys=True)))
        else:
            for i, fp in enumerate([p] if isinstance(p, str) else p):
                fp = fp if os.path.isabs(fp) else os.path.join(base, fp)
                with open(fp) as f:
                    files.append((f'params_{name}_{i}.yaml', f.read()))
        out.append((str(name), files))
    return out


def vehicle_files(name: str, plant: str, base: str):
    """The parameter files (file name, text) of one vehicle variation: none for 'nominal'; a
    robustness case (variations.py) (SIMULATOR's vehicle, current, tether); or a vehicle YAML file
    (the simulator's vehicle_file)."""
    if name in (None, 'nominal'):
        return []
    fp = name if os.path.isabs(name) else os.path.join(base, name)
    if os.path.exists(fp):
        with open(fp) as f:
            vtext = f.read()
        doc = {'/**/sim': {'ros__parameters': {'vehicle_file': f'{RUNDIR}/veh_vehicle.yaml'}}}
        return [('veh_params.yaml', yaml.safe_dump(doc)), ('veh_vehicle.yaml', vtext)]
    import tempfile

    from . import variations

    if name not in variations.CASES:
        raise ValueError(f'vehicle "{name}": neither a scripts/robustness.py case nor a file')
    with tempfile.TemporaryDirectory() as td:
        ppath = variations.case_params(plant or 'paper4dof', name, td)
        out = []
        for fn in sorted(os.listdir(td)):
            with open(os.path.join(td, fn)) as f:
                out.append((f'veh_{fn}', f.read().replace(td + os.sep, RUNDIR + '/veh_')))
        # the params file is applied; the vehicle file is only referenced by it
        pname = 'veh_' + os.path.basename(ppath)
        return sorted(out, key=lambda x: x[0] != pname)


def _slug(s) -> str:
    return re.sub(r'[^A-Za-z0-9+.-]+', '-', str(s)).strip('-') or 'x'


def run_hash(args, files) -> str:
    h = hashlib.sha256(json.dumps([list(args), sorted(files.items())]).encode())
    return h.hexdigest()[:10]


def make_run(
    scenario,
    controller=None,
    pname='default',
    pfiles=(),
    vehicle='nominal',
    vfiles=(),
    seed=1,
    duration=None,
    plant=None,
    noise=None,
    extra_args=(),
    tags=None,
    engine=ENGINE,
) -> dict:
    """One run: {rid, axes, args, files, engine[, engine_note]}. Parameter files are applied in
    order: the vehicle variation's first, then the campaign's params. ``engine``: the one asked
    for; a run only the graph can show gets 'graph' and ``engine_note``, the reason."""
    args = ['--scenario', scenario, '--seed', str(int(seed)), '--speed', '0', '--quiet']
    if controller:
        args += ['--controller', controller]
    if duration is not None:
        args += ['--duration', f'{float(duration):g}']
    if plant:
        args += ['--plant', plant]
    if noise:
        args += ['--noise', noise]
    files = {}
    applied = []
    for fn, text in list(vfiles) + list(pfiles):
        files[fn] = text
        if fn.startswith('params') or fn in ('veh_params.yaml',) or fn.startswith('veh_params'):
            applied.append(fn)
    for fn in applied:
        args += ['--params', f'{RUNDIR}/{fn}']
    args += list(extra_args)
    axes = dict(
        scenario=scenario,
        controller=controller or '',
        params=pname,
        vehicle=vehicle or 'nominal',
        seed=int(seed),
        duration=duration,
        plant=plant or '',
        noise=noise or '',
    )
    if tags:
        axes.update(tags)
    h = run_hash(args, files)
    rid = '_'.join(
        _slug(x) for x in (scenario, controller or 'default', pname, vehicle, f's{seed}', h)
    )
    run = dict(rid=rid, axes=axes, args=args, files=files, engine=engine)
    if engine == 'headless':
        from rov_bringup.engines import case_engine

        run['engine'], why = case_engine(engine, args)
        if why:
            run['engine_note'] = why
    return run


def expand(doc: dict) -> list:
    """Every run of a campaign (doc: a loaded campaign file or BENCHMARK), in order."""
    base = doc.get('_base', os.getcwd())
    scen = _list(doc.get('scenarios'), ['station-keeping'])
    ctls = _list(doc.get('controllers'), [None])
    params = _params(doc.get('params'), base)
    vehicles = _list(doc.get('vehicles'), ['nominal'])
    seeds = _seeds(doc.get('seeds'))
    plant = doc.get('plant')
    vf = {v: vehicle_files(v, plant, base) for v in vehicles}
    eng = doc.get('engine') or ENGINE
    if eng not in ('graph', 'headless'):
        raise ValueError(f'engine "{eng}": graph or headless')
    runs = []
    for sc, ctl, (pn, pf), veh, seed in itertools.product(scen, ctls, params, vehicles, seeds):
        runs.append(
            make_run(
                sc,
                ctl,
                pn,
                pf,
                veh,
                vf[veh],
                seed,
                doc.get('duration'),
                plant,
                doc.get('noise'),
                doc.get('extra_args') or (),
                engine=eng,
            )
        )
    rids = [r['rid'] for r in runs]
    if len(set(rids)) != len(rids):
        raise ValueError('the campaign names the same run twice')
    return runs
