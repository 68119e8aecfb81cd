"""The net cage of the simulator (pure: numpy only, no ROS): its shape, its deformation by the
current, ray-net intersection (the forward DVL's beams), distance, azimuth / depth and contact.

The cage (the site file's ``cage``: centre (N, E), radius R, depth H of the weight ring) is a
vertical cylinder hanging from a floating collar at the surface (D = 0) down to a weight ring at
depth H, closed below by a bottom: ``flat`` (a disc at D = H) or ``cone`` (a cone from the ring
to a tip ``cone_depth_m`` below it, on the ring's axis). The bottom shape and the deformation are
sim-only (config/net.yaml): the controller never reads them.

Deformation model (documented in docs/net.md; the controller does not know it)
-----------------------------------------------------------------------------
The current (horizontal velocity U in NED, speed |U|, direction u = U / |U|) pushes the weight
ring downstream; the collar stays. The net between them stays straight, so each horizontal
cross-section is still a circle of radius R, its centre displaced downstream by

    delta(D) = k * clip(D, 0, H),       k = tan(lean) = min((|U| / U_ref)^2, tan(lean_max))

(a drag-over-weight balance: the lean grows with the square of the speed; ``lean_ref_speed_m_s``
U_ref is the speed at which the net leans 45 deg, ``max_lean_deg`` caps it). So the displacement
grows with the speed and linearly with the depth, from 0 at the collar to k H at the ring; the
bottom moves with the ring (delta(H) below it). ``deformation: false`` keeps the net undeformed
whatever the current. The wall is then an oblique circular cylinder, which makes ray
intersection exact (a quadratic, as for the cone).

Conventions: positions in map_ned [N, E, D]; azimuth from the cage centre, 0 = north, clockwise
positive, in [-pi, pi). Distances in metres, positive inside the cage.
"""

import math
from dataclasses import dataclass, replace
from typing import Optional, Tuple

import yaml

from rov_msgs_py.paths import find_config

BOTTOMS = ('flat', 'cone')
#: smallest ray parameter counted as a hit (m): a ray starting on the net does not hit itself
RAY_EPS = 1e-9


def _wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class NetConfig:
    """The sim-only part of the net (config/net.yaml): bottom shape and deformation."""

    bottom: str = 'flat'
    cone_depth_m: float = 0.0
    deformation: bool = True
    lean_ref_speed_m_s: float = 0.7
    max_lean_deg: float = 30.0

    def __post_init__(self):
        if self.bottom not in BOTTOMS:
            raise ValueError(f'net bottom must be one of {list(BOTTOMS)}, got "{self.bottom}"')
        if not (math.isfinite(self.cone_depth_m) and self.cone_depth_m >= 0.0):
            raise ValueError('net cone_depth_m must be finite and >= 0')
        if self.bottom == 'cone' and self.cone_depth_m <= 0.0:
            raise ValueError('a cone bottom needs cone_depth_m > 0')
        if not (math.isfinite(self.lean_ref_speed_m_s) and self.lean_ref_speed_m_s > 0.0):
            raise ValueError('net lean_ref_speed_m_s must be > 0')
        if not 0.0 <= self.max_lean_deg < 80.0:
            raise ValueError('net max_lean_deg must be in [0, 80)')


def load_net_config(path: str = '') -> NetConfig:
    """config/net.yaml of rov_sim (or ``path``). ValueError on a bad file."""
    path = path or find_config('rov_sim', 'net.yaml')
    with open(path, encoding='utf-8') as f:
        d = (yaml.safe_load(f) or {}).get('net', {})
    known = set(NetConfig.__dataclass_fields__)
    extra = set(d) - known
    if extra:
        raise ValueError(f'{path}: unknown net keys {sorted(extra)}')
    try:
        return NetConfig(**d)
    except (TypeError, ValueError) as e:
        raise ValueError(f'{path}: {e}') from None


