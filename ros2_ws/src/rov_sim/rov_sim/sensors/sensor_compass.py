"""Compass heading psi: white noise, a constant heading bias (installation / local magnetic
deviation) plus a bias random walk; wrapped to (-pi, pi]."""

import math

import numpy as np

from rov_msgs_py.kinematics import wrap_angle as wrap
from rov_sim.sensors.base import SensorModel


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
