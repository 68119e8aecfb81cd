"""Seeded sensor models of the simulator (pure: numpy only, no ROS).

Profiles:

* ``field`` (default): USBL 1 Hz, sigma 0.15 m per horizontal axis and 0.3 m vertical;
  DVL 5 Hz, 0.01 m/s per axis on [u, v, w]; depth 10 Hz, 0.02 m; compass 10 Hz, 0.5 deg.
* ``none``: the same rates, no noise; the reported sigma is a small positive number
  (:data:`NONE_SIGMA`) so that a filter fed by it stays well posed.

Timing is in integer nanoseconds. A sensor with period P fires at the first frame in each period
slot ``t_ns // P_ns``; when the frame step divides P (the normal case, dt = 0.01 s) that is exactly
the frames with ``t_ns % P_ns == 0``. Each sensor draws from its own random stream (spawned from
one ``SeedSequence(seed)``), so the noise of one sensor does not depend on the others.
"""
import math
from dataclasses import dataclass
from typing import Dict, List

import numpy as np

PROFILES = ('none', 'field')
NONE_SIGMA = 1.0e-3
NS_PER_S = 1_000_000_000

SENSOR_NAMES = ('usbl', 'dvl', 'depth', 'compass')


@dataclass(frozen=True)
class SensorSpec:
    name: str
    period_ns: int
    sigma: tuple          # per measured component


#: the `field` profile (the rates are shared with `none`)
FIELD_SPECS = {
    'usbl': SensorSpec('usbl', NS_PER_S, (0.15, 0.15, 0.30)),
    'dvl': SensorSpec('dvl', NS_PER_S // 5, (0.01, 0.01, 0.01)),
    'depth': SensorSpec('depth', NS_PER_S // 10, (0.02,)),
    'compass': SensorSpec('compass', NS_PER_S // 10, (math.radians(0.5),)),
}


@dataclass
class Measurement:
    """One sensor sample: ``value`` (usbl [N,E,D], dvl [u,v,w], depth [D], compass [psi]) and the
    1-sigma per component (what a message should report as covariance)."""
    name: str
    t_ns: int
    value: np.ndarray
    sigma: np.ndarray


def _wrap(a: float) -> float:
    a = float(a)
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w < 0.0:
        w += 2.0 * math.pi
    w -= math.pi
    return math.pi if w == -math.pi else w


class SensorSuite:
    """USBL, DVL, depth and compass with a noise profile and a seed."""

    def __init__(self, profile: str = 'field', seed: int = 1):
        if profile not in PROFILES:
            raise ValueError(f'sensor profile must be one of {list(PROFILES)}, got "{profile}"')
        self.profile = profile
        self.seed = int(seed)
        self.specs: Dict[str, SensorSpec] = dict(FIELD_SPECS)
        children = np.random.SeedSequence(self.seed).spawn(len(SENSOR_NAMES))
        self._rng = {n: np.random.default_rng(s) for n, s in zip(SENSOR_NAMES, children)}
        self._last_slot = {n: -1 for n in SENSOR_NAMES}
        self.counts = {n: 0 for n in SENSOR_NAMES}

    def true_sigma(self, name: str) -> np.ndarray:
        """The noise actually added (zero for `none`)."""
        s = np.asarray(self.specs[name].sigma, dtype=float)
        return s if self.profile == 'field' else np.zeros_like(s)

    def reported_sigma(self, name: str) -> np.ndarray:
        """The sigma a message reports (never zero)."""
        s = np.asarray(self.specs[name].sigma, dtype=float)
        return s if self.profile == 'field' else np.full_like(s, NONE_SIGMA)

    def due(self, t_ns: int) -> List[str]:
        """Names of the sensors that fire at frame time t_ns (does not change the state)."""
        t_ns = int(t_ns)
        return [n for n in SENSOR_NAMES
                if t_ns // self.specs[n].period_ns > self._last_slot[n]]

    def sample(self, t_ns: int, eta, nu) -> List[Measurement]:
        """Measure the true state (eta [N,E,D,psi], nu [u,v,w,r]) with every sensor that is due
        at t_ns and mark them as fired. Call once per frame, with non-decreasing t_ns."""
        t_ns = int(t_ns)
        eta = np.asarray(eta, dtype=float)
        nu = np.asarray(nu, dtype=float)
        out = []
        for n in self.due(t_ns):
            self._last_slot[n] = t_ns // self.specs[n].period_ns
            self.counts[n] += 1
            if n == 'usbl':
                truth = eta[:3]
            elif n == 'dvl':
                truth = nu[:3]
            elif n == 'depth':
                truth = eta[2:3]
            else:
                truth = eta[3:4]
            sig = self.true_sigma(n)
            noise = self._rng[n].standard_normal(truth.shape) * sig
            value = truth + noise
            if n == 'compass':
                value = np.array([_wrap(value[0])])
            out.append(Measurement(n, t_ns, value, self.reported_sigma(n)))
        return out
