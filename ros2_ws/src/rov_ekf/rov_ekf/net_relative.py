"""Net-relative estimation from the forward DVL's beam ranges (pure: numpy only, no ROS).

Each sample's valid beams (finite, within the sensor's range limits) give points on the net in
base_link_frd, p_i = o + r_i b_i (o the mount, b_i the beam's unit vector; the vehicle file's
``dvl_forward``, rov_msgs_py.dvl_forward). With the roll and pitch given, the points are first
levelled (the frame of the vehicle's heading, x forward horizontally). The local net plane is
fitted by least squares as x = a + b y + c z over 3 beams (exact) or 4 (one redundancy: the RMS
residual is gated by ``max_residual_m``). Its normal towards the net is n = (1, -b, -c) / |.|:

* ``distance_m`` = a / sqrt(1 + b^2 + c^2), the distance from the body origin to the plane along
  its normal;
* ``rel_heading_rad`` = atan2(-b, 1), the heading of the normal minus the vehicle's heading:
  0 = facing the net squarely, positive = the normal is to the right (FRD, clockwise).

Their 2x2 covariance is J diag(sigma_i^2) J^T, sigma_i = hypot(range_sigma_m,
range_sigma_frac r_i) and J = d(distance, rel_heading) / d(ranges) by central differences on the
fit (the points' own dependence on r_i included).

Lock and loss (hysteresis): a sample is *good* when at least ``min_beams`` beams are valid and
the fit is sound (the plane ahead, distance at most ``max_distance_m``, residual within the
gate). Unlocked, ``lock_samples`` good samples in a row lock (event ``'locked'``). Locked, a bad
sample keeps the lock and the last values until no good sample has come for
``loss_timeout_s``: then the lock is lost (event ``'lost'``, the defined event the supervisor
answers: hold and back off, rov_dp_controller guidance net_follow). While not locked the
estimate keeps the last values (nan before the first lock) with ``locked`` False.
"""

import math
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from rov_msgs_py.dvl_forward import N_BEAMS, ForwardDvlGeometry, geometry, load_geometry
from rov_msgs_py.net_convert import NetEstimate  # noqa: F401  (defined there: the controller's)

EVENTS = ('', 'locked', 'lost')


@dataclass(frozen=True)
class NetRelativeParams:
    """The estimator's parameters; ``geometry`` is the forward DVL's (the vehicle file)."""

    geometry: ForwardDvlGeometry = field(default_factory=geometry)
    range_sigma_m: float = 0.01
    range_sigma_frac: float = 0.005
    min_beams: int = 3
    lock_samples: int = 3
    loss_timeout_s: float = 1.0
    max_distance_m: float = 20.0
    max_residual_m: float = 0.15

    def __post_init__(self):
        if not 3 <= int(self.min_beams) <= N_BEAMS:
            raise ValueError('net_relative min_beams must be 3 or 4')
        if int(self.lock_samples) < 1:
            raise ValueError('net_relative lock_samples must be >= 1')
        for k in ('range_sigma_m', 'range_sigma_frac', 'loss_timeout_s', 'max_distance_m',
                  'max_residual_m'):  # fmt: skip
            v = float(getattr(self, k))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f'net_relative {k} must be finite and >= 0')
        if self.range_sigma_m <= 0.0 and self.range_sigma_frac <= 0.0:
            raise ValueError('net_relative range sigma must be > 0')


def _level(roll: float, pitch: float) -> np.ndarray:
    """body -> the heading frame (x forward horizontal, z down): Ry(pitch) Rx(roll)."""
    cf, sf = math.cos(roll), math.sin(roll)
    ct, st = math.cos(pitch), math.sin(pitch)
    return np.array([[ct, st * sf, st * cf], [0.0, cf, -sf], [-st, ct * sf, ct * cf]])


def fit_plane(points: np.ndarray):
    """Least-squares plane x = a + b y + c z through (n, 3) points (n >= 3) ->
    (distance, rel_heading, rms residual), or None when degenerate or the plane is not ahead."""
    A = np.column_stack([np.ones(len(points)), points[:, 1], points[:, 2]])
    x = points[:, 0]
    try:
        sol, _, rank, _ = np.linalg.lstsq(A, x, rcond=None)
    except np.linalg.LinAlgError:
        return None
    if rank < 3:
        return None
    a, b, c = sol
    norm = math.sqrt(1.0 + b * b + c * c)
    res = x - A @ sol
    rms = math.sqrt(float(res @ res) / len(x))
    if not a > 0.0:
        return None
    return a / norm, math.atan2(-b, 1.0), rms


