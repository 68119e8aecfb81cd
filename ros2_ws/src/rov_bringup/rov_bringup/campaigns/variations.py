"""The vehicle variations of the robustness matrix (scripts/robustness.py) and of campaigns
(``vehicles:``, spec.vehicle_files): the simulator's vehicle, current and tether per case, and
for one case the controller's law, as a parameter file of a run."""

import copy
import math
import os

import yaml

#: the previous default: the paper's 15-parameter law with the field-trial gains, no g_z prior,
#: no braking engage (rov_bringup.mission.PAPER_LAW and GAINS['field'])
PAPER_LAW = dict(disturbance_model='paper', gz_prior_from_vehicle=False, engage_brake_s=0.0)
PAPER_LAW.update(
    K1=[0.5, 0.5, 0.5, 10.0],
    K2=[30.0, 30.0, 30.0, 0.5],
    gamma=[50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0, 0.5, 50.0, 50.0, 50.0],
)
G = 9.81


def _scale_mass(v, k):
    v['rigid_body_mass'] = [k * x for x in v['rigid_body_mass']]
    v['added_mass'] = [k * x for x in v['added_mass']]
    sd = v['six_dof']
    w_old = sd['mass'] * G
    net = sd['buoyancy_n'] - w_old  # keep the net buoyancy
    sd['mass'] = k * sd['mass']
    sd['inertia_cg'] = [k * x for x in sd['inertia_cg']]
    sd['added_mass'] = [k * x for x in sd['added_mass']]
    sd['buoyancy_n'] = sd['mass'] * G + net


def _scale_damping(v, k):
    for key in ('linear_damping', 'quadratic_damping'):
        v[key] = [k * x for x in v[key]]
        v['six_dof'][key] = [k * x for x in v['six_dof'][key]]


def _weight_cg(v, dm=5.0, dx=0.03):
    v['rigid_body_mass'] = [x + dm for x in v['rigid_body_mass'][:3]] + v['rigid_body_mass'][3:]
    g = list(v['restoring'])
    g[2] -= dm * G
    v['restoring'] = g
    sd = v['six_dof']
    m0 = sd['mass']
    sd['mass'] = m0 + dm
    rg = list(sd['r_g'])
    rg[0] += dx
    sd['r_g'] = rg


def _cur(speed, to_deg):
    a = math.radians(to_deg)
    return [speed * math.cos(a), speed * math.sin(a), 0.0]


def _tether(f):
    # pulls back (South) and up toward the surface at 45 deg, with a slow variation
    return [-f / math.sqrt(2.0), 0.0, -f / math.sqrt(2.0)]


#: case -> (what, vehicle modifier or None, sim overrides, controller overrides)
CASES = {
    'nominal': ('nominal vehicle, default 50/50 N current', None, {}, {}),
    'mass+40': ('mass and added mass +40 %', lambda v: _scale_mass(v, 1.4), {}, {}),
    'mass-40': ('mass and added mass -40 %', lambda v: _scale_mass(v, 0.6), {}, {}),
    'damping-40': ('damping -40 %', lambda v: _scale_damping(v, 0.6), {}, {}),
    'damping+60': ('damping +60 %', lambda v: _scale_damping(v, 1.6), {}, {}),
    'weight+5kg-cg3cm': ('+5 kg net weight, CG 3 cm forward', _weight_cg, {}, {}),
    'current-0.1-N': ('current 0.1 m/s toward N', None, {'current': _cur(0.1, 0.0)}, {}),
    'current-0.25-SE': ('current 0.25 m/s toward SE', None, {'current': _cur(0.25, 135.0)}, {}),
    'current-0.35-NE': ('current 0.35 m/s toward NE', None, {'current': _cur(0.35, 45.0)}, {}),
    'current-0.4-W': ('current 0.4 m/s toward W', None, {'current': _cur(0.4, 270.0)}, {}),
    'current-0.3-turning': (
        'current 0.3 m/s, turning 0.5 deg/s (150 deg in 300 s)',
        None,
        {'current': _cur(0.3, 0.0), 'current_turn_rate_deg_s': 0.5},
        {},
    ),
    'tether-20N': ('tether 20 N (back and up, 45 deg), 10 % variation', None, {'tether': 20.0}, {}),
    'tether-60N': ('tether 60 N (back and up, 45 deg), 10 % variation', None, {'tether': 60.0}, {}),
    'paper-law': (
        "nominal, the paper's 15-parameter law and field-trial gains (previous default)",
        None,
        {},
        PAPER_LAW,
    ),
}
#: cases run on one plant only
ONLY_ON = {'paper-law': ('6dof',)}


def nominal_vehicle() -> str:
    """The nominal vehicle file (rov_msgs_py's config/argus_mini.yaml)."""
    from rov_msgs_py.node_utils import find_config

    return find_config('rov_msgs_py', 'argus_mini.yaml')


def _vehicle(mod):
    with open(nominal_vehicle()) as f:
        v = yaml.safe_load(f)
    v = copy.deepcopy(v)
    if mod is not None:
        mod(v)
    return v


def _force_for_velocity(v, vel):
    """The NED force that loads the simulated vehicle at rest like the current velocity."""
    dl, dn = v['linear_damping'], v['quadratic_damping']
    return [dl[i] * vel[i] + dn[i] * abs(vel[i]) * vel[i] for i in (0, 1)]


def case_params(plant, case, outdir):
    """The parameter file (path) of one run: the sim's vehicle, current, tether; the
    controller's overrides (paper-law only)."""
    _, mod, sim, ctl = CASES[case]
    v = _vehicle(mod)
    v['name'] = f'argus_mini_{case}'
    vpath = os.path.join(outdir, f'vehicle_{case}.yaml')
    with open(vpath, 'w') as f:
        yaml.safe_dump(v, f, sort_keys=False)
    sp = {'vehicle_file': vpath}
    if 'current_turn_rate_deg_s' in sim:
        sp['current_turn_rate_deg_s'] = sim['current_turn_rate_deg_s']
    tether = _tether(sim['tether']) if 'tether' in sim else None
    if plant == '6dof':
        if 'current' in sim:
            sp['current_from_force'] = False
            sp['current_velocity_ned'] = list(sim['current'])
        if tether is not None:
            sp['tether_force_ned'] = tether
            sp['tether_gm_sigma_n'] = 0.1 * sim['tether']
    else:
        f = [50.0, 50.0]
        if 'current' in sim:
            f = _force_for_velocity(v, sim['current'])
        z = 0.0
        if tether is not None:
            f = [f[0] + tether[0], f[1] + tether[1]]
            z = tether[2]
        sp['current_force_ned'] = [round(f[0], 3), round(f[1], 3), z, 0.0]
    doc = {'/**/sim': {'ros__parameters': sp}}
    if ctl:
        doc['/**/dp_controller'] = {'ros__parameters': dict(ctl)}
    ppath = os.path.join(outdir, f'params_{plant}_{case}.yaml')
    with open(ppath, 'w') as f:
        yaml.safe_dump(doc, f, sort_keys=False)
    return ppath
