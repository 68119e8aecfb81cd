"""Survey patterns (pure): each turns a plan of the area into the waypoint list that
plan.path_plan follows, as a ``Survey`` (waypoints, speed, heading). ``PATTERNS`` names them; a
net-sector pattern (azimuth and depth bands over the cage net) is the next entry.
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


#: pattern name -> generator (keyword arguments as above)
PATTERNS = {
    'lawnmower': lawnmower,
    'transects': transects,
}
