"""Net following (pure): the reference of the supervisor's ``net_follow`` mode from the
net-relative estimate of the forward DVL (rov_ekf.net_relative.NetEstimate: ``locked``,
``distance_m`` from the body origin to the fitted local net plane, ``rel_heading_rad`` = the
heading of the plane's normal, pointing from the vehicle to the net, minus the vehicle's heading,
positive to starboard), after Amundsen et al. (2022, IEEE JOE 47(1)).

The local net plane is kept in NED (``NetPlane``: a point on it and the heading of its normal),
updated from each locked estimate with the vehicle's pose of the same step and frozen while the
lock is lost. The reference (eta_d, eta_d_dot, eta_d_ddot, as the plan modes give it to the DP
law) is integrated from where the law's last reference was (bumpless):

- along the net: the speed ``speed`` to starboard (``right``, increasing azimuth seen from the
  cage centre on its inside) or to port, ramped within ``accel``;
- across: the distance of the reference to the plane relaxes to ``distance_m`` with the time
  constant ``distance_tau_s``, at most ``approach_speed``;
- heading: towards the plane's normal with ``heading_tau_s``, within ``yaw_rate``, plus the
  turn rate of the normal along a cylindrical cage around ``centre`` (speed / radius);
- depth: a target depth (the row of a net-sector survey, or the depth at the start) reached at
  ``vertical_speed``.

The keep-out ``keep_out_m``: the reference is never put closer to the plane than
``keep_out_m + KEEP_OUT_BUFFER_M`` (it is projected back and its velocity toward the net
removed), the distance reference cannot be set below that (limited, with the reason), a setpoint
or a waypoint closer than that to the plane is refused (``KeepOut.reason``), and a stick's push
toward the net fades to zero over ``fade_m`` before it (``KeepOut.fade``).

An estimate that is locked but not ``fresh`` (the estimator holds its last fit through a short
dropout) keeps the plane as it is. A lost lock (the estimate's ``locked`` false, or an estimate
that is not usable) is an event: the traverse stops within ``accel`` and the reference backs
off ``backoff_m`` from the last plane, then holds; when the lock returns the traverse resumes
from there.
"""

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from rov_msgs_py.kinematics import wrap_angle

#: the reference keeps this much (m) beyond keep_out_m from the plane: the law's tracking error
KEEP_OUT_BUFFER_M = 0.2
#: an estimate whose distance sigma is above this (m) is not used
MAX_DISTANCE_SIGMA_M = 1.0
DIRECTIONS = ('right', 'left')
#: the follower's states (dp/state net_state)
APPROACH, FOLLOW, ROW_CHANGE, LOST, DONE = 'approach', 'follow', 'row_change', 'lost', 'done'
#: in follow once the reference is within this (m) of the distance and heading (deg)
ON_NET_TOL = (0.10, 3.0)
#: the curvature feed-forward of the heading uses at least this radius (m)
MIN_RADIUS_M = 2.0
#: a row's end is reached within this arc length (m) of it, at rest
ROW_END_M = 0.02


@dataclass(frozen=True)
class NetFollowConfig:
    distance_m: float = 1.5
    speed: float = 0.2
    direction: str = 'right'
    keep_out_m: float = 1.0
    accel: float = 0.05
    approach_speed: float = 0.15
    distance_tau_s: float = 2.0
    heading_tau_s: float = 2.0
    yaw_rate: float = math.radians(10.0)
    vertical_speed: float = 0.1
    backoff_m: float = 1.0
    fade_m: float = 0.5

    def check(self):
        """ValueError with the reason if a value is out of range."""
        for k in (
            'distance_m',
            'keep_out_m',
            'accel',
            'approach_speed',
            'distance_tau_s',
            'heading_tau_s',
            'yaw_rate',
            'vertical_speed',
        ):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'net follow {k} must be positive and finite, got {v}')
        for k in ('speed', 'backoff_m', 'fade_m'):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f'net follow {k} must be >= 0 and finite, got {v}')
        if self.direction not in DIRECTIONS:
            raise ValueError(f'net follow direction must be right or left, got {self.direction!r}')
        if self.distance_m < self.min_reference_m:
            raise ValueError(
                f'net follow distance {self.distance_m:g} m is inside the keep-out '
                f'{self.keep_out_m:g} m + {KEEP_OUT_BUFFER_M:g} m'
            )
        return self

    @property
    def min_reference_m(self) -> float:
        """The closest the reference may come to the net plane (m)."""
        return self.keep_out_m + KEEP_OUT_BUFFER_M


