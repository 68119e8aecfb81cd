"""The net-inspection metrics on ground truth (pure: numpy arrays and the simulator's net model
in, floats out): the distance to the real (deformed) net, the heading to its normal, the speed
along it, the contacts, the camera coverage."""

import math

import numpy as np

from rov_bringup.net.coverage import CameraModel, CoverageGrid

#: a contact: the body origin closer to the net than this (m; the hull's half length, the
#: forward DVL sits 0.35 m ahead of the origin)
CONTACT_CLEARANCE_M = 0.5


def _currents(current_ne, n):
    """current_ne as n rows: one (N, E) for all, or n x 2 (per row)."""
    c = np.asarray((0.0, 0.0) if current_ne is None else current_ne, dtype=float)
    return np.broadcast_to(c.reshape(-1, 2), (n, 2)) if c.size == 2 else c.reshape(n, 2)


def truth_distance(eta, net, current_ne) -> np.ndarray:
    """Distance (m) of each body origin (n x 4 truth) to the net surface (positive inside);
    current_ne: one (N, E) current or one per row."""
    eta = np.asarray(eta, dtype=float)
    cur = _currents(current_ne, len(eta))
    return np.array([net.distance(p[:3], tuple(c)) for p, c in zip(eta, cur)])


def normal_heading(eta, net, current_ne) -> np.ndarray:
    """Heading (rad) of the net's horizontal normal (outward, toward the net) at each body
    origin: the normal of the displaced cross-section through it (current as truth_distance)."""
    eta = np.asarray(eta, dtype=float)
    cur = _currents(current_ne, len(eta))
    out = []
    for p, c in zip(eta, cur):
        g = net.normal(p[:3], tuple(c))
        out.append(math.atan2(g[1], g[0]))
    return np.array(out)


def wrap(a):
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def along_speed(eta, nu, chi, direction) -> np.ndarray:
    """Speed (m/s) over ground along the net (to starboard of the normal chi for 'right')."""
    psi = eta[:, 3]
    c, s = np.cos(psi), np.sin(psi)
    vn = c * nu[:, 0] - s * nu[:, 1]
    ve = s * nu[:, 0] + c * nu[:, 1]
    sgn = 1.0 if direction == 'right' else -1.0
    return sgn * (-np.sin(chi) * vn + np.cos(chi) * ve)


def contacts(distance, clearance=CONTACT_CLEARANCE_M) -> int:
    """Entries into distance < clearance (each counted once)."""
    inside = np.asarray(distance, dtype=float) < clearance
    if len(inside) == 0:
        return 0
    return int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))


def rms(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if len(x) else float('nan')


def coverage(eta, net, current_ne, az_deg, depth_m, every=10, camera=None, **grid):
    """The CoverageGrid of the sector az_deg x depth_m on the net deformed by the current
    current_ne (one (N, E)), seen from every ``every``-th truth pose (50 Hz frames: 5 Hz
    camera frames by default)."""
    cage_c = (net.centre_n, net.centre_e)
    cur = None if current_ne is None else tuple(float(x) for x in current_ne)
    radius = np.vectorize(lambda a, z: net.radius_at(float(a), float(z), cur))
    g = CoverageGrid(cage_c, az_deg, depth_m, radius, camera=camera or CameraModel(), **grid)
    for p in np.asarray(eta, dtype=float)[::every]:
        g.observe(p)
    return g
