"""Vehicle description (one YAML shared by simulator and allocator) -> model matrices.

Pure module: numpy and PyYAML only. The 4-DOF control plant model of Ohrem et al. (2022),
eqs. 1-2, uses diagonal M = M_RB + M_A, D_l, D_n(nu) = diag(k_n |nu|) and constant g; the
thrust allocation matrix B (4 x 6, rows X, Y, Z, N of Appendix A) is computed from each
thruster's position r and unit direction d: force row = d, yaw row = (r x d)_z.
"""
import math
import os
from dataclasses import dataclass

import numpy as np
import yaml

DEFAULT_VEHICLE_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                    'config', 'argus_mini.yaml')


@dataclass
class Vehicle:
    name: str
    M_RB: np.ndarray          # (4,) diagonal
    M_A: np.ndarray           # (4,)
    D_l: np.ndarray           # (4,)
    D_n: np.ndarray           # (4,)  D_n(nu) = diag(D_n * |nu|)
    g: np.ndarray             # (4,)
    thruster_names: tuple
    positions: np.ndarray     # (6, 3)
    directions: np.ndarray    # (6, 3) unit vectors
    f_max: np.ndarray         # (6,) forward limit (N), > 0
    f_min: np.ndarray         # (6,) reverse limit (N), < 0
    slew_rate: float

    @property
    def M(self) -> np.ndarray:
        return self.M_RB + self.M_A

    @property
    def B(self) -> np.ndarray:
        """4 x n_thrusters allocation matrix for [X, Y, Z, N]."""
        r, d = self.positions, self.directions
        yaw = r[:, 0] * d[:, 1] - r[:, 1] * d[:, 0]
        return np.vstack([d[:, 0], d[:, 1], d[:, 2], yaw])

    @property
    def B6(self) -> np.ndarray:
        """6 x n allocation matrix for [X, Y, Z, K, M, N] (force; moment r x d)."""
        r, d = self.positions, self.directions
        return np.vstack([d.T, np.cross(r, d).T])

    def psi_true(self, tau_c_ne=(50.0, 50.0)) -> np.ndarray:
        """The 15 true adaptive parameters (paper eq. 28 order) for a current force tau_c."""
        return np.concatenate([self.M, self.D_l, self.D_n, [self.g[2]], tau_c_ne])

    def normalized_to_thrust(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        return np.where(u >= 0.0, u * self.f_max, -u * self.f_min)

    def thrust_to_normalized(self, f) -> np.ndarray:
        f = np.asarray(f, dtype=float)
        return np.where(f >= 0.0, f / self.f_max, -f / self.f_min)


def _vec(d, key, n):
    v = np.asarray(d[key], dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f'vehicle file: {key} must be {n} finite numbers')
    return v


def load_vehicle(path: str = DEFAULT_VEHICLE_FILE) -> Vehicle:
    with open(path) as f:
        d = yaml.safe_load(f)
    th = d['thrusters']
    pos, dirs, fmax, fmin, names = [], [], [], [], []
    for t in th:
        a = math.radians(float(t.get('azimuth_deg', 0.0)))
        e = math.radians(float(t.get('elevation_deg', 0.0)))
        # azimuth about body z (down) from x; elevation positive upwards (-z)
        dirs.append([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), -math.sin(e)])
        pos.append([float(x) for x in t['position']])
        fmax.append(float(t['max_forward_n']))
        fmin.append(-abs(float(t['max_reverse_n'])))
        names.append(str(t['name']))
    v = Vehicle(name=str(d.get('name', os.path.basename(path))),
                M_RB=_vec(d, 'rigid_body_mass', 4), M_A=_vec(d, 'added_mass', 4),
                D_l=_vec(d, 'linear_damping', 4), D_n=_vec(d, 'quadratic_damping', 4),
                g=_vec(d, 'restoring', 4), thruster_names=tuple(names),
                positions=np.array(pos), directions=np.array(dirs),
                f_max=np.array(fmax), f_min=np.array(fmin),
                slew_rate=float(d.get('slew_rate_per_s', 1.5)))
    if np.any(v.M <= 0) or np.any(v.D_l < 0) or np.any(v.D_n < 0):
        raise ValueError('vehicle file: masses must be positive and damping non-negative')
    if np.any(v.f_max <= 0) or np.any(v.f_min >= 0):
        raise ValueError('vehicle file: thruster limits must be > 0 forward and < 0 reverse')
    return v


def appendix_a_B() -> np.ndarray:
    """The printed Appendix A matrix, rows X, Y, Z, N (for tests against the vehicle file)."""
    c, s = math.cos(math.radians(35)), math.sin(math.radians(35))
    b = [0.216 * c + 0.202 * s, -0.216 * c + 0.202 * s, 0.265 * c - 0.195 * s,
         -0.265 * c - 0.195 * s]
    return np.array([[c, c, c, c, 0, 0],
                     [s, -s, -s, s, 0, 0],
                     [0, 0, 0, 0, 1, 1],
                     [b[0], b[1], b[2], b[3], 0, 0]])
