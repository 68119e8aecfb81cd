"""Seeded sensor models of the simulator (pure: numpy only, no ROS), one module each:
``sensor_usbl``, ``sensor_dvl``, ``sensor_depth``, ``sensor_compass`` over ``base``.

Profiles (``none``, ``field`` default, ``harsh``):

* ``field``: USBL 1 Hz, sigma hypot(0.148 m, 0.5 % of the slant range) per horizontal axis
  (0.15 m at 5 m range) and 0.3 m vertical, 0.5 s latency (stamped at the measurement time,
  delivered late), 1 % multipath outliers of 2 m; DVL 5 Hz, 0.01 m/s, bias random walk
  2e-4 m/s/sqrt(s), a 1-3 s loss of bottom lock every ~5 min; depth 10 Hz, 0.02 m, atmospheric
  offset 100 Pa (1 cm); compass 10 Hz, 0.5 deg, heading bias 0.5 deg.
* ``harsh``: USBL 1 Hz, hypot(0.3 m, 1 %), 0.6 m vertical, latency 0.8-1.0 s, 5 % outliers of
  4 m; DVL 5 Hz, 0.02 m/s, bias walk 1e-3 m/s/sqrt(s), 2-8 s dropouts every ~60 s; depth 0.05 m,
  atmospheric offset 1000 Pa (10 cm); compass 1.5 deg, bias 2 deg plus a random walk.
* ``none``: the field rates, no noise, no bias, latency, dropouts or outliers; the reported
  sigma is :data:`NONE_SIGMA` so that a filter fed by it stays well posed.

Timing is in integer nanoseconds. A sensor with period P fires at the first frame in each period
slot ``t_ns // P_ns``. Each sensor draws from its own random stream (spawned from one
``SeedSequence(seed)``), so one sensor's noise does not depend on the others. Measurements are
stamped at the measurement time and returned by :meth:`SensorSuite.sample` at the first frame at
or after ``t + latency``.
"""

import bisect
import math
from typing import Dict, List

import numpy as np

from rov_sim.sensors.base import NONE_SIGMA, NS_PER_S, Measurement, SensorSpec
from rov_sim.sensors.sensor_compass import CompassModel
from rov_sim.sensors.sensor_depth import DepthModel
from rov_sim.sensors.sensor_dvl import DvlModel
from rov_sim.sensors.sensor_usbl import UsblModel

PROFILES = ('none', 'field', 'harsh')
SENSOR_NAMES = ('usbl', 'dvl', 'depth', 'compass')
_D = math.radians

