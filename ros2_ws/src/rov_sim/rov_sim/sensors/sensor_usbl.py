"""USBL fix [N, E, D]: noise grows with the slant range to the topside transceiver
(sigma = hypot(sigma0, k * range) per axis), latency (stamped at measurement time, delivered
late), multipath outliers."""

import math

import numpy as np

from rov_sim.sensors.base import SensorModel


class UsblModel(SensorModel):
    n = 3

    def __init__(self, spec, rng, noisy, transceiver_ned=(0.0, 0.0, 0.0)):
        super().__init__(spec, rng, noisy)
        self.transceiver = np.asarray(transceiver_ned, dtype=float)
        self.range_coeff = float(spec.extra.get('range_coeff', 0.0)) if noisy else 0.0
        self._sig = np.empty(3)

    def truth(self, x):
        return np.array([x[0], x[1], x[2]])

    def slant_range(self, pos):
        d = pos - self.transceiver
        return math.sqrt(float(d @ d))

    def reported_sigma(self, truth):
        if not self.noisy:
            return self.sigma
        kr = self.range_coeff * self.slant_range(truth)
        s0 = self.sigma
        return np.array([math.hypot(s0[0], kr), math.hypot(s0[1], kr), math.hypot(s0[2], kr)])
