"""Go-to and path references (pure): a plan is a list of segments, each giving the reference
(eta_d, eta_d_dot, eta_d_ddot) in NED at a time, continuous in position and velocity across the
segments and at rest at the end.

Path following is an along-path reference: the path is parametrised by arc length and the speed
is assigned along it (the maneuvering problem of Skjetne, Fossen and Kokotovic, Automatica
40(3), 2004), here leg by leg from rest to rest with profile.RestToRest; the fully actuated DP
law tracks it as a trajectory, so the reference itself never leaves the path, corners included
(the vehicle stops at each waypoint and turns there when the heading follows the path).

The reference is given to the law directly rather than through the reference model of eq. 43:
eq. 43 lags a moving input by 3 / omega (15 s at 0.2 rad/s), which would cut the corners of a
path and let the speed limits depend on omega. The plan's own profile already bounds speed and
acceleration; at its end the supervisor hands over to eq. 43 at rest on the goal.
"""

import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from rov_dp_controller.guidance.profile import MIN_BRAKE_S, CosineBrake, RestToRest
from rov_msgs_py.kinematics import wrap_angle

#: below this (m/s, rad/s) a starting reference counts as at rest (no braking segment)
REST_SPEED = 1e-6
#: a leg shorter than this horizontally (m) has no bearing: a heading along it keeps the last
MIN_BEARING_LEG_M = 0.01
#: facing a point closer than this (m) keeps the heading instead
MIN_FACE_DISTANCE_M = 0.5
HEADINGS = ('path', 'fixed', 'point')


@dataclass(frozen=True)
class Limits:
    """Speed and acceleration limits of a reference: speed along a leg (3-D, m/s), its
    acceleration (m/s^2), the vertical speed (m/s; a steep leg is slowed to it), the yaw rate
    (rad/s) and yaw acceleration (rad/s^2)."""

    speed: float = 0.3
    accel: float = 0.1
    vertical_speed: float = 0.2
    yaw_rate: float = math.radians(10.0)
    yaw_accel: float = math.radians(5.0)

    def check(self):
        for k in ('speed', 'accel', 'vertical_speed', 'yaw_rate', 'yaw_accel'):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'{k} must be positive and finite, got {v}')
        return self


def _zero():
    return np.zeros(4)


class Segment:
    """duration (s), leg (index of the leg it belongs to), p0 / p1 (3-D ends of that leg),
    at(tau) -> (eta, eta_dot, eta_ddot) with the yaw unwrapped."""

    duration = 0.0

    def at(self, tau: float):
        raise NotImplementedError


class Brake(Segment):
    """A moving reference (eta0, eta_dot0) to rest: translation along its velocity and yaw, each
    on a cosine brake within the acceleration limits."""

    def __init__(self, eta0, eta_dot0, limits: Limits):
        self.eta0 = np.asarray(eta0, dtype=float).copy()
        v = np.asarray(eta_dot0, dtype=float)
        speed = float(np.linalg.norm(v[:3]))
        self.dir = v[:3] / speed if speed > 0.0 else np.zeros(3)
        self.lin = CosineBrake(speed, limits.accel, MIN_BRAKE_S)
        self.yaw = CosineBrake(float(v[3]), limits.yaw_accel, MIN_BRAKE_S)
        self.duration = max(self.lin.duration, self.yaw.duration)
        self.end = self.at(self.duration)[0]

    def at(self, tau):
        s, v, a = self.lin.at(tau)
        y, r, ra = self.yaw.at(tau)
        eta = self.eta0.copy()
        eta[:3] += s * self.dir
        eta[3] += y
        return eta, np.r_[v * self.dir, r], np.r_[a * self.dir, ra]


class Turn(Segment):
    """Turn in place at p from psi0 by dpsi (rad, signed)."""

    def __init__(self, p, psi0, dpsi, limits: Limits):
        self.p = np.asarray(p, dtype=float)[:3].copy()
        self.psi0, self.sign = float(psi0), 1.0 if dpsi >= 0.0 else -1.0
        self.prof = RestToRest(abs(dpsi), limits.yaw_rate, limits.yaw_accel)
        self.duration = self.prof.duration

    def at(self, tau):
        s, v, a = self.prof.at(tau)
        return (
            np.r_[self.p, self.psi0 + self.sign * s],
            np.r_[0.0, 0.0, 0.0, self.sign * v],
            np.r_[0.0, 0.0, 0.0, self.sign * a],
        )