@dataclass(frozen=True)
class NetCage:
    """The net: centre (N, E), radius R, ring depth H, bottom, and the deformation model."""

    centre_n: float = 0.0
    centre_e: float = 0.0
    radius_m: float = 25.0
    depth_m: float = 20.0
    config: NetConfig = NetConfig()

    def __post_init__(self):
        v = (self.centre_n, self.centre_e, self.radius_m, self.depth_m)
        if not all(math.isfinite(float(x)) for x in v):
            raise ValueError(f'net cage values must be finite: {v}')
        if self.radius_m <= 0.0 or self.depth_m <= 0.0:
            raise ValueError('net cage radius and depth must be > 0')

    @classmethod
    def from_site(cls, cage, config: Optional[NetConfig] = None) -> 'NetCage':
        """From rov_msgs_py.site.Cage (the geofence's cage) and the sim's NetConfig."""
        return cls(
            float(cage.centre_n),
            float(cage.centre_e),
            float(cage.radius_m),
            float(cage.depth_m),
            config if config is not None else NetConfig(),
        )

    def with_config(self, **kw) -> 'NetCage':
        return replace(self, config=replace(self.config, **kw))

    # ------------------------------------------------------------------ deformation
    def lean(self, current_ne) -> Tuple[float, float, float]:
        """(k = tan(lean), u_n, u_e): the slope of the displacement with depth and the unit
        downstream direction (k = 0 and (0, 0) with no current or no deformation)."""
        if current_ne is None or not self.config.deformation:
            return 0.0, 0.0, 0.0
        un, ue = float(current_ne[0]), float(current_ne[1])
        speed = math.hypot(un, ue)
        if speed <= 0.0:
            return 0.0, 0.0, 0.0
        k = min(
            (speed / self.config.lean_ref_speed_m_s) ** 2,
            math.tan(math.radians(self.config.max_lean_deg)),
        )
        return k, un / speed, ue / speed

    def displacement(self, depth_m: float, current_ne) -> Tuple[float, float]:
        """The (N, E) displacement (m) of the net's cross-section at depth_m."""
        k, un, ue = self.lean(current_ne)
        d = k * min(max(float(depth_m), 0.0), self.depth_m)
        return d * un, d * ue

    @property
    def bottom_depth_m(self) -> float:
        """The deepest point of the net (the cone's tip, or the flat bottom)."""
        return self.depth_m + (self.config.cone_depth_m if self.config.bottom == 'cone' else 0.0)

    def section_radius(self, depth_m: float) -> float:
        """The radius of the net's horizontal cross-section at depth_m (R on the wall, shrinking
        linearly to 0 at the cone's tip; 0 below the bottom)."""
        z = float(depth_m)
        if z <= self.depth_m:
            return self.radius_m
        if self.config.bottom == 'cone' and z < self.bottom_depth_m:
            return self.radius_m * (self.bottom_depth_m - z) / self.config.cone_depth_m
        return 0.0

    def radius_at(self, azimuth_rad: float, depth_m: float, current_ne=None) -> float:
        """The deformed net's horizontal distance from the (undeformed) cage centre at an azimuth
        and depth: the ray from the centre at that azimuth meets the displaced circle at
        r = delta cos(phi) + sqrt(rho^2 - delta^2 sin^2(phi)) (phi: azimuth - downstream
        direction, rho the section radius). nan where the section does not contain the centre's
        vertical (a displacement larger than the section's radius)."""
        dn, de = self.displacement(min(depth_m, self.depth_m), current_ne)
        rho = self.section_radius(depth_m)
        cn, sn = math.cos(azimuth_rad), math.sin(azimuth_rad)
        proj = dn * cn + de * sn  # delta cos(phi)
        perp2 = (dn * dn + de * de) - proj * proj  # delta^2 sin^2(phi)
        disc = rho * rho - perp2
        if disc < 0.0:
            return math.nan
        return proj + math.sqrt(disc)

    # ------------------------------------------------------------------ geometry
    def azimuth_depth(self, pos_ned) -> Tuple[float, float]:
        """(azimuth from the cage centre, 0 = north, clockwise, in [-pi, pi); depth)."""
        return (
            _wrap(math.atan2(float(pos_ned[1]) - self.centre_e, float(pos_ned[0]) - self.centre_n)),
            float(pos_ned[2]),
        )

    def distance(self, pos_ned, current_ne=None) -> float:
        """Distance (m) from a point to the net surface, positive inside the cage.

        Wall (0 <= D <= H): the horizontal gap g = R - |h| to the displaced circle (h from the
        section's centre), divided by sqrt(1 + (k cos(angle of h to the current))^2), the slope
        of the leaning wall: exact where the wall is locally plane, first order in g otherwise.
        Bottom: the flat disc's D gap, or the exact distance to the cone's generator in the
        meridional plane. The smaller of the two inside; negative outside."""
        n, e, z = float(pos_ned[0]), float(pos_ned[1]), float(pos_ned[2])
        k, un, ue = self.lean(current_ne)
        R, H = self.radius_m, self.depth_m
        zw = min(max(z, 0.0), H)
        hn, he = n - self.centre_n - k * zw * un, e - self.centre_e - k * zw * ue
        rho = math.hypot(hn, he)
        cosa = (hn * un + he * ue) / rho if rho > 0.0 else 0.0
        d_wall = (R - rho) / math.sqrt(1.0 + (k * cosa) ** 2)
        # the bottom, in the meridional plane of the ring's axis
        bn, be = n - self.centre_n - k * H * un, e - self.centre_e - k * H * ue
        rb = math.hypot(bn, be)
        if z > H:  # below the ring: only the bottom bounds the cage
            if self.config.bottom == 'cone':
                return self._cone_distance(rb, z)
            return -(z - H) if rb <= R else -math.hypot(z - H, rb - R)
        if rho > R:  # outside the wall
            return d_wall
        # inside the wall: the nearer of the wall and the bottom (unsigned above the ring)
        if self.config.bottom == 'cone':
            d_bot = abs(self._cone_distance(rb, z))
        else:
            d_bot = H - z if rb <= R else math.hypot(H - z, rb - R)
        return min(d_wall, d_bot)

    def _cone_distance(self, rb: float, z: float) -> float:
        """Signed distance in the meridional plane from (rb, z) to the cone's generator from
        (R, H) to (0, H + hc): positive above it (inside)."""
        R, H, hc = self.radius_m, self.depth_m, self.config.cone_depth_m
        ax, az = R, H
        bx, bz = 0.0, H + hc
        vx, vz = bx - ax, bz - az
        t = ((rb - ax) * vx + (z - az) * vz) / (vx * vx + vz * vz)
        t = min(max(t, 0.0), 1.0)
        d = math.hypot(rb - (ax + t * vx), z - (az + t * vz))
        inside = rb <= R and z < H + hc * (1.0 - rb / R)
        return d if inside else -d

    def contact(self, pos_ned, current_ne=None, clearance_m: float = 0.0) -> bool:
        """The point is closer to the net than clearance_m (or outside it)."""
        return self.distance(pos_ned, current_ne) < clearance_m

    def ray(self, origin_ned, dir_ned, current_ne=None, max_range: float = math.inf) -> float:
        """Range (m) along the unit ray from origin_ned in direction dir_ned to the first net
        surface (wall, bottom), math.inf if none within max_range. The water surface is not a
        target."""
        o = [float(x) for x in origin_ned[:3]]
        d = [float(x) for x in dir_ned[:3]]
        k, un, ue = self.lean(current_ne)
        R, H = self.radius_m, self.depth_m
        best = math.inf
        # wall: h(s) = h0 + s w, |h|^2 = R^2, 0 <= D(s) <= H (delta linear in D on the wall)
        h0 = (o[0] - self.centre_n - k * o[2] * un, o[1] - self.centre_e - k * o[2] * ue)
        w = (d[0] - k * d[2] * un, d[1] - k * d[2] * ue)
        for s in _roots(
            w[0] * w[0] + w[1] * w[1],
            2.0 * (h0[0] * w[0] + h0[1] * w[1]),
            h0[0] * h0[0] + h0[1] * h0[1] - R * R,
        ):
            if RAY_EPS < s < best and 0.0 <= o[2] + s * d[2] <= H:
                best = s
        # the bottom, displaced with the ring
        an, ae = self.centre_n + k * H * un, self.centre_e + k * H * ue
        qn, qe = o[0] - an, o[1] - ae
        if self.config.bottom == 'flat':
            if d[2] != 0.0:
                s = (H - o[2]) / d[2]
                if RAY_EPS < s < best and math.hypot(qn + s * d[0], qe + s * d[1]) <= R:
                    best = s
        else:
            hc = self.config.cone_depth_m
            m2 = (R / hc) ** 2
            za = H + hc
            ez = za - o[2]
            for s in _roots(
                d[0] * d[0] + d[1] * d[1] - m2 * d[2] * d[2],
                2.0 * (qn * d[0] + qe * d[1] + m2 * ez * d[2]),
                qn * qn + qe * qe - m2 * ez * ez,
            ):
                if RAY_EPS < s < best and H <= o[2] + s * d[2] <= za:
                    best = s
        return best if best <= max_range else math.inf

    def normal(self, point_ned, current_ne=None) -> Tuple[float, float, float]:
        """The unit normal of the wall at a point on (or near) it, pointing out of the cage
        (the gradient of |h| - R): the incidence angle of a beam is measured against it."""
        n, e, z = float(point_ned[0]), float(point_ned[1]), float(point_ned[2])
        k, un, ue = self.lean(current_ne)
        R, H = self.radius_m, self.depth_m
        if z > H + 1e-9:  # the bottom
            if self.config.bottom == 'flat':
                return (0.0, 0.0, 1.0)
            bn, be = n - self.centre_n - k * H * un, e - self.centre_e - k * H * ue
            rb = math.hypot(bn, be) or 1.0
            hc = self.config.cone_depth_m
            g = (bn / rb * hc, be / rb * hc, R)  # outward and down on the cone
            ng = math.sqrt(g[0] ** 2 + g[1] ** 2 + g[2] ** 2)
            return (g[0] / ng, g[1] / ng, g[2] / ng)
        zw = min(max(z, 0.0), H)
        hn, he = n - self.centre_n - k * zw * un, e - self.centre_e - k * zw * ue
        rho = math.hypot(hn, he) or 1.0
        gn, ge = hn / rho, he / rho
        gz = -k * (gn * un + ge * ue)
        ng = math.sqrt(1.0 + gz * gz)
        return (gn / ng, ge / ng, gz / ng)


def _roots(a: float, b: float, c: float):
    """Real roots of a s^2 + b s + c (a ~ 0: the linear root)."""
    if abs(a) < 1e-14:
        return (-c / b,) if abs(b) > 1e-14 else ()
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return ()
    sq = math.sqrt(disc)
    # numerically stable pair
    q = -0.5 * (b + math.copysign(sq, b))
    r1 = q / a
    r2 = c / q if q != 0.0 else r1
    return (r1, r2)


def load_net(site_path: str = '', net_path: str = '') -> NetCage:
    """The net of the site file's cage with the sim's net.yaml."""
    from rov_msgs_py.site import load_site

    return NetCage.from_site(load_site(site_path).cage, load_net_config(net_path))
