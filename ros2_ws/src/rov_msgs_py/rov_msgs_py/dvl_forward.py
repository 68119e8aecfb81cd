"""The forward-looking DVL's geometry (pure: numpy and PyYAML): the vehicle file's
``dvl_forward:`` section, shared by the simulator's sensor model (rov_sim) and the net-relative
estimator (rov_ekf), so both use the same beams.

A Water Linked A50 has 4 beams at 22.5 deg from its boresight. In the sensor's own frame
(``dvl_forward``: z = the boresight, x = the unit's reference arrow, y = z cross x), beam i
points at azimuth ``beam_azimuths_deg[i]`` about the boresight, measured from x towards y:

    b_i = (sin(tilt) cos(a_i), sin(tilt) sin(a_i), cos(tilt)),   tilt = 22.5 deg.

The mount gives the sensor's position in base_link_frd (m) and its orientation as roll, pitch,
yaw (deg, ZYX: R = Rz(yaw) Ry(pitch) Rx(roll), sensor -> body). Mounted forward: pitch +90 deg
turns the boresight onto body +x (and the sensor's x onto body up).
"""

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
import yaml

from rov_msgs_py.kinematics import Rzyx

N_BEAMS = 4
DEFAULTS = dict(
    position=[0.35, 0.0, 0.0],
    rpy_deg=[0.0, 90.0, 0.0],
    beam_tilt_deg=22.5,
    beam_azimuths_deg=[45.0, 135.0, 225.0, 315.0],
    min_range_m=0.05,
    max_range_m=50.0,
    max_incidence_deg=70.0,
    rate_hz=5.0,
    range_sigma_m=0.01,
    range_sigma_frac=0.005,
    velocity_sigma_m_s=0.01,
    dropout_prob=0.0,
    field_of_view_deg=2.2,
)


@dataclass(frozen=True)
class ForwardDvlGeometry:
    """The mount and the beams: ``origin_body`` (3,), ``R_bs`` (3x3, sensor -> body),
    ``beams_sensor`` / ``beams_body`` (4x3 unit vectors), the ranges' limits, and the noise
    figures of the sensor model (the estimator's range sigma is its own parameter)."""

    origin_body: np.ndarray
    R_bs: np.ndarray
    beams_sensor: np.ndarray
    min_range_m: float
    max_range_m: float
    max_incidence_deg: float
    rate_hz: float
    range_sigma_m: float
    range_sigma_frac: float
    velocity_sigma_m_s: float
    dropout_prob: float
    field_of_view_deg: float

    @property
    def beams_body(self) -> np.ndarray:
        return self.beams_sensor @ self.R_bs.T

    @property
    def boresight_body(self) -> np.ndarray:
        return self.R_bs[:, 2].copy()

    def range_sigma(self, r: float) -> float:
        """1-sigma range noise at range r: hypot(sigma0, frac * r)."""
        return math.hypot(self.range_sigma_m, self.range_sigma_frac * r)

    def hit_points_body(self, ranges) -> np.ndarray:
        """(4, 3) beam end points in base_link_frd (nan rows for non-finite ranges)."""
        r = np.asarray(ranges, dtype=float).reshape(N_BEAMS)
        return self.origin_body + r[:, None] * self.beams_body


def geometry(section: Optional[dict] = None) -> ForwardDvlGeometry:
    """The geometry from a ``dvl_forward:`` dict (missing keys: DEFAULTS). ValueError if bad."""
    d = dict(DEFAULTS)
    d.update(section or {})
    extra = set(d) - set(DEFAULTS)
    if extra:
        raise ValueError(f'dvl_forward: unknown keys {sorted(extra)}')
    pos = np.asarray(d['position'], dtype=float)
    rpy = np.asarray(d['rpy_deg'], dtype=float)
    az = np.asarray(d['beam_azimuths_deg'], dtype=float)
    if pos.shape != (3,) or rpy.shape != (3,) or az.shape != (N_BEAMS,):
        raise ValueError('dvl_forward: position and rpy_deg 3 numbers, beam_azimuths_deg 4')
    nums = [float(d[k]) for k in DEFAULTS if k not in ('position', 'rpy_deg', 'beam_azimuths_deg')]
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rpy)) and np.all(np.isfinite(az))):
        raise ValueError('dvl_forward: values must be finite')
    if not all(math.isfinite(x) and x >= 0.0 for x in nums):
        raise ValueError('dvl_forward: the numbers must be finite and >= 0')
    tilt = math.radians(float(d['beam_tilt_deg']))
    if not (0.0 < tilt < math.pi / 2) or not 0.0 < float(d['min_range_m']) < float(
        d['max_range_m']
    ):
        raise ValueError('dvl_forward: beam_tilt_deg in (0, 90), 0 < min_range_m < max_range_m')
    if float(d['rate_hz']) <= 0.0 or not 0.0 <= float(d['dropout_prob']) <= 1.0:
        raise ValueError('dvl_forward: rate_hz > 0, dropout_prob in [0, 1]')
    a = np.radians(az)
    beams = np.column_stack(
        [math.sin(tilt) * np.cos(a), math.sin(tilt) * np.sin(a), np.full(N_BEAMS, math.cos(tilt))]
    )
    R = Rzyx(*np.radians(rpy))
    return ForwardDvlGeometry(
        origin_body=pos,
        R_bs=R,
        beams_sensor=beams,
        min_range_m=float(d['min_range_m']),
        max_range_m=float(d['max_range_m']),
        max_incidence_deg=float(d['max_incidence_deg']),
        rate_hz=float(d['rate_hz']),
        range_sigma_m=float(d['range_sigma_m']),
        range_sigma_frac=float(d['range_sigma_frac']),
        velocity_sigma_m_s=float(d['velocity_sigma_m_s']),
        dropout_prob=float(d['dropout_prob']),
        field_of_view_deg=float(d['field_of_view_deg']),
    )


def load_geometry(vehicle_path: str) -> Tuple[bool, ForwardDvlGeometry]:
    """(the vehicle file has a ``dvl_forward`` section with ``enabled: true``, its geometry)."""
    with open(vehicle_path, encoding='utf-8') as f:
        d = (yaml.safe_load(f) or {}).get('dvl_forward') or {}
    d = dict(d)
    enabled = bool(d.pop('enabled', False))
    return enabled, geometry(d)
