"""Vehicle description (one YAML shared by simulator and allocator) -> model matrices.

Pure module: numpy and PyYAML only. The 4-DOF control plant model of Ohrem et al. (2022),
eqs. 1-2, uses diagonal M = M_RB + M_A, D_l, D_n(nu) = diag(k_n |nu|) and constant g; the
thrust allocation matrix B (4 x 6, rows X, Y, Z, N of Appendix A) is computed from each
thruster's position r and unit direction d: force row = d, yaw row = (r x d)_z.
"""

import math
import os
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import yaml

from rov_msgs_py.kinematics import skew
from rov_msgs_py.paths import packaged_config

DEFAULT_VEHICLE_FILE = packaged_config('argus_mini.yaml')


@dataclass
class Vehicle:
    name: str
    M_RB: np.ndarray  # (4,) diagonal
    M_A: np.ndarray  # (4,)
    D_l: np.ndarray  # (4,)
    D_n: np.ndarray  # (4,)  D_n(nu) = diag(D_n * |nu|)
    g: np.ndarray  # (4,)
    thruster_names: tuple
    positions: np.ndarray  # (6, 3)
    directions: np.ndarray  # (6, 3) unit vectors
    f_max: np.ndarray  # (6,) forward limit (N), > 0
    f_min: np.ndarray  # (6,) reverse limit (N), < 0
    slew_rate: float
    six_dof: Optional['SixDof'] = None  # the 6-DOF description (issue 4); None in old files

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


@dataclass
class SixDof:
    """The 6-DOF description of the vehicle (Fossen 2011): DOF order [u, v, w, p, q, r],
    body frame FRD, moments about the centre of origin (CO).

    ``M_RB`` is built from the mass, the inertia about the CG and r_g (parallel-axis theorem);
    the restoring forces come from W = m g, the buoyancy and r_g, r_b.
    """

    mass: float
    inertia_cg: np.ndarray  # (3, 3) about the CG
    r_g: np.ndarray  # (3,) CG in the body frame (m)
    r_b: np.ndarray  # (3,) CB
    buoyancy_n: float  # B (N)
    added_mass: np.ndarray  # (6,) diagonal M_A
    D_l: np.ndarray  # (6,)
    D_n: np.ndarray  # (6,)
    thruster_time_constant_s: float = 0.1
    thruster_deadband: float = 0.0  # |u| below -> no thrust (normalized)
    thrust_curve_linear: float = 1.0  # f/f_lim = a u' + (1 - a) u'|u'|, u' past the deadband
    tether_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gravity: float = 9.81

    @property
    def weight_n(self) -> float:
        return self.mass * self.gravity

    @property
    def M_RB(self) -> np.ndarray:
        m, rg = self.mass, self.r_g
        S = skew(rg)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * S
        M[3:, :3] = m * S
        M[3:, 3:] = self.inertia_cg - m * S @ S
        return M

    @property
    def M_A(self) -> np.ndarray:
        return np.diag(self.added_mass)

    @property
    def M(self) -> np.ndarray:
        return self.M_RB + self.M_A

    @property
    def restoring_stiffness(self) -> np.ndarray:
        """Small-angle roll and pitch restoring coefficients [K_phi, M_theta] (N m / rad):
        z_g W - z_b B (the metacentric heights times the weight for a submerged body)."""
        W, B = self.weight_n, self.buoyancy_n
        k = self.r_g[2] * W - self.r_b[2] * B
        return np.array([k, k])

    @property
    def natural_periods_s(self) -> np.ndarray:
        """Undamped roll and pitch natural periods 2 pi sqrt(M_ii / K_ii) (s)."""
        M = self.M
        k = self.restoring_stiffness
        return 2.0 * math.pi * np.sqrt(np.array([M[3, 3], M[4, 4]]) / k)

    def thrust_curve(self, u, f_max, f_min) -> np.ndarray:
        """Normalized command (clipped to [-1, 1]) -> steady-state thrust (N): deadband, then
        the curve a u' + (1 - a) u'|u'| to the forward / reverse limit."""
        u = np.clip(np.asarray(u, dtype=float), -1.0, 1.0)
        db = self.thruster_deadband
        a = np.maximum(np.abs(u) - db, 0.0) / (1.0 - db)
        c = self.thrust_curve_linear * a + (1.0 - self.thrust_curve_linear) * a * a
        return np.where(u >= 0.0, c * f_max, c * f_min)

    def thrust_curve_inverse(self, f, f_max, f_min) -> np.ndarray:
        """Thrust (N) -> the normalized command that produces it (inverse of thrust_curve)."""
        f = np.asarray(f, dtype=float)
        c = np.clip(np.where(f >= 0.0, f / f_max, f / f_min), 0.0, 1.0)
        lin = self.thrust_curve_linear
        if lin >= 1.0:
            a = c
        else:
            q = 1.0 - lin
            a = (-lin + np.sqrt(lin * lin + 4.0 * q * c)) / (2.0 * q)
        u = a * (1.0 - self.thruster_deadband) + np.where(a > 0, self.thruster_deadband, 0.0)
        return np.where(f >= 0.0, u, -u)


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
    v = Vehicle(
        name=str(d.get('name', os.path.basename(path))),
        M_RB=_vec(d, 'rigid_body_mass', 4),
        M_A=_vec(d, 'added_mass', 4),
        D_l=_vec(d, 'linear_damping', 4),
        D_n=_vec(d, 'quadratic_damping', 4),
        g=_vec(d, 'restoring', 4),
        thruster_names=tuple(names),
        positions=np.array(pos),
        directions=np.array(dirs),
        f_max=np.array(fmax),
        f_min=np.array(fmin),
        slew_rate=float(d.get('slew_rate_per_s', 1.5)),
        six_dof=_six_dof(d['six_dof']) if 'six_dof' in d else None,
    )
    if np.any(v.M <= 0) or np.any(v.D_l < 0) or np.any(v.D_n < 0):
        raise ValueError('vehicle file: masses must be positive and damping non-negative')
    if np.any(v.f_max <= 0) or np.any(v.f_min >= 0):
        raise ValueError('vehicle file: thruster limits must be > 0 forward and < 0 reverse')
    return v


