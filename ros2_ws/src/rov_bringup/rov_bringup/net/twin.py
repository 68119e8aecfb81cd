"""The headless twin with the net (issue 28): headless.Twin plus the simulator's net
(rov_sim.net.NetCage: the site's cage with the sim-only deformation of config/net.yaml), the
forward DVL on it (rov_sim.sensors.sensor_dvl_forward: 4 beams by ray intersection, noise,
dropouts, grazing incidence, beam faults), the net-relative estimator on its ranges
(rov_ekf.net_relative: the plane fit, lock and loss) and the supervisor's ``on_net``: the
chain sim beams -> estimator -> supervisor, each sample at its frame, before the frame's
ground truth reaches the operator.

The net deforms with the current velocity ``current_ne`` (NED, m/s) of the case (the force of
the sim's current_force_ned loads the vehicle like it); roll and pitch for the estimator's
levelling are the plant's (an AHRS; zero on paper4dof). Per sample the log keeps
(t, locked, distance_m, rel_heading_rad, n_beams, the true beam ranges).
"""

import math

import numpy as np

from rov_bringup import headless

NS = 1_000_000_000


def _rotation(truth):
    """(R_nb, roll, pitch, omega_body) of a SimCore Truth (the yaw alone on paper4dof)."""
    psi = float(truth.eta[3])
    if truth.quaternion is None:
        c, s = math.cos(psi), math.sin(psi)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return R, 0.0, 0.0, np.array([0.0, 0.0, float(truth.nu[3])])
    x, y, z, w = (float(q) for q in truth.quaternion)
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    pq = truth.rates if truth.rates is not None else (0.0, 0.0)
    return R, roll, pitch, np.array([float(pq[0]), float(pq[1]), float(truth.nu[3])])


class NetTwin(headless.Twin):
    """headless.Twin with the net chain. ``net``: the NetCage; ``current_ne``: the current
    velocity (N, E) that deforms it; ``beam_faults``: [(t0, t1)] (s) with every beam lost;
    ``noisy``: the sensor's noise and random dropouts (field noise)."""

    def __init__(
        self,
        scenario,
        values,
        duration_s,
        net,
        current_ne=(0.0, 0.0),
        beam_faults=(),
        noisy=True,
        seed=1,
    ):
        from rov_ekf.net_relative import NetRelativeEstimator, NetRelativeParams
        from rov_msgs_py.dvl_forward import load_geometry
        from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE
        from rov_sim.sensors.sensor_dvl_forward import ForwardDvlModel

        super().__init__(scenario, values, duration_s)
        self.net = net
        self.current_ne = (float(current_ne[0]), float(current_ne[1]))
        vf = values['sim'].get('vehicle_file') or DEFAULT_VEHICLE_FILE
        _enabled, geom = load_geometry(vf)
        rng = np.random.default_rng([int(seed), 28])
        self.fdvl = ForwardDvlModel(geom, net, rng, noisy)
        self.estimator = NetRelativeEstimator(NetRelativeParams(geometry=geom))
        self.beam_faults = [(float(a), float(b)) for a, b in beam_faults]
        self.net_log = []

    def _beams_lost(self, t):
        lost = any(a <= t < b for a, b in self.beam_faults)
        return [lost] * 4 if lost else None

    def frame(self, f) -> bool:
        t_ns = f.t_ns
        if self.fdvl.due(t_ns):
            t = t_ns / NS
            tr = f.truth
            R, roll, pitch, omega = _rotation(tr)
            s = self.fdvl.measure(
                t_ns,
                tr.eta[:3],
                R,
                tr.nu[:3],
                omega,
                self.current_ne,
                self._beams_lost(t),
            )
            est = self.estimator.update(t, s.ranges, roll, pitch)
            self.net_log.append(
                [t, float(est.locked), est.distance_m, est.rel_heading_rad, est.n_beams]
                + [float(x) for x in s.truth_ranges]
            )
            self._emit(self.ctl.on_net(est))
        return super().frame(f)

    def net_arrays(self) -> dict:
        a = np.array(self.net_log, dtype=float).reshape(-1, 9)
        return {
            'net_t': a[:, 0],
            'net_locked': a[:, 1] > 0.5,
            'net_est_distance': a[:, 2],
            'net_est_rel_heading': a[:, 3],
            'net_beams': a[:, 4],
            'net_truth_ranges': a[:, 5:9],
        }
