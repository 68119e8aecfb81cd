"""The tuning objective and the laws' search spaces. Pure: the standard library.

Cost of one run (lower is better): a weighted sum of the mean N-E error (m), the depth error rms
(m), the heading error rms (deg) and the thrust usage (mean |tau_i| / max_wrench_i over the
metrics window), capped at FAIL_COST; a failed run, or one without metrics, costs FAIL_COST. The
cost of a set of runs is the mean over the runs.

A search space is a list of :class:`Dim`: one log-uniform scalar, written into some entries of a
dp_controller vector parameter (``set``), or multiplying a base vector (``scale``). The ranges
lie inside the bounds the controller declares for the parameter (controller_params.py's Param
descriptors; tests/unit/test_campaign_core.py checks it).
"""

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from rov_dp_controller.laws.adaptive_backstepping import default_gamma

WEIGHTS = dict(ne=1.0, depth=0.5, heading=0.01, thrust=0.2)
FAIL_COST = 10.0
#: report / trace fields of the four terms
FIELDS = dict(ne='ne_mean_m', depth='down_rms_m', heading='heading_rms_deg', thrust='thrust_usage')


def _num(x) -> Optional[float]:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return None
    return float(x)


def run_cost(record: dict, weights: Dict[str, float] = None) -> float:
    """Cost of one run record (campaigns.store)."""
    w = dict(WEIGHTS, **(weights or {}))
    if record is None or record.get('status') != 'ok':
        return FAIL_COST
    rep = record.get('report') or {}
    vals = dict(rep, **(record.get('trace') or {}))
    total = 0.0
    for term, field in FIELDS.items():
        if not w.get(term):
            continue
        v = _num(vals.get(field))
        if v is None:
            return FAIL_COST
        total += w[term] * v
    return min(FAIL_COST, total)


def set_cost(records, weights=None) -> float:
    """Mean cost over a set of runs (every run of the set counts: a missing one is FAIL_COST)."""
    records = list(records)
    if not records:
        return FAIL_COST
    return sum(run_cost(r, weights) for r in records) / len(records)


@dataclass(frozen=True)
class Dim:
    name: str
    param: str
    lo: float
    hi: float
    idx: Tuple[int, ...] = ()  # 'set' / 'routh': the entries of the vector that take the value
    #: 'set' | 'scale' (multiplies every entry of the base vector) | 'routh' (K_I as a fraction
    #: of its Routh-Hurwitz limit for the point's K1, K2 and the nominal mass and damping:
    #: laws/integral_backstepping.routh_hurwitz_ki_limit; most samples of a plain K_I range are
    #: unstable, e.g. the default K_I with the field K1, K2)
    kind: str = 'set'


#: dp_controller gain vectors of the field-1 scenario (rov_bringup.mission.GAINS['field']) and
#: controller.yaml (the rest): the base a search space writes into
FIELD_GAMMA = default_gamma().tolist()  # 50 except the three 0.5 (Appendix B)
BASE = dict(
    K1=[0.5, 0.5, 0.5, 10.0],
    K2=[30.0, 30.0, 30.0, 0.5],
    gamma=FIELD_GAMMA,
    K_I=[50.0, 50.0, 20.0, 50.0],
    Kp=[30.0, 30.0, 40.0, 10.0],
    Kd=[0.2, 0.2, 0.1, 0.2],
    bias_time_constant=[100.0, 100.0, 100.0, 100.0],
    smc_boundary=[0.05, 0.05, 0.05, 0.05],
    smc_gain_rate=[2000.0, 2000.0, 2000.0, 200.0],
    smc_gain_max=[300.0, 300.0, 300.0, 50.0],
)

