"""DP control laws, selectable by name: make_law(name, params)."""
from typing import Optional

from rov_dp_controller.laws.adaptive_backstepping import (AdaptiveBacksteppingLaw,
                                                           DisturbanceAdaptiveLaw, phi_matrix)
from rov_dp_controller.laws.base import DpLaw, backstepping_signals
from rov_dp_controller.laws.integral_backstepping import IntegralBacksteppingLaw

LAWS = {
    AdaptiveBacksteppingLaw.name: AdaptiveBacksteppingLaw,
    DisturbanceAdaptiveLaw.name: DisturbanceAdaptiveLaw,
    IntegralBacksteppingLaw.name: IntegralBacksteppingLaw,
}

#: parameter keys each law takes from the controller's parameter set
_KEYS = {
    AdaptiveBacksteppingLaw.name: ('K1', 'K2', 'gamma', 'psi_hat_initial'),
    DisturbanceAdaptiveLaw.name: ('K1', 'K2', 'gamma', 'psi_hat_initial'),
    IntegralBacksteppingLaw.name: ('K1', 'K2', 'K_I', 'psi_hat_initial'),
}


def law_names():
    return tuple(LAWS)


def law_params(name: str, params: dict) -> dict:
    """The subset of params the law `name` takes."""
    return {k: params[k] for k in _KEYS[name] if k in params}


def make_law(name: str, params: Optional[dict] = None) -> DpLaw:
    """Build a law by name; params may hold more keys than the law needs."""
    if name not in LAWS:
        raise ValueError(f'unknown controller "{name}", known: {sorted(LAWS)}')
    return LAWS[name](**law_params(name, params or {}))


__all__ = ['DpLaw', 'AdaptiveBacksteppingLaw', 'DisturbanceAdaptiveLaw',
           'IntegralBacksteppingLaw', 'phi_matrix', 'backstepping_signals', 'make_law',
           'law_names', 'LAWS']