def _six_dof(d) -> SixDof:
    inertia = np.asarray(d['inertia_cg'], dtype=float)
    if inertia.shape == (3,):
        inertia = np.diag(inertia)
    if (
        inertia.shape != (3, 3)
        or not np.allclose(inertia, inertia.T)
        or np.any(np.linalg.eigvalsh(inertia) <= 0)
    ):
        raise ValueError('vehicle file: six_dof.inertia_cg must be 3 or 3x3 symmetric positive')
    th = d.get('thrusters', {})
    sd = SixDof(
        mass=float(d['mass']),
        inertia_cg=inertia,
        r_g=_vec(d, 'r_g', 3),
        r_b=_vec(d, 'r_b', 3),
        buoyancy_n=float(d['buoyancy_n']),
        added_mass=_vec(d, 'added_mass', 6),
        D_l=_vec(d, 'linear_damping', 6),
        D_n=_vec(d, 'quadratic_damping', 6),
        thruster_time_constant_s=float(th.get('time_constant_s', 0.1)),
        thruster_deadband=float(th.get('deadband', 0.0)),
        thrust_curve_linear=float(th.get('curve_linear', 1.0)),
        tether_point=np.asarray(d.get('tether_point', [0.0, 0.0, 0.0]), dtype=float),
        gravity=float(d.get('gravity', 9.81)),
    )
    if sd.mass <= 0 or np.any(sd.added_mass < 0) or np.any(sd.D_l < 0) or np.any(sd.D_n < 0):
        raise ValueError('vehicle file: six_dof mass positive, added mass and damping >= 0')
    if not (
        0.0 <= sd.thruster_deadband < 0.5
        and 0.0 <= sd.thrust_curve_linear <= 1.0
        and sd.thruster_time_constant_s >= 0.0
    ):
        raise ValueError(
            'vehicle file: six_dof.thrusters deadband in [0, 0.5), curve_linear '
            'in [0, 1], time_constant_s >= 0'
        )
    if np.any(sd.restoring_stiffness <= 0):
        raise ValueError('vehicle file: CG must lie below CB (z_g W - z_b B > 0)')
    return sd


def appendix_a_B() -> np.ndarray:
    """The printed Appendix A matrix, rows X, Y, Z, N (for tests against the vehicle file)."""
    c, s = math.cos(math.radians(35)), math.sin(math.radians(35))
    b = [
        0.216 * c + 0.202 * s,
        -0.216 * c + 0.202 * s,
        0.265 * c - 0.195 * s,
        -0.265 * c - 0.195 * s,
    ]
    return np.array(
        [
            [c, c, c, c, 0, 0],
            [s, -s, -s, s, 0, 0],
            [0, 0, 0, 0, 1, 1],
            [b[0], b[1], b[2], b[3], 0, 0],
        ]
    )