class Move(Segment):
    """A straight leg p0 -> p1 from rest to rest. Yaw: held at psi0 (``dpsi`` None and no
    ``face``), turned by dpsi along its own profile in parallel (go-to), or facing the point
    ``face`` (N, E) all along (its rate and acceleration from the motion)."""

    def __init__(self, p0, p1, psi0, speed, limits: Limits, dpsi=None, face=None):
        self.p0 = np.asarray(p0, dtype=float)[:3].copy()
        self.p1 = np.asarray(p1, dtype=float)[:3].copy()
        d = self.p1 - self.p0
        L = float(np.linalg.norm(d))
        self.dir = d / L if L > 0.0 else np.zeros(3)
        v = float(speed)
        if abs(d[2]) > 0.0:  # a steep leg: the vertical speed limit
            v = min(v, limits.vertical_speed * L / abs(d[2]))
        self.prof = RestToRest(L, v, limits.accel)
        self.psi0 = float(psi0)
        self.yaw = None
        if dpsi is not None:
            yaw = RestToRest(abs(dpsi), limits.yaw_rate, limits.yaw_accel)
            self.yaw = (yaw, math.copysign(1.0, dpsi))
        self.face = None if face is None else np.asarray(face, dtype=float)[:2].copy()
        self.duration = max(self.prof.duration, self.yaw[0].duration if self.yaw else 0.0)

    def at(self, tau):
        s, v, a = self.prof.at(tau)
        p = self.p0 + s * self.dir
        pv, pa = v * self.dir, a * self.dir
        if self.face is not None:
            y, r, ra = face_heading(p, pv, pa, self.face, self.psi0)
        elif self.yaw is not None:
            prof, sign = self.yaw
            y, r, ra = prof.at(tau)
            y, r, ra = self.psi0 + sign * y, sign * r, sign * ra
        else:
            y, r, ra = self.psi0, 0.0, 0.0
        return np.r_[p, y], np.r_[pv, r], np.r_[pa, ra]


def face_heading(p, v, a, point, psi_ref):
    """Heading towards ``point`` (N, E) from p with its rate and acceleration from the velocity
    v and acceleration a (NED), unwrapped near psi_ref; too close: psi_ref, at rest."""
    dx, dy = point[0] - p[0], point[1] - p[1]
    r2 = dx * dx + dy * dy
    if r2 < MIN_FACE_DISTANCE_M**2:
        return psi_ref, 0.0, 0.0
    psi = psi_ref + wrap_angle(math.atan2(dy, dx) - psi_ref)
    dxd, dyd, dxdd, dydd = -v[0], -v[1], -a[0], -a[1]
    num = dx * dyd - dy * dxd
    rate = num / r2
    acc = ((dx * dydd - dy * dxdd) * r2 - num * 2.0 * (dx * dxd + dy * dyd)) / (r2 * r2)
    return psi, rate, acc


class Plan:
    """Segments in order; ``at(t)`` (t from the start, s) -> the wrapped reference; the goal
    eta at the end; ``progress(t, eta)`` for dp/state. ``waypoints``: the legs' ends (N x 3)."""

    def __init__(self, segments: List[Segment], waypoints, kind: str):
        self.segments = [s for s in segments if s.duration > 0.0] or segments[-1:]
        self.waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 3)
        self.kind = kind
        self.starts = np.cumsum([0.0] + [s.duration for s in self.segments[:-1]])
        self.duration = float(self.starts[-1] + self.segments[-1].duration)
        eta, _v, _a = self.segments[-1].at(self.segments[-1].duration)
        self.goal = eta.copy()
        self.goal[3] = wrap_angle(self.goal[3])

    def _segment(self, t):
        i = int(np.searchsorted(self.starts, t, side='right')) - 1
        i = min(max(i, 0), len(self.segments) - 1)
        return self.segments[i], t - self.starts[i]

    def done(self, t: float) -> bool:
        return t >= self.duration

    def at(self, t: float):
        """(eta_d, eta_d_dot, eta_d_ddot) at plan time t; after the end: the goal at rest."""
        if t >= self.duration:
            return self.goal.copy(), _zero(), _zero()
        seg, tau = self._segment(t)
        eta, v, a = seg.at(tau)
        eta = np.array(eta, dtype=float)
        eta[3] = wrap_angle(eta[3])
        return eta, np.asarray(v, dtype=float), np.asarray(a, dtype=float)

    def progress(self, t: float, eta) -> dict:
        """leg (0-based: leg k ends at waypoint k), legs, along- and cross-track (m) of the
        position eta on that leg (cross-track positive to starboard of the leg direction;
        a vertical leg: the horizontal distance from it), and the time to go (s)."""
        seg, _tau = self._segment(min(t, self.duration))
        leg = seg.leg
        p0, p1 = seg.p0, seg.p1
        d = p1 - p0
        L = float(np.linalg.norm(d))
        e = np.asarray(eta, dtype=float)[:3] - p0
        along = float(e @ d / L) if L > 0.0 else 0.0
        h = math.hypot(d[0], d[1])
        if h > MIN_BEARING_LEG_M:
            cross = float((-e[0] * d[1] + e[1] * d[0]) / h)
        else:
            cross = math.hypot(e[0], e[1])
        return {
            'leg': int(leg),
            'legs': int(len(self.waypoints)),
            'leg_length_m': L,
            'along_track_m': along,
            'cross_track_m': cross,
            'time_to_go_s': max(self.duration - t, 0.0),
        }