#: the `field` profile (its rates are shared with `none`)
# fmt: off
FIELD_SPECS = {
    'usbl': SensorSpec('usbl', NS_PER_S, (0.148, 0.148, 0.30), latency_s=0.5,
                       outlier_prob=0.01, outlier_m=2.0, extra={'range_coeff': 0.005}),
    'dvl': SensorSpec('dvl', NS_PER_S // 5, (0.01, 0.01, 0.01), bias_rw=(2e-4,) * 3,
                      dropout_every_s=300.0, dropout_s=(1.0, 3.0)),
    'depth': SensorSpec('depth', NS_PER_S // 10, (0.02,), extra={'atm_offset_pa': 100.0}),
    'compass': SensorSpec('compass', NS_PER_S // 10, (_D(0.5),),
                          extra={'heading_bias_deg': 0.5}),
}

HARSH_SPECS = {
    'usbl': SensorSpec('usbl', NS_PER_S, (0.30, 0.30, 0.60), latency_s=0.8, latency_jitter_s=0.2,
                       outlier_prob=0.05, outlier_m=4.0, extra={'range_coeff': 0.01}),
    'dvl': SensorSpec('dvl', NS_PER_S // 5, (0.02, 0.02, 0.02), bias_sigma0=(0.002,) * 3,
                      bias_rw=(1e-3,) * 3, dropout_every_s=60.0, dropout_s=(2.0, 8.0)),
    'depth': SensorSpec('depth', NS_PER_S // 10, (0.05,), bias_rw=(0.002,),
                        extra={'atm_offset_pa': 1000.0}),
    'compass': SensorSpec('compass', NS_PER_S // 10, (_D(1.5),), bias_rw=(_D(0.02),),
                          extra={'heading_bias_deg': 2.0}),
}
# fmt: on

_MODELS = {'usbl': UsblModel, 'dvl': DvlModel, 'depth': DepthModel, 'compass': CompassModel}


class SensorSuite:
    """USBL, DVL, depth and compass with a noise profile and a seed."""

    def __init__(
        self,
        profile: str = 'field',
        seed: int = 1,
        usbl_transceiver_ned=(0.0, 0.0, 0.0),
        specs: Dict[str, SensorSpec] = None,
    ):
        if profile not in PROFILES:
            raise ValueError(f'sensor profile must be one of {list(PROFILES)}, got "{profile}"')
        self.profile = profile
        self.seed = int(seed)
        base = HARSH_SPECS if profile == 'harsh' else FIELD_SPECS
        self.specs: Dict[str, SensorSpec] = dict(base if specs is None else specs)
        noisy = profile != 'none'
        children = np.random.SeedSequence(self.seed).spawn(len(SENSOR_NAMES))
        self.models = {}
        for n, s in zip(SENSOR_NAMES, children):
            rng = np.random.default_rng(s)
            if n == 'usbl':
                self.models[n] = UsblModel(self.specs[n], rng, noisy, usbl_transceiver_ned)
            else:
                self.models[n] = _MODELS[n](self.specs[n], rng, noisy)
        self._order = [self.models[n] for n in SENSOR_NAMES]
        self._pending = []  # (deliver_ns, seq, Measurement), sorted
        self._seq = 0
        self.counts = {n: 0 for n in SENSOR_NAMES}
        self.next_event_ns = 0  # no sensor fires or delivers before this time

    def true_sigma(self, name: str) -> np.ndarray:
        """The white noise actually added at the nominal range (zero for `none`)."""
        return self.models[name].sigma.copy()

    def reported_sigma(self, name: str) -> np.ndarray:
        """The nominal sigma a message reports (never zero; USBL grows with range)."""
        s = np.asarray(self.specs[name].sigma, dtype=float)
        return s if self.profile != 'none' else np.full_like(s, NONE_SIGMA)

    def due(self, t_ns: int) -> List[str]:
        """Names of the sensors that measure at frame time t_ns (does not change the state)."""
        t_ns = int(t_ns)
        return [m.spec.name for m in self._order if t_ns // m.period_ns > m._last_slot]

    def sample(self, t_ns: int, eta, nu) -> List[Measurement]:
        """Measure the true state (eta [N,E,D,psi], nu [u,v,w,r]) with every sensor that is due
        at t_ns and return the measurements whose delivery time has come (stamped at their
        measurement time). Call once per frame, with non-decreasing t_ns."""
        t_ns = int(t_ns)
        if t_ns < self.next_event_ns:
            return []
        x = None
        out = []
        nxt = 1 << 62
        for m in self._order:
            slot = t_ns // m.period_ns
            if slot > m._last_slot:
                m._last_slot = slot
                if x is None:
                    x = np.concatenate(
                        [np.asarray(eta, dtype=float)[:4], np.asarray(nu, dtype=float)[:3]]
                    )
                meas = m.fire(t_ns, x)
                if meas is not None:
                    lat = m.latency_ns()
                    if lat <= 0:
                        out.append(meas)
                        self.counts[m.spec.name] += 1
                    else:
                        self._seq += 1
                        bisect.insort(self._pending, (t_ns + lat, self._seq, meas))
            nxt = min(nxt, (slot + 1) * m.period_ns)
        while self._pending and self._pending[0][0] <= t_ns:
            meas = self._pending.pop(0)[2]
            self.counts[meas.name] += 1
            out.append(meas)
        if self._pending:
            nxt = min(nxt, self._pending[0][0])
        self.next_event_ns = nxt
        return out

    @property
    def pending(self) -> int:
        """Measurements taken but not yet delivered (latency)."""
        return len(self._pending)

    def stats(self) -> dict:
        return {
            n: dict(fired=m.fired, delivered=self.counts[n], dropped=m.dropped, outliers=m.outliers)
            for n, m in self.models.items()
        }
