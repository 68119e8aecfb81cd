"""Scenarios (what the operator does and when) and station-keeping metrics. Pure: numpy only.

A scenario is a list of timed operator actions on sim time plus parameter overrides per node. The
operator node (`operator_node.py`) executes it through the standard interfaces (dp/enable service,
dp/setpoint topic, the sim's parameters), exactly as a user with `ros2 service call` would.

Metrics are computed on ground truth against the setpoint the controller reports as active, from
``metrics_from_s`` (DP engage + 20 s) to the end of the run.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

# --------------------------------------------------------------------------------------------
# gain sets of the paper (Appendix B), as controller parameter overrides
# --------------------------------------------------------------------------------------------
def _gamma(overrides: Dict[int, float], base: float = 50.0) -> List[float]:
    g = [base] * 15
    for i1, v in overrides.items():       # 1-based as printed in the paper
        g[i1 - 1] = v
    return g


GAINS = {
    'field': dict(K1=[0.5, 0.5, 0.5, 10.0], K2=[30.0, 30.0, 30.0, 0.5],
                  gamma=_gamma({4: 0.5, 8: 0.5, 12: 0.5})),
    'paper-4.1': dict(K1=[5.0, 5.0, 5.0, 1.0], K2=[30.0] * 4, gamma=_gamma({})),
    'paper-4.2': dict(K1=[0.5] * 4, K2=[30.0] * 4, gamma=_gamma({1: 1000.0, 5: 1000.0, 9: 300.0})),
}


@dataclass
class Event:
    t: float                 # sim time (s)
    kind: str                # 'enable' | 'disable' | 'setpoint' | 'current'
    value: Optional[Tuple[float, ...]] = None


@dataclass
class Scenario:
    name: str
    description: str
    duration_s: float
    noise: str = 'field'
    feedback: str = 'ekf'                  # 'ekf' (odometry/filtered) or 'truth'
    engage_at_s: float = 5.0
    events: List[Event] = field(default_factory=list)
    params: Dict[str, Dict[str, object]] = field(default_factory=dict)   # node -> overrides

    @property
    def metrics_from_s(self) -> float:
        return self.engage_at_s + 20.0

    def all_events(self) -> List[Event]:
        ev = [Event(self.engage_at_s, 'enable')] + list(self.events)
        return sorted(ev, key=lambda e: e.t)


def _station_keeping() -> Scenario:
    return Scenario(
        name='station-keeping',
        description='Station keeping in a 50/50 N current: DP engaged at t = 5 s at the current '
                    'position estimate (bumpless), field noise, EKF in the loop, field-trial gains.',
        duration_s=300.0,
        params={'dp_controller': dict(GAINS['field'])})


def _paper_4_1() -> Scenario:
    g = dict(GAINS['paper-4.1'])
    g.update(ref_omega=[0.2, 0.2, 0.2, 0.5], ref_zeta=[1.0] * 4, setpoint=[0.0, 0.0, 5.0, 0.0])
    return Scenario(
        name='paper-4.1',
        description='Sec. 4.1: hold [0, 0, 5, 0] for 50 s, move 5 m N, 5 m E, 5 m down and to '
                    '90 deg, hold 100 s, return; full state feedback, no noise, 4.1 gains.',
        duration_s=300.0, noise='none', feedback='truth', engage_at_s=0.05,
        events=[Event(50.0, 'setpoint', (5.0, 5.0, 10.0, 90.0)),
                Event(150.0, 'setpoint', (0.0, 0.0, 5.0, 0.0))],
        params={'dp_controller': g})


SCENARIOS = {s.name: s for s in (_station_keeping(), _paper_4_1())}


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise KeyError(f'unknown scenario "{name}"; known: {", ".join(sorted(SCENARIOS))}')
    return SCENARIOS[name]


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


class Recorder:
    """Collects ground truth, the active setpoint and thruster commands; computes the report."""

    def __init__(self):
        self.t: List[float] = []
        self.eta: List[np.ndarray] = []
        self.sp: List[np.ndarray] = []
        self.cmd_t: List[float] = []
        self.cmd_sat: List[bool] = []
        self.cmd_absmax: List[float] = []

    def add_truth(self, t: float, eta, setpoint):
        """setpoint: [N, E, D, psi(rad)] active in DP, or None when DP is off."""
        if setpoint is None:
            return
        self.t.append(float(t))
        self.eta.append(np.asarray(eta, dtype=float).copy())
        self.sp.append(np.asarray(setpoint, dtype=float).copy())

    def add_command(self, t: float, u6, saturation_level: float = 0.999):
        a = float(np.max(np.abs(u6))) if len(u6) else 0.0
        self.cmd_t.append(float(t))
        self.cmd_absmax.append(a)
        self.cmd_sat.append(a >= saturation_level)

    def report(self, metrics_from_s: float) -> dict:
        t = np.asarray(self.t)
        sel = t >= metrics_from_s
        out = dict(metrics_from_s=float(metrics_from_s), samples=int(np.sum(sel)))
        if not np.any(sel):
            out.update(ne_mean_m=None, ne_std_m=None, ne_max_m=None, down_rms_m=None,
                       heading_rms_deg=None)
        else:
            eta = np.asarray(self.eta)[sel]
            sp = np.asarray(self.sp)[sel]
            ne = np.hypot(eta[:, 0] - sp[:, 0], eta[:, 1] - sp[:, 1])
            dd = eta[:, 2] - sp[:, 2]
            dpsi = np.degrees(_wrap(eta[:, 3] - sp[:, 3]))
            out.update(ne_mean_m=float(np.mean(ne)), ne_std_m=float(np.std(ne)),
                       ne_max_m=float(np.max(ne)), down_rms_m=float(np.sqrt(np.mean(dd ** 2))),
                       heading_rms_deg=float(np.sqrt(np.mean(dpsi ** 2))))
        ct = np.asarray(self.cmd_t)
        csel = ct >= metrics_from_s
        out['thrust_saturation_fraction'] = (float(np.mean(np.asarray(self.cmd_sat)[csel]))
                                             if np.any(csel) else 0.0)
        out['thrust_absmax'] = (float(np.max(np.asarray(self.cmd_absmax)[csel]))
                                if np.any(csel) else 0.0)
        return out
