"""Asynchronous, delay-tolerant EKF for an ROV (pure: numpy / scipy / filterpy, no ROS).

State ``x = [N, E, D, psi, u, v, w, r]``: NED position (m), heading (rad, kept wrapped to
(-pi, pi]) and body-frame velocities (m/s, rad/s).

Process model (kinematic, 4 DOF, paper eq. 1): ``eta_dot = J(psi) nu`` with
``J = blockdiag(R_z(psi), 1)`` and ``nu`` constant driven by continuous white acceleration noise
(spectral densities ``accel_sigma**2`` per body axis and ``yaw_accel_sigma**2``). For constant
``nu`` the step is integrated in closed form (exact for any dt; rotation over the step included):

    dN, dE = dt * sinc(r dt / 2) * R_z(psi + r dt / 2) [u, v]

and F is the exact Jacobian of that map. Q is the continuous white-noise-acceleration
discretisation, with the body-frame noise rotated by the mid-step heading. Steps longer than
``max_step_s`` are split.

Measurements (each with its own time stamp, in any arrival order):

* ``update_usbl(t, pos3, R3)``  - N, E, D in map_ned (D weighted by its given variance)
* ``update_dvl(t, v3, R3)``     - u, v, w in the body frame
* ``update_depth(t, d, var)``   - D
* ``update_heading(t, psi, var)`` - psi, residual wrapped to (-pi, pi]

Every measurement and the posterior after it are kept in a time-ordered buffer (``buffer_s``).
A measurement newer than the filter time is fused after a prediction to its stamp; an older one
(late / out of order) rolls the filter back to the snapshot before its stamp and re-filters every
buffered measurement in stamp order, so the result is the same as if all had arrived in order.
Ties in the stamp are ordered by a fixed sensor rank, so the result does not depend on the
arrival order. Each update returns an :class:`UpdateResult` (truthy if fused) with a reason.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

# sensor ids (also the tie-break rank for equal stamps: position first, then velocity, ...)
USBL = 'usbl'
DVL = 'dvl'
DEPTH = 'depth'
HEADING = 'heading'
SENSORS = (USBL, DEPTH, HEADING, DVL)
_RANK = {s: i for i, s in enumerate(SENSORS)}
_DIM = {USBL: 3, DVL: 3, DEPTH: 1, HEADING: 1}

N_STATES = 8
IX_N, IX_E, IX_D, IX_PSI, IX_U, IX_V, IX_W, IX_R = range(N_STATES)
STATE_LABELS = ('N', 'E', 'D', 'psi', 'u', 'v', 'w', 'r')

#: two stamps closer than this are the same stamp (duplicate detection), seconds
STAMP_TOL = 1e-7

_H = {
    USBL: np.eye(N_STATES)[[IX_N, IX_E, IX_D]],
    DVL: np.eye(N_STATES)[[IX_U, IX_V, IX_W]],
    DEPTH: np.eye(N_STATES)[[IX_D]],
    HEADING: np.eye(N_STATES)[[IX_PSI]],
}


def wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def default_gate(dim: int, prob: float = 0.999) -> float:
    """Chi-square gate threshold on the NIS for a measurement of dimension `dim`."""
    return float(chi2.ppf(prob, dim))


def _sinc_and_derivative(x: float) -> Tuple[float, float]:
    """sin(x)/x and its derivative, accurate near 0."""
    if abs(x) < 1e-4:
        x2 = x * x
        return 1.0 - x2 / 6.0 + x2 * x2 / 120.0, -x / 3.0 + x * x2 / 30.0
    s, c = math.sin(x), math.cos(x)
    return s / x, (x * c - s) / (x * x)


def transition(x: np.ndarray, dt: float, q_acc: np.ndarray, q_yaw: float):
    """One exact kinematic step of length dt: -> (x_new, F, Q). Pure function."""
    psi, u, v, w, r = x[IX_PSI], x[IX_U], x[IX_V], x[IX_W], x[IX_R]
    half = 0.5 * r * dt
    sc, dsc = _sinc_and_derivative(half)
    pm = psi + half
    cm, sm = math.cos(pm), math.sin(pm)
    g = dt * sc
    a_n = u * cm - v * sm           # R(pm) [u v], first row
    a_e = u * sm + v * cm
    dn, de = g * a_n, g * a_e

    xn = np.array(x, dtype=float, copy=True)
    xn[IX_N] += dn
    xn[IX_E] += de
    xn[IX_D] += w * dt
    xn[IX_PSI] = wrap(psi + r * dt)

    F = np.eye(N_STATES)
    F[IX_N, IX_PSI], F[IX_E, IX_PSI] = -de, dn
    F[IX_N, IX_U], F[IX_E, IX_U] = g * cm, g * sm
    F[IX_N, IX_V], F[IX_E, IX_V] = -g * sm, g * cm
    dg_dr = dt * dsc * 0.5 * dt
    F[IX_N, IX_R] = dg_dr * a_n - 0.5 * dt * de
    F[IX_E, IX_R] = dg_dr * a_e + 0.5 * dt * dn
    F[IX_D, IX_W] = dt
    F[IX_PSI, IX_R] = dt

    dt2, dt3 = dt * dt, dt * dt * dt
    Rm = np.array([[cm, -sm], [sm, cm]])
    Qc = np.diag(q_acc[:2])
    Q = np.zeros((N_STATES, N_STATES))
    Q[0:2, 0:2] = Rm @ Qc @ Rm.T * (dt3 / 3.0)
    Q[0:2, 4:6] = Rm @ Qc * (dt2 / 2.0)
    Q[4:6, 0:2] = Q[0:2, 4:6].T
    Q[4:6, 4:6] = Qc * dt
    for ip, iv, q in ((IX_D, IX_W, q_acc[2]), (IX_PSI, IX_R, q_yaw)):
        Q[ip, ip] = q * dt3 / 3.0
        Q[ip, iv] = Q[iv, ip] = q * dt2 / 2.0
        Q[iv, iv] = q * dt
    return xn, F, Q


@dataclass
class UpdateResult:
    """Outcome of one measurement: truthy when fused. ``reason`` is human-readable."""
    ok: bool
    reason: str
    sensor: str = ''
    t: float = float('nan')
    nis: Optional[float] = None

    def __bool__(self):
        return self.ok

    def __iter__(self):          # allows `ok, reason = ekf.update_x(...)`
        return iter((self.ok, self.reason))


@dataclass
class SensorStats:
    accepted: int = 0        # fused (including the measurements used for initialization)
    rejected: int = 0        # every rejection: gate + invalid + too old
    gated: int = 0           # rejected by the chi-square gate
    invalid: int = 0         # NaN / inf / bad covariance
    too_old: int = 0         # older than the buffer / before initialization
    duplicate: int = 0       # same sensor, same stamp: ignored (not counted as rejected)
    waiting: int = 0         # arrived before initialization
    last_t: Optional[float] = None       # stamp of the newest measurement seen
    last_reason: str = ''


@dataclass
class _Entry:
    sensor: str
    t: float
    z: np.ndarray
    R: np.ndarray
    status: str = ''                     # 'accepted' | 'gated'
    nis: Optional[float] = None
    x: Optional[np.ndarray] = None       # posterior after this measurement
    P: Optional[np.ndarray] = None

    @property
    def key(self):
        return (self.t, _RANK[self.sensor])


class DpEkf(ExtendedKalmanFilter):
    """The suite's navigation filter on filterpy's ExtendedKalmanFilter (see module docstring).

    Parameters: ``accel_sigma`` [3] (m/s^2/sqrt(Hz), body x y z), ``yaw_accel_sigma``
    (rad/s^2/sqrt(Hz)), ``gates`` {sensor: NIS threshold, <= 0 or inf disables},
    ``buffer_s`` (replay horizon), ``init_vel_sigma`` (m/s), ``init_yaw_rate_sigma`` (rad/s),
    ``max_step_s`` (longest single integration step).
    """

    def __init__(self, accel_sigma=(0.05, 0.05, 0.05), yaw_accel_sigma=0.02,
                 gates: Optional[Dict[str, float]] = None, buffer_s: float = 3.0,
                 init_vel_sigma: float = 0.5, init_yaw_rate_sigma: float = 0.1,
                 max_step_s: float = 0.1):
        super().__init__(dim_x=N_STATES, dim_z=1)
        self.x = np.zeros(N_STATES)
        self.P = np.eye(N_STATES)
        self.set_process_noise(accel_sigma, yaw_accel_sigma)
        self.gates = {s: default_gate(_DIM[s]) for s in SENSORS}
        if gates:
            for s, g in gates.items():
                self.set_gate(s, g)
        self.buffer_s = float(buffer_s)
        self.init_vel_sigma = float(init_vel_sigma)
        self.init_yaw_rate_sigma = float(init_yaw_rate_sigma)
        self.max_step_s = float(max_step_s)
        self.reset()

    # ------------------------------------------------------------------------------------
    # configuration
    # ------------------------------------------------------------------------------------
    def set_process_noise(self, accel_sigma, yaw_accel_sigma):
        a = np.asarray(accel_sigma, dtype=float).reshape(-1)
        if a.size != 3 or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ValueError(f'accel_sigma must be 3 finite values >= 0, got {accel_sigma}')
        if not math.isfinite(yaw_accel_sigma) or yaw_accel_sigma < 0:
            raise ValueError(f'yaw_accel_sigma must be finite and >= 0, got {yaw_accel_sigma}')
        self._q_acc = a ** 2
        self._q_yaw = float(yaw_accel_sigma) ** 2

    def set_gate(self, sensor: str, threshold: float):
        if sensor not in _DIM:
            raise ValueError(f'unknown sensor "{sensor}"')
        th = float(threshold)
        if math.isnan(th):
            raise ValueError('gate threshold is NaN')
        self.gates[sensor] = math.inf if th <= 0.0 else th

    def reset(self):
        """Back to uninitialized: buffers, pending init data and statistics are cleared."""
        self.initialized = False
        self.t = None                    # filter time (stamp of the newest fused measurement)
        self.x = np.zeros(N_STATES)
        self.P = np.eye(N_STATES)
        self._entries: List[_Entry] = []
        self._base = None                # (key, x, P): state before the oldest buffered entry
        self._init_meas: Dict[str, Tuple[float, np.ndarray, np.ndarray]] = {}
        self._init_keys = set()
        self.stats: Dict[str, SensorStats] = {s: SensorStats() for s in SENSORS}
        self.n_replays = 0

    # ------------------------------------------------------------------------------------
    # prediction
    # ------------------------------------------------------------------------------------
    def predict_x(self, u=0):            # filterpy hook: the nonlinear state propagation
        self.x = self._x_next

    def _propagate(self, x, P, dt):
        """Pure propagation (x, P) over dt >= 0 in steps <= max_step_s."""
        n = max(1, int(math.ceil(dt / self.max_step_s - 1e-9)))
        h = dt / n
        for _ in range(n):
            x, F, Q = transition(x, h, self._q_acc, self._q_yaw)
            P = np.dot(F, P).dot(F.T) + Q
        return x, P

    def _predict(self, t: float):
        """Advance the filter itself to t (t >= self.t) through filterpy's predict()."""
        dt = t - self.t
        if dt > 0.0:
            n = max(1, int(math.ceil(dt / self.max_step_s - 1e-9)))
            h = dt / n
            for _ in range(n):
                self._x_next, self.F, self.Q = transition(self.x, h, self._q_acc, self._q_yaw)
                self.predict()           # x = x_next; P = F P F' + Q
        self.t = t

    def predict_to(self, t: float):
        """(x, P) at time t, without changing the filter (output prediction).

        For t earlier than the filter time the current estimate is returned unchanged.
        Returns copies; (None, None) while not initialized.
        """
        if not self.initialized:
            return None, None
        dt = float(t) - self.t
        if not math.isfinite(dt) or dt <= 0.0:
            return self.x.copy(), self.P.copy()
        return self._propagate(self.x.copy(), self.P.copy(), dt)

    # ------------------------------------------------------------------------------------
    # measurement entry points
    # ------------------------------------------------------------------------------------
    def update_usbl(self, t: float, pos3, R3) -> UpdateResult:
        return self._add(USBL, t, pos3, R3)

    def update_dvl(self, t: float, v3, R3) -> UpdateResult:
        return self._add(DVL, t, v3, R3)

    def update_depth(self, t: float, d: float, var: float) -> UpdateResult:
        return self._add(DEPTH, t, [d], [[var]] if np.ndim(var) == 0 else var)

    def update_heading(self, t: float, psi: float, var: float) -> UpdateResult:
        return self._add(HEADING, t, [psi], [[var]] if np.ndim(var) == 0 else var)

    # ------------------------------------------------------------------------------------
    # internals
    # ------------------------------------------------------------------------------------
    def _reject(self, st: SensorStats, sensor, t, reason, kind) -> UpdateResult:
        if kind == 'duplicate':
            st.duplicate += 1
        elif kind == 'waiting':
            st.waiting += 1
        else:
            st.rejected += 1
            setattr(st, kind, getattr(st, kind) + 1)
        st.last_reason = reason
        return UpdateResult(False, reason, sensor, t)

    def _validate(self, sensor, t, z, R):
        """-> (t, z, R) as floats / arrays, or a reason string."""
        try:
            t = float(t)
            z = np.array(z, dtype=float).reshape(-1)
            R = np.array(R, dtype=float)
        except (TypeError, ValueError) as e:
            return f'malformed input: {e}'
        m = _DIM[sensor]
        if not math.isfinite(t):
            return f'non-finite time stamp {t}'
        if z.size != m:
            return f'measurement has {z.size} values, expected {m}'
        if R.size != m * m:
            return f'covariance has {R.size} values, expected {m * m}'
        R = R.reshape(m, m)
        if not np.all(np.isfinite(z)):
            return f'non-finite measurement {np.array2string(z, precision=3)}'
        if not np.all(np.isfinite(R)):
            return 'non-finite covariance'
        R = 0.5 * (R + R.T)
        if np.min(np.linalg.eigvalsh(R)) <= 0.0:
            return 'covariance is not positive definite'
        if sensor == HEADING:
            z[0] = wrap(z[0])
        return t, z, R

    def _add(self, sensor, t, z, R) -> UpdateResult:
        st = self.stats[sensor]
        v = self._validate(sensor, t, z, R)
        if isinstance(v, str):
            return self._reject(st, sensor, t, v, 'invalid')
        t, z, R = v
        st.last_t = t if st.last_t is None else max(st.last_t, t)
        if not self.initialized:
            return self._try_initialize(sensor, t, z, R)

        e = _Entry(sensor, t, z, R)
        key = e.key
        if key <= self._base[0]:
            return self._reject(st, sensor, t, f'stamp {t:.3f} is older than the buffer '
                                f'(starts at {self._base[0][0]:.3f})', 'too_old')
        if key in self._init_keys or any(
                b.sensor == sensor and abs(b.t - t) <= STAMP_TOL for b in self._entries):
            return self._reject(st, sensor, t, f'duplicate {sensor} at {t:.3f}: ignored',
                                'duplicate')
        keys = [b.key for b in self._entries]
        i = bisect.bisect_right(keys, key)
        late = i < len(self._entries)
        if not late:
            self._predict(t)
            self._fuse(e)
            self._entries.append(e)
        else:                                     # late: roll back and re-filter
            self._entries.insert(i, e)
            self._replay_from(i)
            self.n_replays += 1
        self._prune()
        r = UpdateResult(e.status == 'accepted',
                         'accepted' if e.status == 'accepted' else self._gate_reason(e),
                         sensor, t, e.nis)
        if late:
            r.reason += ' (late: re-filtered)'
        st.last_reason = r.reason
        return r

    def _gate_reason(self, e: _Entry) -> str:
        return f'gate: NIS {e.nis:.2f} > {self.gates[e.sensor]:.2f}'

    def _count(self, e: _Entry, sign: int):
        st = self.stats[e.sensor]
        if e.status == 'accepted':
            st.accepted += sign
        elif e.status == 'gated':
            st.gated += sign
            st.rejected += sign

    def _fuse(self, e: _Entry):
        """Gate and fuse entry e at the current filter time; store the posterior in it."""
        if e.status:
            self._count(e, -1)                    # replay: undo the previous decision
        H = _H[e.sensor]
        hx = H @ self.x
        y = e.z - hx
        if e.sensor == HEADING:
            y[0] = wrap(y[0])
            residual = _heading_residual
        else:
            residual = np.subtract
        S = H @ self.P @ H.T + e.R
        try:
            nis = float(y @ np.linalg.solve(S, y))
        except np.linalg.LinAlgError:
            nis = math.inf
        e.nis = nis
        if not nis <= self.gates[e.sensor]:
            e.status = 'gated'
        else:
            e.status = 'accepted'
            self.update(e.z, HJacobian=lambda _x, H=H: H, Hx=lambda x, H=H: H @ x, R=e.R,
                        residual=residual)
            self.x[IX_PSI] = wrap(self.x[IX_PSI])
            self.P = 0.5 * (self.P + self.P.T)
        self._count(e, +1)
        e.x, e.P = self.x.copy(), self.P.copy()

    def _replay_from(self, i: int):
        if i == 0:
            key, x, P = self._base
            t0 = key[0]
        else:
            prev = self._entries[i - 1]
            t0, x, P = prev.t, prev.x, prev.P
        self.x, self.P, self.t = x.copy(), P.copy(), t0
        for e in self._entries[i:]:
            self._predict(e.t)
            self._fuse(e)

    def _prune(self):
        horizon = self.t - self.buffer_s
        while len(self._entries) > 1 and self._entries[0].t < horizon:
            e = self._entries.pop(0)
            self._base = (e.key, e.x, e.P)
        self._init_keys = {k for k in self._init_keys if k[0] >= horizon}

    def _try_initialize(self, sensor, t, z, R) -> UpdateResult:
        st = self.stats[sensor]
        if sensor == DVL:
            return self._reject(st, sensor, t, 'not initialized: waiting for USBL and compass',
                                'waiting')
        old = self._init_meas.get(sensor)
        if old is not None and abs(old[0] - t) <= STAMP_TOL:
            return self._reject(st, sensor, t, f'duplicate {sensor} at {t:.3f}: ignored',
                                'duplicate')
        if old is None or t >= old[0]:
            self._init_meas[sensor] = (t, z, R)
        if USBL not in self._init_meas or HEADING not in self._init_meas:
            missing = [s for s in (USBL, HEADING) if s not in self._init_meas]
            return self._reject(st, sensor, t, 'not initialized: waiting for ' +
                                ' and '.join(missing), 'waiting')
        tu, pu, Ru = self._init_meas[USBL]
        th, ph, Rh = self._init_meas[HEADING]
        t0 = max(tu, th)
        x = np.zeros(N_STATES)
        P = np.zeros((N_STATES, N_STATES))
        x[0:3] = pu
        P[0:3, 0:3] = Ru
        used = [(USBL, tu), (HEADING, th)]
        if DEPTH in self._init_meas:
            td, pd, Rd = self._init_meas[DEPTH]
            if Rd[0, 0] < Ru[2, 2]:
                x[IX_D] = pd[0]
                P[IX_D, :] = 0.0
                P[:, IX_D] = 0.0
                P[IX_D, IX_D] = Rd[0, 0]
                used.append((DEPTH, td))
                t0 = max(t0, td)
        x[IX_PSI] = ph[0]
        P[IX_PSI, IX_PSI] = Rh[0, 0]
        for i in (IX_U, IX_V, IX_W):
            P[i, i] = self.init_vel_sigma ** 2
        P[IX_R, IX_R] = self.init_yaw_rate_sigma ** 2
        self.x, self.P, self.t = x, P, t0
        self._base = ((t0, -1), x.copy(), P.copy())
        self._entries = []
        self._init_keys = {(ts, _RANK[s]) for s, ts in used}
        for s, _ in used:
            self.stats[s].accepted += 1
        self._init_meas = {}
        self.initialized = True
        st.last_reason = f'initialized at t={t0:.3f}'
        return UpdateResult(True, st.last_reason, sensor, t)

    # ------------------------------------------------------------------------------------
    # introspection
    # ------------------------------------------------------------------------------------
    @property
    def buffer_span(self) -> Tuple[Optional[float], Optional[float]]:
        """(oldest, newest) stamp that can still be re-filtered."""
        if not self.initialized:
            return None, None
        return self._base[0][0], self.t

    def counters(self) -> Dict[str, Dict[str, int]]:
        return {s: {'accepted': v.accepted, 'rejected': v.rejected, 'gated': v.gated,
                    'invalid': v.invalid, 'too_old': v.too_old, 'duplicate': v.duplicate,
                    'waiting': v.waiting} for s, v in self.stats.items()}


def _heading_residual(a, b):
    y = np.subtract(a, b)
    y[0] = wrap(y[0])
    return y