_BACKSTEPPING = (
    Dim('K1_ne', 'K1', 0.05, 5.0, (0, 1)),
    Dim('K1_d', 'K1', 0.05, 5.0, (2,)),
    Dim('K1_psi', 'K1', 0.5, 50.0, (3,)),
    Dim('K2_ne', 'K2', 3.0, 1000.0, (0, 1)),
    Dim('K2_d', 'K2', 3.0, 1000.0, (2,)),
    Dim('K2_psi', 'K2', 0.05, 50.0, (3,)),
)
SPACES = {
    'adaptive-backstepping': _BACKSTEPPING
    + (Dim('gamma_scale', 'gamma', 0.05, 20.0, (), 'scale'),),
    'disturbance-adaptive': _BACKSTEPPING + (Dim('gamma_scale', 'gamma', 0.05, 20.0, (), 'scale'),),
    'integral-backstepping': _BACKSTEPPING
    + (
        Dim('K_I_frac_n', 'K_I', 0.01, 10.0, (0,), 'routh'),
        Dim('K_I_frac_e', 'K_I', 0.01, 10.0, (1,), 'routh'),
        Dim('K_I_frac_d', 'K_I', 0.01, 10.0, (2,), 'routh'),
        Dim('K_I_frac_psi', 'K_I', 0.01, 10.0, (3,), 'routh'),
    ),
    'pd-bias': (
        Dim('Kp_ne', 'Kp', 5.0, 5000.0, (0, 1)),
        Dim('Kp_d', 'Kp', 5.0, 5000.0, (2,)),
        Dim('Kp_psi', 'Kp', 1.0, 1000.0, (3,)),
        Dim('Kd_ne', 'Kd', 0.05, 2000.0, (0, 1)),
        Dim('Kd_d', 'Kd', 0.05, 2000.0, (2,)),
        Dim('Kd_psi', 'Kd', 0.05, 500.0, (3,)),
        Dim('bias_tc', 'bias_time_constant', 2.0, 1000.0, (0, 1, 2, 3)),
    ),
    'sliding-mode': _BACKSTEPPING
    + (
        # the boundary layer in m/s (surge, sway, heave) and in rad/s (yaw): two dimensions, as
        # one number cannot be right in both units
        Dim('smc_boundary_lin', 'smc_boundary', 0.005, 1.0, (0, 1, 2)),
        Dim('smc_boundary_psi', 'smc_boundary', 0.005, 1.0, (3,)),
        Dim('smc_gain_rate_scale', 'smc_gain_rate', 0.01, 10.0, (), 'scale'),
        Dim('smc_gain_max_scale', 'smc_gain_max', 0.05, 10.0, (), 'scale'),
    ),
}


#: the hi bound the controller declares for K_I (controller_params.K_I_MAX)
K_I_MAX = 1.0e4


def routh_limit(K1, K2):
    """K_I Routh-Hurwitz limit per DOF with the nominal (Appendix A) mass and linear damping."""
    from rov_bringup.mission import NOMINAL_PSI

    m, d = NOMINAL_PSI[0:4], NOMINAL_PSI[4:8]
    return [(d[i] + K2[i]) * (K1[i] * K2[i] + 1.0) / m[i] for i in range(4)]


def defaults(law: str, base: dict = None) -> dict:
    """The point of the search space that gives the base gains (clipped into the ranges)."""
    b = dict(BASE, **(base or {}))
    out = {}
    lim = routh_limit(b['K1'], b['K2'])
    for d in SPACES[law]:
        if d.kind == 'scale':
            v = 1.0
        elif d.kind == 'routh':
            v = float(b[d.param][d.idx[0]]) / lim[d.idx[0]]
        else:
            v = float(b[d.param][d.idx[0]])
        out[d.name] = min(d.hi, max(d.lo, v))
    return out


def to_params(law: str, point: dict, base: dict = None) -> dict:
    """{dp_controller parameter: vector} for a point {dim name: value}."""
    b = dict(BASE, **(base or {}))
    out = {}
    for d in SPACES[law]:
        vec = list(out.get(d.param, b[d.param]))
        v = float(point[d.name])
        if d.kind == 'scale':
            vec = [x * v for x in b[d.param]]
        elif d.kind == 'routh':  # after K1 and K2 (the space lists them first)
            lim = routh_limit(out.get('K1', b['K1']), out.get('K2', b['K2']))
            for i in d.idx:
                vec[i] = min(K_I_MAX, v * lim[i])
        else:
            for i in d.idx:
                vec[i] = v
        out[d.param] = [float(f'{x:.6g}') for x in vec]
    return out
