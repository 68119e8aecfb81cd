"""DVL bottom-track velocity [u, v, w] (body): white noise, bias random walk, loss of bottom
lock (dropouts lasting seconds: no message)."""

import numpy as np

from rov_sim.sensors.base import SensorModel


class DvlModel(SensorModel):
    n = 3

    def truth(self, x):
        return np.array([x[4], x[5], x[6]])
