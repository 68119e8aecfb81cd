"""Survey patterns (pure): each turns a plan of the area into the waypoint list that
plan.path_plan follows, as a ``Survey`` (waypoints, speed, heading). ``PATTERNS`` names them.

The net sector (``net_sector``): the cage net parameterised by azimuth (from the cage centre,
from North, clockwise) and depth; a sector azimuth a0 .. a1 x depth z0 .. z1 is covered by a
boustrophedon of rows by depth, each row one traverse along the net at constant depth, the next
row in the other direction. Its rows feed the ``net_follow`` mode (net_follow.NetFollower, which
holds the distance to the net it measures); ``NetSector.waypoints(radius)`` is the same plan on
a nominal cylinder (plots, coverage planning).
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass(frozen=True)
class Survey:
    """waypoints: N x 3 [N, E, D]; speed (m/s); heading: plan.path_plan's heading mode and
    heading_value."""

    waypoints: np.ndarray
    speed: float
    heading: str = 'fixed'
    heading_value: Optional[object] = None
    pattern: str = ''


def _positive(name, v):
    v = float(v)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f'{name} must be positive and finite, got {v}')
    return v


def lawnmower(
    origin,
    length: float,
    width: float,
    heading_deg: float,
    spacing: float,
    depth: float,
    speed: float,
    heading: str = 'fixed',
) -> Survey:
    """Boustrophedon lines over a rectangle: the first line starts at ``origin`` (N, E) and runs
    ``length`` m along ``heading_deg`` (from North, clockwise); the next ones are ``spacing`` m
    apart to starboard, alternating direction, over ``width`` m (floor(width / spacing) + 1
    lines), all at ``depth``. heading: 'fixed' (the survey heading on every line, the vehicle
    crabs on the way back) or 'path' (along each leg)."""
    length = _positive('length', length)
    spacing = _positive('spacing', spacing)
    speed = _positive('speed', speed)
    width, depth = float(width), float(depth)
    if not (math.isfinite(width) and width >= 0.0 and math.isfinite(depth)):
        raise ValueError('width must be >= 0 and depth finite')
    o = np.asarray(origin, dtype=float).reshape(-1)[:2]
    chi = math.radians(float(heading_deg))
    along = np.array([math.cos(chi), math.sin(chi)])
    right = np.array([-math.sin(chi), math.cos(chi)])
    n = int(math.floor(width / spacing + 1e-9)) + 1
    wp = []
    for i in range(n):
        a = o + i * spacing * right
        b = a + length * along
        ends = (a, b) if i % 2 == 0 else (b, a)
        wp += [[e[0], e[1], depth] for e in ends]
    return Survey(np.array(wp), speed, heading, chi if heading == 'fixed' else None, 'lawnmower')


def transects(lines, depth: float, speed: float, heading: str = 'path') -> Survey:
    """Transects ((N1, E1), (N2, E2)) in the given order, each from its first end to its
    second, at ``depth``."""
    speed = _positive('speed', speed)
    wp = []
    for ln in lines:
        a, b = (np.asarray(x, dtype=float).reshape(-1)[:2] for x in ln)
        wp += [[a[0], a[1], float(depth)], [b[0], b[1], float(depth)]]
    if not wp:
        raise ValueError('transects need at least one line')
    w = np.array(wp)
    value = None
    if heading == 'fixed':
        d = w[1] - w[0]
        value = math.atan2(d[1], d[0])
    return Survey(w, speed, heading, value, 'transects')


@dataclass(frozen=True)
class NetRow:
    """One row of a net-sector survey: a traverse at depth_m from az_start_rad to az_end_rad
    (azimuth from the cage centre, from North, clockwise), direction 'right' (increasing
    azimuth: to starboard of a vehicle facing the net from inside) or 'left'."""

    depth_m: float
    az_start_rad: float
    az_end_rad: float
    direction: str


@dataclass(frozen=True)
class NetSector:
    rows: tuple
    centre: tuple
    distance_m: float
    speed: float
    az_start_deg: float
    az_end_deg: float
    depth_top_m: float
    depth_bottom_m: float
    pattern: str = 'net-sector'

    def waypoints(self, radius_m: float, step_deg: float = 2.0) -> np.ndarray:
        """The rows on a nominal cylinder of radius_m, distance_m inside it: N x 3 [N, E, D]
        (each row sampled every step_deg, the depth change between rows a vertical leg)."""
        r = float(radius_m) - self.distance_m
        out = []
        for row in self.rows:
            span = row.az_end_rad - row.az_start_rad
            k = max(int(math.ceil(abs(math.degrees(span)) / step_deg)), 1)
            for a in np.linspace(row.az_start_rad, row.az_end_rad, k + 1):
                out.append(
                    [
                        self.centre[0] + r * math.cos(a),
                        self.centre[1] + r * math.sin(a),
                        row.depth_m,
                    ]
                )
        return np.array(out)


def net_sector(
    centre,
    az_start_deg: float,
    az_end_deg: float,
    depth_top_m: float,
    depth_bottom_m: float,
    row_spacing_m: float,
    distance_m: float = 1.5,
    speed: float = 0.2,
) -> NetSector:
    """A boustrophedon over the net sector az_start_deg .. az_end_deg (the first row runs that
    way; the span is the signed difference, below 180 deg) x depth_top_m .. depth_bottom_m:
    n = ceil(height / row_spacing_m) rows (one if the height is 0), at the centres of n equal
    depth bands from the top, alternating direction."""
    spacing = _positive('row_spacing_m', row_spacing_m)
    speed = _positive('speed', speed)
    distance = _positive('distance_m', distance_m)
    a0, a1 = float(az_start_deg), float(az_end_deg)
    z0, z1 = float(depth_top_m), float(depth_bottom_m)
    if not all(map(math.isfinite, (a0, a1, z0, z1))):
        raise ValueError('net sector azimuths and depths must be finite')
    if a0 == a1 or abs(a1 - a0) >= 180.0:
        raise ValueError(f'net sector span {a1 - a0:g} deg must be nonzero and below 180')
    if not 0.0 <= z0 <= z1:
        raise ValueError(f'net sector depths need 0 <= top <= bottom, got {z0:g} .. {z1:g}')
    h = z1 - z0
    n = max(int(math.ceil(h / spacing - 1e-9)), 1)
    first = 'right' if a1 > a0 else 'left'
    other = 'left' if first == 'right' else 'right'
    ra0, ra1 = math.radians(a0), math.radians(a1)
    rows = []
    for k in range(n):
        z = z0 + (k + 0.5) * h / n
        rows.append(NetRow(z, ra0, ra1, first) if k % 2 == 0 else NetRow(z, ra1, ra0, other))
    c = np.asarray(centre, dtype=float).reshape(-1)[:2]
    return NetSector(tuple(rows), (float(c[0]), float(c[1])), distance, speed, a0, a1, z0, z1)


#: pattern name -> generator (keyword arguments as above)
PATTERNS = {
    'lawnmower': lawnmower,
    'transects': transects,
}