class NetRelativeEstimator:
    """The plane fit with its covariance and the lock state machine; one :meth:`update` per
    forward DVL sample."""

    def __init__(self, params: Optional[NetRelativeParams] = None):
        self.p = params or NetRelativeParams()
        g = self.p.geometry
        self._o = np.asarray(g.origin_body, dtype=float)
        self._b = np.asarray(g.beams_body, dtype=float)
        self.locked = False
        self._good_run = 0
        self._last_good_t = -math.inf
        self.distance_m = math.nan
        self.rel_heading_rad = math.nan
        self.cov = np.full((2, 2), math.nan)
        self.locks = 0
        self.losses = 0

    def sigma(self, r: float) -> float:
        return math.hypot(self.p.range_sigma_m, self.p.range_sigma_frac * r)

    def valid_mask(self, ranges) -> np.ndarray:
        g = self.p.geometry
        r = np.asarray(ranges, dtype=float).reshape(N_BEAMS)
        with np.errstate(invalid='ignore'):
            return np.isfinite(r) & (r >= g.min_range_m) & (r <= g.max_range_m)

    def fit(self, ranges, roll: float = 0.0, pitch: float = 0.0):
        """(distance, rel_heading, cov 2x2, residual, n_beams) of one sample, or None with the
        number of valid beams when there is no sound fit."""
        r = np.asarray(ranges, dtype=float).reshape(N_BEAMS)
        m = self.valid_mask(r)
        n = int(m.sum())
        if n < self.p.min_beams:
            return None, n
        L = _level(roll, pitch) if (roll or pitch) else None
        o, B = self._o, self._b[m]
        rv = r[m]

        def solve(rr):
            pts = o + rr[:, None] * B
            return fit_plane(pts if L is None else pts @ L.T)

        f0 = solve(rv)
        if f0 is None:
            return None, n
        d, rel, rms = f0
        if d > self.p.max_distance_m or (n > 3 and rms > self.p.max_residual_m):
            return None, n
        J = np.empty((2, n))
        for i in range(n):
            h = 1e-6 * max(1.0, rv[i])
            up, dn = rv.copy(), rv.copy()
            up[i] += h
            dn[i] -= h
            fu, fd = solve(up), solve(dn)
            if fu is None or fd is None:
                return None, n
            J[0, i] = (fu[0] - fd[0]) / (2.0 * h)
            J[1, i] = math.remainder(fu[1] - fd[1], 2.0 * math.pi) / (2.0 * h)
        S = np.array([self.sigma(x) ** 2 for x in rv])
        cov = (J * S) @ J.T
        return (d, rel, cov, rms, n), n

    def update(
        self, t: float, ranges: Sequence[float], roll: float = 0.0, pitch: float = 0.0
    ) -> NetEstimate:
        """One forward DVL sample at time t (s): ranges[4] (m; inf = no return within range,
        nan = invalid), the vehicle's roll and pitch (rad) when known."""
        t = float(t)
        res, n = self.fit(ranges, roll, pitch)
        event = ''
        if res is not None:
            d, rel, cov, rms, _ = res
            self._good_run += 1
            if self.locked or self._good_run >= self.p.lock_samples:
                self.distance_m, self.rel_heading_rad, self.cov = d, rel, cov
                self._last_good_t = t
                if not self.locked:
                    self.locked = True
                    self.locks += 1
                    event = 'locked'
        else:
            self._good_run = 0
            rms = math.nan
            if self.locked and t - self._last_good_t >= self.p.loss_timeout_s:
                self.locked = False
                self.losses += 1
                event = 'lost'
        return NetEstimate(
            t,
            self.locked,
            self.distance_m,
            self.rel_heading_rad,
            self.cov.copy(),
            n,
            event,
            res is not None,
            rms,
        )


def params_from(values: dict) -> NetRelativeParams:
    """The estimator's parameters from the EKF node's values (``net.*``) and the forward DVL's
    geometry from its ``vehicle_file`` ('' = the packaged argus_mini.yaml)."""
    from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE

    return NetRelativeParams(
        geometry=load_geometry(values['vehicle_file'] or DEFAULT_VEHICLE_FILE)[1],
        range_sigma_m=float(values['net.range_sigma_m']),
        range_sigma_frac=float(values['net.range_sigma_frac']),
        lock_samples=int(values['net.lock_samples']),
        loss_timeout_s=float(values['net.loss_timeout_s']),
        max_distance_m=float(values['net.max_distance_m']),
        max_residual_m=float(values['net.max_residual_m']),
    )


class BeamCollector:
    """The four beams of one sample arrive as four messages with the sample's stamp: collects
    them and gives each sample once, complete; a sample whose beams stop coming is given with
    nan for the missing beams when the next stamp starts (a lost message)."""

    def __init__(self):
        self._stamp = None
        self._r = [math.nan] * N_BEAMS
        self._have = [False] * N_BEAMS
        self.incomplete = 0

    def add(self, beam: int, stamp_ns: int, r: float) -> List[Tuple[int, List[float]]]:
        out = []
        if self._stamp is not None and stamp_ns != self._stamp:
            if stamp_ns < self._stamp:  # older than the sample being collected: dropped
                return out
            out.append((self._stamp, list(self._r)))
            self.incomplete += 1
            self._stamp = None
        if self._stamp is None:
            self._stamp = stamp_ns
            self._r = [math.nan] * N_BEAMS
            self._have = [False] * N_BEAMS
        self._r[beam] = r
        self._have[beam] = True
        if all(self._have):
            out.append((self._stamp, list(self._r)))
            self._stamp = None
        return out
