"""Depth from pressure: the sensor measures absolute pressure p = p_atm_true + rho g D + noise;
the true atmospheric pressure differs from the nominal one the receiver assumes by
``atm_offset_pa``, which shows as a constant depth offset atm_offset_pa / (rho g)."""

import numpy as np

from rov_msgs_py import contract as c
from rov_sim.sensors.base import SensorModel


class DepthModel(SensorModel):
    n = 1

    def __init__(self, spec, rng, noisy):
        super().__init__(spec, rng, noisy)
        self.atm_offset_pa = float(spec.extra.get('atm_offset_pa', 0.0)) if noisy else 0.0
        self.offset_m = self.atm_offset_pa / (c.SEAWATER_DENSITY * c.GRAVITY)

    def truth(self, x):
        return np.array([x[2] + self.offset_m])
