"""The net and the forward DVL inside SimCore (pure: numpy only): built when the sim's
``dvl_forward`` parameter (or the vehicle file's ``dvl_forward.enabled``) is true, else never
constructed, so a run without it is bit-identical to one before issue 28.

Per step (the SensorSuite's timing: the first step of each period slot) the forward DVL
measures from the plant's true pose; per frame the truth distance to the net, the azimuth and
depth, and the contact counter (a contact = an entry of the body origin into ``distance <
net_contact_clearance_m``, counted once per entry). The current that deforms the net is the
6-DOF plant's current velocity, or on paper4dof the velocity that loads the vehicle like its
current force (rov_sim.plant6dof.current_velocity_for_force). The DVL's noise stream is its own
(SeedSequence([seed, 28])): the other sensors' noise does not change.
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from rov_msgs_py.dvl_forward import load_geometry
from rov_msgs_py.kinematics import Rzyx
from rov_sim.net import load_net
from rov_sim.plant6dof import current_velocity_for_force
from rov_sim.sensors.sensor_dvl_forward import ForwardDvlModel, ForwardDvlSample  # noqa: F401

#: the forward DVL's own noise stream: SeedSequence([seed, STREAM])
STREAM = 28


class NetTruth(NamedTuple):
    """The truth at a frame: the body origin's distance to the net (m, positive inside), its
    azimuth from the cage centre and depth, the contacts so far, in contact now."""

    distance_m: float
    azimuth_rad: float
    depth_m: float
    contacts: int
    in_contact: bool


def enabled(cfg: dict, vehicle_path: str) -> bool:
    """The sim parameter ``dvl_forward`` or the vehicle file's ``dvl_forward.enabled``."""
    return bool(cfg.get('dvl_forward', False)) or load_geometry(vehicle_path)[0]


def _quat_to_R(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


class NetSensing:
    """The net, the forward DVL on it, the truth distance and the contact counter."""

    def __init__(self, cfg: dict, vehicle_path: str, vehicle, noisy: bool):
        self.net = load_net(cfg.get('site_file', ''), cfg.get('net_file', ''))
        self.geometry = load_geometry(vehicle_path)[1]
        rng = np.random.default_rng(np.random.SeedSequence([int(cfg['seed']), STREAM]))
        self.dvl = ForwardDvlModel(self.geometry, self.net, rng, noisy)
        self.vehicle = vehicle
        self.clearance_m = float(cfg.get('net_contact_clearance_m', 0.5))
        self.contacts = 0
        self._in_contact = False
        self.min_distance_m = math.inf

    def current_ne(self, plant, six: bool):
        """The water velocity (N, E) that deforms the net now."""
        if six:
            v = plant.current_velocity_ned
            return (float(v[0]), float(v[1]))
        v = current_velocity_for_force(self.vehicle, np.asarray(plant.tau_c_ned, dtype=float)[:2])
        return (float(v[0]), float(v[1]))

    def sample(self, t_ns: int, plant, six: bool, faults=None) -> Optional[ForwardDvlSample]:
        """The forward DVL's sample when it is due at t_ns, else None."""
        if not self.dvl.due(t_ns):
            return None
        eta = plant.eta
        if six:
            R = _quat_to_R(plant.quaternion)
            nu6 = plant.nu6
            v, w = nu6[:3], nu6[3:6]
        else:
            R = Rzyx(0.0, 0.0, float(eta[3]))
            nu = plant.nu
            v, w = nu[:3], (0.0, 0.0, float(nu[3]))
        lost = None if faults is None else faults.forward_beams_lost(int(t_ns))
        return self.dvl.measure(t_ns, eta[:3], R, v, w, self.current_ne(plant, six), lost)

    def truth(self, plant, six: bool) -> NetTruth:
        """The frame's truth; counts a contact on entry."""
        p = plant.eta[:3]
        d = self.net.distance(p, self.current_ne(plant, six))
        self.min_distance_m = min(self.min_distance_m, d)
        now = d < self.clearance_m
        if now and not self._in_contact:
            self.contacts += 1
        self._in_contact = now
        az, depth = self.net.azimuth_depth(p)
        return NetTruth(d, az, depth, self.contacts, now)
