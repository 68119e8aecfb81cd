"""DP control laws, selectable by name: make_law(name, params)."""

from typing import Optional

from rov_dp_controller.laws.adaptive_backstepping import (
    AdaptiveBacksteppingLaw,
    DisturbanceAdaptiveLaw,
    phi_matrix,
)
from rov_dp_controller.laws.base import DpLaw, backstepping_signals
from rov_dp_controller.laws.integral_backstepping import IntegralBacksteppingLaw
from rov_dp_controller.laws.pd_bias import PdBiasLaw
from rov_dp_controller.laws.sliding_mode import SlidingModeLaw

LAWS = {
    AdaptiveBacksteppingLaw.name: AdaptiveBacksteppingLaw,
    DisturbanceAdaptiveLaw.name: DisturbanceAdaptiveLaw,
    IntegralBacksteppingLaw.name: IntegralBacksteppingLaw,
    PdBiasLaw.name: PdBiasLaw,
    SlidingModeLaw.name: SlidingModeLaw,
}

# fmt: off
_ADAPTIVE_KEYS = ('K1', 'K2', 'gamma', 'psi_hat_initial', 'discretization', 'projection',
                  'psi_lo', 'psi_hi', 'psi_eps', 'anti_windup', 'composite_gain',
                  'composite_filter_s', 'disturbance_model', 'gamma_ext', 'ext_bound',
                  'ext_eps')

#: parameter keys each law takes from the controller's parameter set
_KEYS = {
    AdaptiveBacksteppingLaw.name: _ADAPTIVE_KEYS,
    DisturbanceAdaptiveLaw.name: _ADAPTIVE_KEYS,
    IntegralBacksteppingLaw.name: ('K1', 'K2', 'K_I', 'psi_hat_initial'),
    PdBiasLaw.name: ('Kp', 'Kd', 'bias_time_constant'),
    SlidingModeLaw.name: ('K1', 'K2', 'smc_boundary', 'smc_gain_rate', 'smc_gain_max',
                          'psi_hat_initial'),
}
# fmt: on

#: every parameter key some law takes (the controller's gain parameters)
GAIN_KEYS = tuple(dict.fromkeys(k for keys in _KEYS.values() for k in keys))

#: the gains whose change resets the law's states (adaptive estimates, integrator, bias
#: estimate, switching gain) to the prior, when the controller's reset_estimates_on_gain_change
#: is on (docs/architecture.md, Safety layers): states adapted under other gains need not be
#: recoverable under the new ones. Not in it: the prior itself, the projection box (a change
#: clamps the estimates into it instead), switches and filter constants.
RESET_KEYS = (
    'K1',
    'K2',
    'gamma',
    'gamma_ext',
    'composite_gain',
    'K_I',
    'Kp',
    'Kd',
    'bias_time_constant',
    'smc_boundary',
    'smc_gain_rate',
    'smc_gain_max',
)


def law_names():
    return tuple(LAWS)


def law_keys(name: str) -> tuple:
    """The parameter keys the law `name` takes."""
    return _KEYS[name]


def law_params(name: str, params: dict) -> dict:
    """The subset of params the law `name` takes."""
    return {k: params[k] for k in _KEYS[name] if k in params}


def make_law(name: str, params: Optional[dict] = None) -> DpLaw:
    """Build a law by name; params may hold more keys than the law needs."""
    if name not in LAWS:
        raise ValueError(f'unknown controller "{name}", known: {sorted(LAWS)}')
    return LAWS[name](**law_params(name, params or {}))


__all__ = [
    'DpLaw',
    'AdaptiveBacksteppingLaw',
    'DisturbanceAdaptiveLaw',
    'IntegralBacksteppingLaw',
    'PdBiasLaw',
    'SlidingModeLaw',
    'phi_matrix',
    'backstepping_signals',
    'make_law',
    'law_names',
    'LAWS',
    'GAIN_KEYS',
    'RESET_KEYS',
    'law_keys',
]