def usable(est) -> Optional[str]:
    """Why a NetEstimate cannot be used as a lock, or None."""
    if est is None:
        return 'no estimate'
    if not bool(getattr(est, 'locked', False)):
        return 'not locked'
    d, r = float(est.distance_m), float(est.rel_heading_rad)
    if not (math.isfinite(d) and math.isfinite(r)) or d <= 0.0:
        return f'distance {d} / relative heading {r} not usable'
    cov = getattr(est, 'cov', None)
    if cov is not None:
        c = np.asarray(cov, dtype=float)
        if c.shape != (2, 2) or not np.all(np.isfinite(c)):
            return 'covariance not finite'
        if c[0, 0] > MAX_DISTANCE_SIGMA_M**2:
            return f'distance sigma {math.sqrt(c[0, 0]):.2f} m > {MAX_DISTANCE_SIGMA_M:g}'
    return None


@dataclass(frozen=True)
class NetPlane:
    """The local net plane in NED: a point on it (N, E) and the heading chi (rad) of its normal
    pointing from the vehicle side to the net (the net is vertical: the cage wall)."""

    foot: tuple
    chi: float

    @staticmethod
    def from_estimate(est, eta) -> 'NetPlane':
        chi = wrap_angle(float(eta[3]) + float(est.rel_heading_rad))
        d = float(est.distance_m)
        return NetPlane((float(eta[0]) + d * math.cos(chi), float(eta[1]) + d * math.sin(chi)), chi)

    @property
    def normal(self) -> np.ndarray:
        return np.array([math.cos(self.chi), math.sin(self.chi)])

    def tangent(self, direction: str) -> np.ndarray:
        """The unit vector along the net, to starboard ('right') or port of a vehicle facing it."""
        s = 1.0 if direction == 'right' else -1.0
        return s * np.array([-math.sin(self.chi), math.cos(self.chi)])

    def distance(self, p) -> float:
        """Distance (m) from the point p (N, E, ...) to the plane, positive on the vehicle side."""
        return float((np.asarray(self.foot) - np.asarray(p, dtype=float)[:2]) @ self.normal)


class KeepOut:
    """The keep-out against the last good net plane: no setpoint or waypoint closer than
    keep_out_m + buffer_m to it (refused with the reason), a stick's push toward the net
    faded to zero over fade_m before that. ``plane`` None: nothing is checked (no net seen)."""

    def __init__(self, keep_out_m: float = 1.0, fade_m: float = 0.5, buffer_m=None):
        self.keep_out_m, self.fade_m = float(keep_out_m), float(fade_m)
        self.buffer_m = KEEP_OUT_BUFFER_M if buffer_m is None else float(buffer_m)
        self.plane = None

    @property
    def limit_m(self) -> float:
        """The closest a command may bring the body origin to the net plane (m)."""
        return self.keep_out_m + self.buffer_m

    def reason(self, point, what: str = 'setpoint') -> Optional[str]:
        if self.plane is None:
            return None
        d = self.plane.distance(point)
        if d < self.limit_m:
            return (
                f'{what} [{float(point[0]):.2f}, {float(point[1]):.2f}] is {d:.2f} m from the net '
                f'(keep-out {self.keep_out_m:g} m + {self.buffer_m:g} m)'
            )
        return None

    def path_reason(self, points, what: str = 'path') -> Optional[str]:
        for k, p in enumerate(np.asarray(points, dtype=float).reshape(-1, 3)):
            why = self.reason(p, f'{what} waypoint {k}')
            if why:
                return why
        return None

    def fade(self, point, v_ned) -> np.ndarray:
        """A commanded velocity or force v_ned [N, E, D] at point: its part toward the net
        scaled by (distance - limit_m) / fade_m within [0, 1]; the rest kept."""
        v = np.array(v_ned, dtype=float).reshape(-1)
        if self.plane is None:
            return v
        n = self.plane.normal
        toward = float(v[:2] @ n)
        if toward > 0.0:
            d = self.plane.distance(point) - self.limit_m
            if self.fade_m <= 0.0:
                k = 1.0 if d > 0.0 else 0.0
            else:
                k = min(max(d / self.fade_m, 0.0), 1.0)
            v[:2] -= (1.0 - k) * toward * n
        return v


def _approach(x, target, rate, dt):
    """x moved toward target by at most rate dt."""
    step = rate * dt
    return target if abs(target - x) <= step else x + math.copysign(step, target - x)


