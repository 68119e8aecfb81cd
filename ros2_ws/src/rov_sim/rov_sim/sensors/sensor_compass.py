"""Compass heading psi: white noise, a constant heading bias (installation / local magnetic
deviation) plus a bias random walk; wrapped to (-pi, pi]."""
import math

import numpy as np

from rov_sim.sensors.base import SensorModel


def wrap(a: float) -> float:
    a = float(a)
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w < 0.0:
        w += 2.0 * math.pi
    w -= math.pi
    return math.pi if w == -math.pi else w


class CompassModel(SensorModel):
    n = 1

    def __init__(self, spec, rng, noisy):
        super().__init__(spec, rng, noisy)
        if noisy:
            self.bias = self.bias + math.radians(float(spec.extra.get('heading_bias_deg', 0.0)))

    def truth(self, x):
        return np.array([x[3]])

    def post(self, value):
        return np.array([wrap(value[0])])
