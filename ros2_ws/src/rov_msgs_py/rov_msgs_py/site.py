"""The site configuration (pure): the net cage the vehicle works in, one YAML file
(config/site.yaml) read by the controller's geofence, the console and Foxglove.

The cage is a cylinder in map_ned: centre (N, E), radius, the depth of its bottom. The allowed
region is the cylinder shrunk by the margin: horizontally within radius - margin of the centre,
vertically from the surface (D = 0) to depth - margin. It is convex, so a straight leg between
two allowed points stays allowed. A stick command toward the net fades to zero over ``fade_m``
before the boundary of the allowed region (Cage.fade).
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
import yaml

from rov_msgs_py.paths import packaged_config

DEFAULT_SITE_FILE = packaged_config('site.yaml')
#: rounding slack (m) of contains(): a clamped point is inside
TOLERANCE_M = 1e-9


@dataclass(frozen=True)
class Cage:
    centre_n: float = 0.0
    centre_e: float = 0.0
    radius_m: float = 25.0
    depth_m: float = 20.0
    margin_m: float = 2.0
    fade_m: float = 1.0

    def __post_init__(self):
        vals = [getattr(self, k) for k in self.__dataclass_fields__]
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f'cage values must be finite: {vals}')
        if not (0.0 <= self.margin_m < self.radius_m and self.margin_m < self.depth_m):
            raise ValueError('cage margin must be >= 0 and below the radius and the depth')
        if not 0.0 <= self.fade_m <= self.radius_m - self.margin_m:
            raise ValueError('cage fade_m must be >= 0 and at most radius - margin')

    @property
    def inner_radius_m(self) -> float:
        return self.radius_m - self.margin_m

    @property
    def max_depth_m(self) -> float:
        return self.depth_m - self.margin_m

    def _r(self, p):
        return math.hypot(float(p[0]) - self.centre_n, float(p[1]) - self.centre_e)

    def excursion(self, point) -> float:
        """How far (m) point [N, E, D, ...] lies outside the allowed region (0 inside):
        the larger of the horizontal and the vertical excess."""
        p = np.asarray(point, dtype=float).reshape(-1)
        return max(self._r(p) - self.inner_radius_m, p[2] - self.max_depth_m, -p[2], 0.0)

    def contains(self, point) -> bool:
        """point [N, E, D, ...] (extra entries such as the yaw ignored) is allowed."""
        p = np.asarray(point, dtype=float).reshape(-1)
        return bool(np.all(np.isfinite(p[:3]))) and self.excursion(p) <= TOLERANCE_M

    def reason(self, point, what: str = 'setpoint') -> Optional[str]:
        """None if allowed, else one line saying why ``what`` is refused."""
        p = np.asarray(point, dtype=float).reshape(-1)
        if not np.all(np.isfinite(p[:3])):
            return f'{what} is not finite'
        r = self._r(p)
        if r > self.inner_radius_m + TOLERANCE_M:
            return (
                f'{what} [{p[0]:.2f}, {p[1]:.2f}] N-E is {r:.2f} m from the cage centre '
                f'[{self.centre_n:g}, {self.centre_e:g}], beyond {self.inner_radius_m:g} m '
                f'(radius {self.radius_m:g} - margin {self.margin_m:g})'
            )
        if p[2] > self.max_depth_m + TOLERANCE_M:
            return (
                f'{what} depth {p[2]:.2f} m is below {self.max_depth_m:g} m (cage depth '
                f'{self.depth_m:g} - margin {self.margin_m:g})'
            )
        if p[2] < -TOLERANCE_M:
            return f'{what} depth {p[2]:.2f} m is above the surface'
        return None

    def path_reason(self, points, what: str = 'path') -> Optional[str]:
        """The reason of the first point outside (the region is convex: the legs between
        allowed points are allowed), or None."""
        for k, p in enumerate(np.asarray(points, dtype=float).reshape(-1, 3)):
            why = self.reason(p, f'{what} waypoint {k}')
            if why:
                return why
        return None

    def clamp(self, point) -> np.ndarray:
        """point [N, E, D, ...] projected into the allowed region: radially onto radius - margin
        and D into [0, depth - margin]; the other entries kept."""
        p = np.array(point, dtype=float).reshape(-1)
        dn, de = p[0] - self.centre_n, p[1] - self.centre_e
        r = math.hypot(dn, de)
        if r > self.inner_radius_m:
            k = self.inner_radius_m / r
            p[0], p[1] = self.centre_n + dn * k, self.centre_e + de * k
        p[2] = min(max(p[2], 0.0), self.max_depth_m)
        return p

    def fade(self, point, v_ned) -> np.ndarray:
        """A commanded velocity or force v_ned [N, E, D] at point: its outward radial part
        scaled by the distance to radius - margin over fade_m (zero on and beyond it), its
        downward part the same towards depth - margin; inward and tangential parts kept."""
        v = np.array(v_ned, dtype=float).reshape(-1)
        p = np.asarray(point, dtype=float).reshape(-1)
        dn, de = p[0] - self.centre_n, p[1] - self.centre_e
        r = math.hypot(dn, de)
        if r > 1e-9:
            u = np.array([dn / r, de / r])
            out = float(v[:2] @ u)
            if out > 0.0:
                v[:2] -= (1.0 - _ramp(self.inner_radius_m - r, self.fade_m)) * out * u
        if v[2] > 0.0:
            v[2] *= _ramp(self.max_depth_m - p[2], self.fade_m)
        return v


def _ramp(distance, width):
    if width <= 0.0:
        return 1.0 if distance > 0.0 else 0.0
    return min(max(distance / width, 0.0), 1.0)


@dataclass(frozen=True)
class Site:
    cage: Cage
    path: str = ''


def load_site(path: str = '') -> Site:
    """The site file (default: the packaged config/site.yaml). Raises ValueError on a bad
    file."""
    path = path or DEFAULT_SITE_FILE
    with open(path, encoding='utf-8') as f:
        d = yaml.safe_load(f) or {}
    c = d.get('cage')
    if not isinstance(c, dict):
        raise ValueError(f'{path}: no cage section')
    known = set(Cage.__dataclass_fields__)
    extra = set(c) - known
    if extra:
        raise ValueError(f'{path}: unknown cage keys {sorted(extra)}')
    try:
        cage = Cage(**{k: float(v) for k, v in c.items()})
    except (TypeError, ValueError) as e:
        raise ValueError(f'{path}: {e}') from None
    return Site(cage, path)