def _start(eta0, eta_dot0, limits: Limits):
    """Segments to bring the starting reference to rest and where it stops."""
    eta0 = np.asarray(eta0, dtype=float).reshape(4).copy()
    v0 = np.zeros(4) if eta_dot0 is None else np.asarray(eta_dot0, dtype=float).reshape(4)
    if np.max(np.abs(v0)) <= REST_SPEED:
        return [], eta0
    b = Brake(eta0, v0, limits)
    return [b], b.end.copy()


def _tag(segs, leg, p0, p1):
    for s in segs:
        s.leg, s.p0, s.p1 = leg, np.asarray(p0, float)[:3].copy(), np.asarray(p1, float)[:3].copy()
    return segs


def goto_plan(eta0, eta_dot0, goal, limits: Optional[Limits] = None) -> Plan:
    """From the reference (eta0, eta_dot0) (braked first if moving) straight to goal
    [N, E, D, psi] within the limits, yaw along the shortest turn in parallel, at rest there."""
    lim = (limits or Limits()).check()
    goal = np.asarray(goal, dtype=float).reshape(4)
    segs, s = _start(eta0, eta_dot0, lim)
    dpsi = wrap_angle(goal[3] - s[3])
    mv = Move(s[:3], goal[:3], s[3], lim.speed, lim, dpsi=dpsi)
    return Plan(_tag(segs + [mv], 0, s[:3], goal[:3]), [goal[:3]], 'goto')


def path_plan(
    eta0,
    eta_dot0,
    waypoints,
    speed: float,
    heading: str = 'path',
    heading_value=None,
    limits: Optional[Limits] = None,
    kind: str = 'path',
) -> Plan:
    """Waypoints (N x 3, [N, E, D]) leg by leg at ``speed`` (m/s; acceleration, vertical speed
    and yaw limits from ``limits``) from the reference (eta0, eta_dot0), braked first if moving.
    heading: 'path' (along each leg, turned in place at the waypoints), 'fixed' (heading_value,
    rad, turned to at the start) or 'point' (facing heading_value = (N, E) all along)."""
    if heading not in HEADINGS:
        raise ValueError(f'heading must be one of {HEADINGS}, got {heading!r}')
    lim = Limits(**{**(limits or Limits()).__dict__, 'speed': float(speed)}).check()
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) == 0 or not np.all(np.isfinite(wp)):
        raise ValueError('waypoints must be a non-empty, finite N x 3 list of [N, E, D]')
    if heading == 'fixed' and (heading_value is None or not math.isfinite(float(heading_value))):
        raise ValueError('a fixed heading needs its value')
    if heading == 'point':
        face = np.asarray(heading_value, dtype=float).reshape(-1)
        if face.shape[0] < 2 or not np.all(np.isfinite(face[:2])):
            raise ValueError('facing a point needs the point (N, E)')
    segs, s = _start(eta0, eta_dot0, lim)
    _tag(segs, 0, s[:3], wp[0])
    p, psi = s[:3].copy(), float(s[3])
    for k, q in enumerate(wp):
        leg = []
        if heading == 'path':
            d = q - p
            if math.hypot(d[0], d[1]) > MIN_BEARING_LEG_M:
                target = math.atan2(d[1], d[0])
            else:
                target = psi
        elif heading == 'fixed':
            target = float(heading_value)
        else:
            target = face_heading(p, (0, 0), (0, 0), face, psi)[0]
        dpsi = wrap_angle(target - psi)
        if abs(dpsi) > 1e-9:
            leg.append(Turn(p, psi, dpsi, lim))
            psi += dpsi
        mv = Move(p, q, psi, lim.speed, lim, face=face if heading == 'point' else None)
        leg.append(mv)
        if heading == 'point':
            psi = float(mv.at(mv.duration)[0][3])
        segs += _tag(leg, k, p, q)
        p = q.copy()
    return Plan(segs, wp, kind)