class NetFollower:
    """The net_follow reference. ``reset(eta_d, eta_d_dot)`` starts it at the law's reference;
    ``on_estimate(est, eta)`` takes a NetEstimate with the vehicle pose; ``step(dt)`` ->
    (eta_d, eta_d_dot, eta_d_ddot). ``rows``: a net-sector survey's rows (survey.NetSector) or
    None (one traverse until stopped). Messages for the log collect in ``events``."""

    def __init__(self, cfg: NetFollowConfig, centre=(0.0, 0.0), rows=None):
        self.cfg = cfg.check()
        self.centre = np.asarray(centre, dtype=float)[:2].copy()
        self.rows = None if rows is None else list(rows)
        self.row = 0
        self.plane = None
        self.locked = False
        self.state = APPROACH
        self.distance_ref = cfg.distance_m
        self.events = []
        self.lost_count = 0
        self.limited_count = 0
        self._limiting = False
        self.p = np.zeros(3)
        self.v = np.zeros(3)
        self.psi, self.r = 0.0, 0.0
        self.depth_target = 0.0
        self.speed_along = 0.0
        self.est = None

    # ------------------------------------------------------------------ inputs
    def reset(self, eta_d, eta_d_dot=None):
        eta_d = np.asarray(eta_d, dtype=float)
        v = np.zeros(4) if eta_d_dot is None else np.asarray(eta_d_dot, dtype=float)
        self.p = eta_d[:3].copy()
        self.v = v[:3].copy()
        self.psi, self.r = float(eta_d[3]), float(v[3])
        self.depth_target = float(eta_d[2])
        self.speed_along = 0.0
        if self.rows:
            self.row = 0
            self.depth_target = float(self.rows[0].depth_m)
            self.direction = self.rows[0].direction
        else:
            self.direction = self.cfg.direction
        self.state = APPROACH

    def on_estimate(self, est, eta):
        """A NetEstimate at the vehicle pose eta [N, E, D, psi]: a usable lock updates the plane;
        a loss (or an unusable estimate while locked) is the lost-lock event."""
        self.est = est
        why = usable(est)
        if why is None:
            if getattr(est, 'fresh', True) or self.plane is None:  # not a held last value
                self.plane = NetPlane.from_estimate(est, eta)
            if not self.locked:
                self.locked = True
                if self.state == LOST:
                    self.state = APPROACH
                    self.events.append(('info', 'net lock back: net following resumes'))
        elif self.locked:
            self.locked = False
            self.lost_count += 1
            if self.state != DONE:
                self.state = LOST
                self.events.append(
                    (
                        'warn',
                        f'net lock lost ({why}): traverse stopped, backing off '
                        f'{self.cfg.backoff_m:g} m from the last net plane and holding',
                    )
                )

    def set_distance(self, d: float) -> float:
        """The distance reference (m), limited to the keep-out (logged once per push into it)
        -> the value used."""
        lo = self.cfg.min_reference_m
        if d < lo:
            if not self._limiting:
                self.limited_count += 1
                self.events.append(
                    (
                        'warn',
                        f'net distance reference {d:.3f} m asked: limited to {lo:.2f} m '
                        f'(keep-out {self.cfg.keep_out_m:g} m + {KEEP_OUT_BUFFER_M:g} m)',
                    )
                )
            self._limiting = True
            d = lo
        else:
            self._limiting = False
        self.distance_ref = float(d)
        return self.distance_ref

    # ------------------------------------------------------------------ the reference
    def azimuth(self, p=None) -> float:
        """Azimuth (rad, from North, clockwise) of p (default: the reference) from the centre."""
        q = self.p if p is None else np.asarray(p, dtype=float)
        return math.atan2(q[1] - self.centre[1], q[0] - self.centre[0])

    def _row_remaining_m(self) -> float:
        """The arc length (m) of the reference to the end of its row, along its direction
        (negative: past it)."""
        row = self.rows[self.row]
        s = 1.0 if self.direction == 'right' else -1.0
        r = float(np.hypot(*(self.p[:2] - self.centre)))
        return s * wrap_angle(row.az_end_rad - self.azimuth()) * r

    def _next_row(self):
        if self.row + 1 >= len(self.rows):
            self.state = DONE
            self.events.append(('info', f'net survey done: {len(self.rows)} rows'))
            return
        self.row += 1
        row = self.rows[self.row]
        self.depth_target = float(row.depth_m)
        self.direction = row.direction
        self.state = ROW_CHANGE
        self.events.append(('info', f'net survey row {self.row + 1} at {row.depth_m:.2f} m'))

    def step(self, dt: float):
        cfg = self.cfg
        dt = max(float(dt), 0.0)
        remaining = self._row_remaining_m() if self.rows and self.state == FOLLOW else math.inf
        if remaining <= ROW_END_M and self.speed_along <= cfg.accel * dt + 1e-9:
            self._next_row()
            remaining = math.inf
        plane = self.plane
        going = self.state in (APPROACH, FOLLOW) and self.locked
        target_speed = cfg.speed if (going and self.state == FOLLOW) else 0.0
        # a row ends at rest on its end azimuth: braking within accel before it
        target_speed = min(target_speed, math.sqrt(2.0 * cfg.accel * max(remaining, 0.0)))
        self.speed_along = _approach(self.speed_along, target_speed, cfg.accel, dt)
        v_cmd = np.zeros(3)
        psi_t = self.psi
        if plane is not None:
            n, t = plane.normal, plane.tangent(self.direction)
            d_ref = self.distance_ref + (cfg.backoff_m if self.state == LOST else 0.0)
            dr = plane.distance(self.p)
            vn = (dr - d_ref) / cfg.distance_tau_s  # > 0: toward the net
            vn = min(max(vn, -cfg.approach_speed), cfg.approach_speed)
            v_cmd[:2] = vn * n + self.speed_along * t
            psi_t = plane.chi
        # the vertical: the row depth
        dz = self.depth_target - self.p[2]
        v_cmd[2] = min(max(dz / cfg.distance_tau_s, -cfg.vertical_speed), cfg.vertical_speed)
        # the velocity within the acceleration limit (horizontal as a vector)
        dv = v_cmd - self.v
        a_max = max(cfg.accel, cfg.approach_speed / cfg.distance_tau_s)
        nh = float(np.hypot(dv[0], dv[1]))
        if dt > 0.0 and nh > a_max * dt:
            dv[:2] *= a_max * dt / nh
        if dt > 0.0:
            dv[2] = min(max(dv[2], -a_max * dt), a_max * dt)
        v_old = self.v.copy()
        self.v = self.v + dv
        self.p = self.p + self.v * dt
        # the keep-out on the reference
        if plane is not None:
            dr = plane.distance(self.p)
            if dr < cfg.min_reference_m:
                n = plane.normal
                self.p[:2] -= (cfg.min_reference_m - dr) * n
                toward = float(self.v[:2] @ n)
                if toward > 0.0:
                    self.v[:2] -= toward * n
        acc = (self.v - v_old) / dt if dt > 0.0 else np.zeros(3)
        # heading toward the normal
        r_old = self.r
        r_cmd = wrap_angle(psi_t - self.psi) / cfg.heading_tau_s
        if plane is not None:  # the cage's curvature: the normal turns at speed / radius
            sgn = 1.0 if self.direction == 'right' else -1.0
            rc = float(np.hypot(*(self.p[:2] - self.centre))) + plane.distance(self.p)
            r_cmd += sgn * self.speed_along / max(rc, MIN_RADIUS_M)
        r_cmd = min(max(r_cmd, -cfg.yaw_rate), cfg.yaw_rate)
        ya = math.radians(5.0)
        self.r = _approach(self.r, r_cmd, ya, dt)
        self.psi += self.r * dt
        ra = (self.r - r_old) / dt if dt > 0.0 else 0.0
        # approach -> follow once on the net (distance, heading, depth); row change -> follow
        # once at the row's depth (the distance is held all along)
        if plane is not None and self.state in (APPROACH, ROW_CHANGE) and self.locked:
            on_d = abs(plane.distance(self.p) - self.distance_ref) <= ON_NET_TOL[0]
            on_h = abs(math.degrees(wrap_angle(plane.chi - self.psi))) <= ON_NET_TOL[1]
            on_z = abs(self.depth_target - self.p[2]) <= 0.02
            if on_z and (self.state == ROW_CHANGE or (on_d and on_h)):
                self.state = FOLLOW
        return (
            np.r_[self.p, self.psi],
            np.r_[self.v, self.r],
            np.r_[acc, ra],
        )

    def progress(self) -> dict:
        """dp/state's net fields."""
        out = {
            'net_state': self.state,
            'net_locked': int(self.locked),
            'net_distance_ref_m': float(self.distance_ref),
            'net_lost_count': int(self.lost_count),
            'net_limited_count': int(self.limited_count),
            'net_azimuth_deg': math.degrees(self.azimuth()),
            'net_speed_ref': float(self.speed_along),
        }
        if self.plane is not None:
            out['net_reference_distance_m'] = self.plane.distance(self.p)
        if self.rows:
            out['net_row'] = int(self.row)
            out['net_rows'] = len(self.rows)
        return out


def config_from_params(p) -> NetFollowConfig:
    """NetFollowConfig from the controller's net_* parameters (a mapping)."""
    return NetFollowConfig(
        distance_m=float(p['net_distance_m']),
        speed=float(p['net_speed']),
        direction=str(p['net_direction']),
        keep_out_m=float(p['net_keep_out_m']),
        backoff_m=float(p['net_backoff_m']),
    )


__all__ = [
    'KeepOut',
    'NetFollowConfig',
    'NetFollower',
    'NetPlane',
    'config_from_params',
    'usable',
]
