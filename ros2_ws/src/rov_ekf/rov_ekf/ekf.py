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

The vehicle's acceleration is not white but correlated over seconds, so the white density that
matches it depends on the horizon (docs/results/ekf.md, "Process noise"): small over the 0.2 s
between DVL pings, ~3x larger over the seconds of a DVL dropout. The body acceleration density
therefore depends on the time T since the last fused DVL sample: ``accel_sigma_aided`` at T = 0,
ramping linearly to ``accel_sigma`` at T = ``aided_ramp_s`` (a piecewise approximation of the
growth of a coloured acceleration's velocity variance). T is a function of the buffered
measurements, so a replay reproduces it; ``accel_sigma_aided >= accel_sigma`` switches it off.

Measurements (each with its own time stamp, in any arrival order):

* ``update_usbl(t, pos3, R3)``  - N, E, D in map_ned (D weighted by its given variance)
* ``update_dvl(t, v3, R3)``     - u, v, w in the body frame
* ``update_depth(t, d, var)``   - D
* ``update_heading(t, psi, var)`` - psi (sensor ``compass``), residual wrapped to (-pi, pi]

Selectable extensions (constructor arguments):

* ``process_model='model-aided'``: the body velocities follow the vehicle model (paper eq. 2)
  ``M nu_dot = tau + J(psi)^T tau_c - D_l nu - D_n |nu| nu - g`` driven by the achieved wrench
  (``add_input(t, tau4)``, zero-order hold, time-averaged over each integration step, kept in a
  stamped buffer so that a replay uses the inputs of its time). The damping is integrated with
  an exponential (exact for the linearized damping, stable for any step); the white
  acceleration noise then only covers the model error.
* ``extra_states='current_force'`` (model-aided): 2 more states ``[X_N, X_E]``, the NED current
  force (N), a random walk (``current_force_sigma`` N/sqrt(s)).
* ``extra_states='dvl_bias'`` (either process model): 2 more states ``[b_u, b_v]``, the DVL's
  horizontal velocity bias in the body frame (random walk, default density
  :data:`DEFAULT_DVL_BIAS_RW` = 2e-4 m/s/sqrt(s), the DVL's bias stability, and initial sigma
  :data:`DEFAULT_DVL_BIAS_SIGMA0` = 3 mm/s, a calibrated DVL's residual bias): the DVL measures
  ``[u + b_u, v + b_v, w]``; observable through the USBL, and it stays a body-frame bias while
  the vehicle turns. The EKF node's default (config/ekf.yaml); a DVL that drifts more needs its
  own figures (config/ekf_dvl_bias.yaml, the sim's harsh profile).
* ``extra_states='ned_velocity_bias'`` (kinematic): 2 more states ``[b_N, b_E]``, a NED velocity
  added to ``J(psi) nu`` in the position kinematics (a current seen by a water-track velocity, or
  a slowly varying DVL bias), a random walk (``bias_sigma`` m/s/sqrt(s)).

Per-sensor configuration (:meth:`DpEkf.configure_sensor`): enabled, which fields to fuse (mask
over the sensor's components), a noise override (sigma per component; None = the message
covariance), the NIS gate. Measurements that are non-finite, have a bad covariance or are
physically absurd (:data:`LIMITS`) are rejected with a reason before they touch the filter.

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

from rov_msgs_py.contract import SENSOR_FUSION_ORDER
from rov_msgs_py.jit import njit
from rov_msgs_py.jit import wrap_angle as jit_wrap
from rov_msgs_py.kinematics import wrap_angle as wrap

# sensor ids (also the tie-break rank for equal stamps: position first, then velocity, ...;
# the contract's SENSOR_FUSION_ORDER, in which the simulator publishes a frame's measurements)
USBL = 'usbl'
DVL = 'dvl'
DEPTH = 'depth'
COMPASS = 'compass'  # measures the heading psi
SENSORS = tuple(SENSOR_FUSION_ORDER)
assert set(SENSORS) == {USBL, DVL, DEPTH, COMPASS}
#: gate lock-out recovery of the DVL, depth and compass: after this many consecutive gated
#: measurements of one sensor the filter, not the sensor, is taken to be wrong (e.g. a sudden
#: velocity change): the next one is fused with the measured states' covariance widened by the
#: innovation, so the estimate cannot stay locked out while the sensor disagrees with it (a DVL
#: recovery widens the position too: it integrated the wrong velocity while the DVL was out).
#: The USBL (the only absolute position fix) has its own rule instead: see DpEkf, "USBL lock-out".
GATE_LOCKOUT_COUNT = {DEPTH: 10, COMPASS: 10, DVL: 10}
#: DVL pair rule, before the count rule: a gated DVL sample whose predecessor was gated too and
#: agrees with it (d2 of their difference <= the DVL gate, with both R and a velocity change of
#: DVL_PAIR_ACCEL_MPS2 x the time between them allowed) is fused by the recovery at once: two
#: mutually consistent velocity measurements that both disagree with the prediction say that the
#: filter, not the DVL, is wrong (DP off, a current change: the kinematic model's white
#: acceleration cannot follow a thrust or current step). An outlier does not agree with the next
#: sample, so it stays gated. Measured (scripts/dvl_gate.py): DP off and a 0.2 m/s current step
#: locked the DVL out for 2 s (10 samples) each before; docs/results/dvl_gate.md.
DVL_PAIR_ACCEL_MPS2 = 0.25
#: USBL lock-out recovery and alarm defaults (DpEkf.set_usbl_recovery; the node's usbl.recovery_*
#: and usbl.alarm_* parameters): the lock-out must have lasted window_s and the last window_s of
#: gated fixes (at least min_fixes) must all be consistent with the newest one and with the
#: dead-reckoned motion (pairwise d2 <= gate, chi-square 99.9 % of 3 dof); the alarm is raised
#: at alarm_count consecutive gated fixes and held alarm_hold_s after the last of them
DEFAULT_USBL_RECOVERY = dict(
    window_s=20.0, min_fixes=5, gate=16.266, alarm_count=3, alarm_hold_s=10.0
)
_RANK = {s: i for i, s in enumerate(SENSORS)}
_DIM = {USBL: 3, DVL: 3, DEPTH: 1, COMPASS: 1}

N_STATES = 8
IX_N, IX_E, IX_D, IX_PSI, IX_U, IX_V, IX_W, IX_R = range(N_STATES)
IX_X1, IX_X2 = 8, 9  # the optional extra states
STATE_LABELS = ('N', 'E', 'D', 'psi', 'u', 'v', 'w', 'r')

KINEMATIC = 'kinematic'
MODEL_AIDED = 'model-aided'
PROCESS_MODELS = (KINEMATIC, MODEL_AIDED)
EXTRA_NONE = 'none'
EXTRA_BIAS = 'ned_velocity_bias'
EXTRA_CURRENT = 'current_force'
EXTRA_DVL_BIAS = 'dvl_bias'
#: dvl_bias defaults: bias random walk (m/s/sqrt(s)) and initial sigma (m/s); how they were
#: chosen and what they give: docs/results/ekf.md ("DVL bias states")
DEFAULT_DVL_BIAS_RW = 2e-4
DEFAULT_DVL_BIAS_SIGMA0 = 0.003
EXTRA_STATES = (EXTRA_NONE, EXTRA_BIAS, EXTRA_CURRENT, EXTRA_DVL_BIAS)
EXTRA_LABELS = {
    EXTRA_NONE: (),
    EXTRA_BIAS: ('b_N', 'b_E'),
    EXTRA_CURRENT: ('X_N', 'X_E'),
    EXTRA_DVL_BIAS: ('b_u', 'b_v'),
}

#: default kinematic process noise (white acceleration densities, body x y z in m/s^2/sqrt(Hz),
#: yaw in rad/s^2/sqrt(Hz)), from the truth's velocity increments over the horizons that matter
#: (docs/results/ekf.md, "Process noise"; z stays 0.05 for the live heave motion); config/ekf.yaml
#: and ekf_node SPECS use the same values
DEFAULT_ACCEL_SIGMA = (0.04, 0.04, 0.05)
DEFAULT_YAW_ACCEL_SIGMA = 0.016
#: the body acceleration density while the velocity is observed by the DVL (the truth's
#: 0.5 s-horizon value), and the time over which it ramps up to DEFAULT_ACCEL_SIGMA after the
#: last fused DVL sample (see DpEkf)
DEFAULT_ACCEL_SIGMA_AIDED = (0.015, 0.015, 0.05)
DEFAULT_AIDED_RAMP_S = 2.0
#: those defaults as DpEkf keyword arguments
DEFAULT_PROCESS_NOISE = dict(
    accel_sigma=DEFAULT_ACCEL_SIGMA,
    yaw_accel_sigma=DEFAULT_YAW_ACCEL_SIGMA,
    accel_sigma_aided=DEFAULT_ACCEL_SIGMA_AIDED,
    aided_ramp_s=DEFAULT_AIDED_RAMP_S,
)

#: sensor fields (for the fuse masks)
FIELDS = {USBL: ('N', 'E', 'D'), DVL: ('u', 'v', 'w'), DEPTH: ('D',), COMPASS: ('psi',)}

#: a noisy sensor that repeats its reading exactly this many times in a row is stuck (a frozen
#: pressure sensor, a driver that re-sends its last value): its readings are rejected until the
#: value changes, and ``stuck()`` names it (the node's diagnostics WARN). Only the sensors listed
#: (a DVL or compass at rest may legitimately repeat a quantised value less often than a
#: pressure sensor with 0.2 mm resolution and 2 cm noise would; 50 = 5 s of the 10 Hz depth).
STUCK_SAMPLES = {DEPTH: 50}

#: plausibility limits: |value| above these is "absurd" (rejected with a reason)
LIMITS = {USBL: 1.0e4, DVL: 10.0, DEPTH: 1.2e4, COMPASS: 1.0e3}
#: a variance above this is absurd too (a sensor that says "I know nothing")
MAX_VARIANCE = 1.0e6

#: two stamps closer than this are the same stamp (duplicate detection), seconds
STAMP_TOL = 1e-7

_ROWS = {USBL: (IX_N, IX_E, IX_D), DVL: (IX_U, IX_V, IX_W), DEPTH: (IX_D,), COMPASS: (IX_PSI,)}
_H = {k: np.eye(N_STATES)[list(v)] for k, v in _ROWS.items()}


@dataclass
class SensorConfig:
    """Per-sensor fusion settings (robot_localization style)."""

    enabled: bool = True
    fuse: Tuple[bool, ...] = ()  # per component; () = all
    sigma: Optional[Tuple[float, ...]] = None  # override per component; None = message cov
    gate: float = math.inf  # NIS threshold for the full dimension

    def mask(self, sensor) -> np.ndarray:
        m = _DIM[sensor]
        f = tuple(self.fuse) if self.fuse else (True,) * m
        return np.array([bool(v) for v in f], dtype=bool)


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
    """One exact kinematic step of length dt: -> (x_new, F, Q). Pure function (the compiled
    kernel :func:`_transition`; x is the 8 vehicle states)."""
    return _transition(
        np.asarray(x, dtype=float), float(dt), float(q_acc[0]), float(q_acc[1]),
        float(q_acc[2]), float(q_yaw),
    )  # fmt: skip


@njit
def _transition(x, dt, q_n, q_e, q_d, q_yaw):
    """The constant-velocity step in closed form (exact for constant u, v, w, r): the position
    moves by dt sinc(r dt / 2) R(psi + r dt / 2) [u, v]; F its Jacobian; Q the white-noise
    acceleration (WNA) discretization, the N-E block rotated to the mid-step heading."""
    psi, u, v, w, r = x[3], x[4], x[5], x[6], x[7]
    half = 0.5 * r * dt
    if abs(half) < 1e-4:  # sin(x)/x and its derivative, accurate near 0
        h2 = half * half
        sc, dsc = 1.0 - h2 / 6.0 + h2 * h2 / 120.0, -half / 3.0 + half * h2 / 30.0
    else:
        sh, ch = math.sin(half), math.cos(half)
        sc, dsc = sh / half, (half * ch - sh) / (half * half)
    pm = psi + half
    cm, sm = math.cos(pm), math.sin(pm)
    g = dt * sc
    a_n = u * cm - v * sm  # R(pm) [u v], first row
    a_e = u * sm + v * cm
    dn, de = g * a_n, g * a_e
    xn = x.copy()
    xn[0] += dn
    xn[1] += de
    xn[2] += w * dt
    xn[3] = jit_wrap(psi + r * dt)
    F = np.eye(8)
    F[0, 3], F[1, 3] = -de, dn
    F[0, 4], F[1, 4] = g * cm, g * sm
    F[0, 5], F[1, 5] = -g * sm, g * cm
    dg_dr = dt * dsc * 0.5 * dt
    F[0, 7] = dg_dr * a_n - 0.5 * dt * de
    F[1, 7] = dg_dr * a_e + 0.5 * dt * dn
    F[2, 6] = dt
    F[3, 7] = dt
    dt2, dt3 = dt * dt, dt * dt * dt
    # R Qc R^T and R Qc with R = R(pm), Qc = diag(q_n, q_e)
    rq00, rq01, rq10, rq11 = cm * q_n, -sm * q_e, sm * q_n, cm * q_e
    Q = np.zeros((8, 8))
    Q[0, 0] = (rq00 * cm + rq01 * (-sm)) * (dt3 / 3.0)
    Q[0, 1] = (rq00 * sm + rq01 * cm) * (dt3 / 3.0)
    Q[1, 0] = (rq10 * cm + rq11 * (-sm)) * (dt3 / 3.0)
    Q[1, 1] = (rq10 * sm + rq11 * cm) * (dt3 / 3.0)
    Q[0, 4], Q[0, 5] = rq00 * (dt2 / 2.0), rq01 * (dt2 / 2.0)
    Q[1, 4], Q[1, 5] = rq10 * (dt2 / 2.0), rq11 * (dt2 / 2.0)
    Q[4, 0], Q[5, 0], Q[4, 1], Q[5, 1] = Q[0, 4], Q[0, 5], Q[1, 4], Q[1, 5]
    Q[4, 4], Q[5, 5] = q_n * dt, q_e * dt
    for ip, iv, q in ((2, 6, q_d), (3, 7, q_yaw)):
        Q[ip, ip] = q * dt3 / 3.0
        Q[ip, iv] = q * dt2 / 2.0
        Q[iv, ip] = q * dt2 / 2.0
        Q[iv, iv] = q * dt
    return xn, F, Q


def warm_up():
    """Compile (or load from numba's cache) the filter's kernels now: a node calls this while it
    starts, so that the first prediction on the running graph does not stall its process for
    the JIT (in --multiprocess the simulator would run ahead of a stalled EKF)."""
    transition(np.zeros(N_STATES), 0.02, np.ones(3), 1.0)


def _wna_q(Q, ip, iv, q, dt):
    dt2, dt3 = dt * dt, dt * dt * dt
    Q[ip, ip] += q * dt3 / 3.0
    Q[ip, iv] += q * dt2 / 2.0
    Q[iv, ip] += q * dt2 / 2.0
    Q[iv, iv] += q * dt


class VehicleModel:
    """The diagonal 4-DOF model of a rov_msgs_py.vehicle.Vehicle (only M, D_l, D_n, g are used)."""

    def __init__(self, M, D_l, D_n, g):
        self.M = np.asarray(M, dtype=float).reshape(4)
        self.D_l = np.asarray(D_l, dtype=float).reshape(4)
        self.D_n = np.asarray(D_n, dtype=float).reshape(4)
        self.g = np.asarray(g, dtype=float).reshape(4)
        if (
            np.any(self.M <= 0)
            or np.any(self.D_l < 0)
            or np.any(self.D_n < 0)
            or not all(np.all(np.isfinite(a)) for a in (self.M, self.D_l, self.D_n, self.g))
        ):
            raise ValueError('vehicle model: M > 0, D_l >= 0, D_n >= 0, all finite')

    @classmethod
    def from_vehicle(cls, v):
        return cls(v.M, v.D_l, v.D_n, v.g)


def general_step(x, dt, q_acc, q_yaw, extra=EXTRA_NONE, q_extra=0.0, model=None, tau=None):
    """One step of any configuration: -> (x_new, F, Q). Pure function.

    kinematic (model None): the exact constant-velocity step of :func:`transition` (+ the NED
    velocity bias b added to the position rate when ``extra == 'ned_velocity_bias'``).
    model-aided: nu_new = nu + phi * a with a the model acceleration at the step start,
    phi = (1 - exp(-lam dt)) / lam and lam = (D_l + 2 D_n |nu|) / M; the position / heading step
    uses the mean of the old and new velocity in the closed form of :func:`transition`.
    """
    n = x.shape[0]
    if model is None:
        xk, Fk, Qk = transition(x[:N_STATES], dt, q_acc, q_yaw)
        if n == N_STATES:
            return xk, Fk, Qk
        xn = np.array(x, dtype=float, copy=True)
        xn[:N_STATES] = xk
        F = np.eye(n)
        F[:N_STATES, :N_STATES] = Fk
        Q = np.zeros((n, n))
        Q[:N_STATES, :N_STATES] = Qk
        if extra == EXTRA_BIAS:
            xn[IX_N] += x[IX_X1] * dt
            xn[IX_E] += x[IX_X2] * dt
            F[IX_N, IX_X1] = F[IX_E, IX_X2] = dt
            _wna_q(Q, IX_N, IX_X1, q_extra, dt)
            _wna_q(Q, IX_E, IX_X2, q_extra, dt)
        else:
            Q[IX_X1, IX_X1] = Q[IX_X2, IX_X2] = q_extra * dt
        return xn, F, Q

    # ---- model-aided
    psi = x[IX_PSI]
    nu = x[IX_U : IX_R + 1]
    tau = np.zeros(4) if tau is None else tau
    c, s_ = math.cos(psi), math.sin(psi)
    has_c = extra == EXTRA_CURRENT
    XN, XE = (x[IX_X1], x[IX_X2]) if has_c else (0.0, 0.0)
    tc_body = np.array([c * XN + s_ * XE, -s_ * XN + c * XE, 0.0, 0.0])
    anu = np.abs(nu)
    acc = (tau + tc_body - model.D_l * nu - model.D_n * anu * nu - model.g) / model.M
    lam = (model.D_l + 2.0 * model.D_n * anu) / model.M
    e = np.exp(-lam * dt)
    with np.errstate(divide='ignore', invalid='ignore'):
        phi = np.where(lam * dt > 1e-9, (1.0 - e) / lam, dt)
    nu_new = nu + phi * acc
    # d nu_new / d x
    Jn = np.zeros((4, n))
    Jn[:, IX_U : IX_R + 1] = np.diag(e)
    if has_c:
        Jn[0, IX_PSI] = phi[0] * (-s_ * XN + c * XE) / model.M[0]
        Jn[1, IX_PSI] = phi[1] * (-c * XN - s_ * XE) / model.M[1]
        Jn[0, IX_X1], Jn[0, IX_X2] = phi[0] * c / model.M[0], phi[0] * s_ / model.M[0]
        Jn[1, IX_X1], Jn[1, IX_X2] = -phi[1] * s_ / model.M[1], phi[1] * c / model.M[1]
    xm = np.array(x[:N_STATES], dtype=float, copy=True)
    xm[IX_U : IX_R + 1] = 0.5 * (nu + nu_new)
    xk, Fk, Qk = transition(xm, dt, q_acc, q_yaw)
    G = np.zeros((N_STATES, n))  # d xm / d x
    G[:, :N_STATES] = np.eye(N_STATES)
    G[IX_U : IX_R + 1, :] = 0.5 * (np.eye(n)[IX_U : IX_R + 1] + Jn)
    F = np.eye(n)
    F[:N_STATES, :] = Fk @ G
    F[IX_U : IX_R + 1, :] = Jn
    xn = np.array(x, dtype=float, copy=True)
    xn[:N_STATES] = xk
    xn[IX_U : IX_R + 1] = nu_new
    # model error: white acceleration noise (continuous WNA discretization, mid-step heading)
    Q = np.zeros((n, n))
    Q[:N_STATES, :N_STATES] = Qk
    if n > N_STATES:
        Q[IX_X1, IX_X1] = Q[IX_X2, IX_X2] = q_extra * dt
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

    def __iter__(self):  # allows `ok, reason = ekf.update_x(...)`
        return iter((self.ok, self.reason))


@dataclass
class SensorStats:
    accepted: int = 0  # fused (including the measurements used for initialization)
    rejected: int = 0  # every rejection: gate + invalid + too old
    gated: int = 0  # rejected by the chi-square gate
    invalid: int = 0  # NaN / inf / bad covariance
    too_old: int = 0  # older than the buffer / before initialization
    duplicate: int = 0  # same sensor, same stamp: ignored (not counted as rejected)
    lockout_recoveries: int = 0  # fused by the lock-out recovery (GATE_LOCKOUT_COUNT; USBL rule)
    pair_recoveries: int = 0  # ... of them by the DVL pair rule (DVL_PAIR_ACCEL_MPS2)
    conflicting: int = 0  # same stamp as a buffered one but a different value (both kept)
    stuck: int = 0  # rejected as a stuck sensor (STUCK_SAMPLES identical readings in a row)
    waiting: int = 0  # arrived before initialization
    last_t: Optional[float] = None  # stamp of the newest measurement seen
    last_reason: str = ''


@dataclass
class _Entry:
    sensor: str
    t: float
    z: np.ndarray
    R: np.ndarray
    status: str = ''  # 'accepted' | 'gated'
    nis: Optional[float] = None
    x: Optional[np.ndarray] = None  # posterior after this measurement
    P: Optional[np.ndarray] = None
    rows: Tuple[int, ...] = ()  # fused components (indices into the sensor's fields)
    recovered: bool = False  # fused by the gate lock-out recovery
    pair: bool = False  # ... by the DVL pair rule
    lock: Optional['UsblLock'] = None  # the USBL lock-out state after this entry

    @property
    def key(self):
        return (self.t, _RANK[self.sensor])


@dataclass(frozen=True)
class UsblLock:
    """USBL lock-out state (immutable: every buffered entry keeps the one after it, so a replay
    restores it exactly). ``cands``: the gated fixes of the current lock-out within the recovery
    window, each (t, innovation y, R, H P H^T of the prior)."""

    run: int = 0  # consecutive gated fixes
    t_lock: Optional[float] = None  # stamp of the first of them
    cands: tuple = ()
    t_alarm: Optional[float] = None  # stamp of the newest gated fix with run >= alarm_count
    alarm_text: str = ''  # what the alarm says (set with t_alarm)
    offset_m: float = 0.0  # |innovation| of the newest gated fix (horizontal when fused)
    why: str = ''  # the recovery's last verdict
    d2_max: float = float('nan')  # the largest pairwise d2 of the last full-window check


def extra_states_reason(extra_states: str, process_model: str) -> Optional[str]:
    """Why these extra states do not go with this process model, or None."""
    if extra_states == EXTRA_CURRENT and process_model != MODEL_AIDED:
        return 'extra_states "current_force" needs process_model "model-aided"'
    if extra_states == EXTRA_BIAS and process_model != KINEMATIC:
        return 'extra_states "ned_velocity_bias" needs process_model "kinematic"'
    return None


class DpEkf(ExtendedKalmanFilter):
    """The suite's navigation filter on filterpy's ExtendedKalmanFilter (see module docstring).

    Parameters: ``accel_sigma`` [3] (m/s^2/sqrt(Hz), body x y z), ``yaw_accel_sigma``
    (rad/s^2/sqrt(Hz)), ``gates`` {sensor: NIS threshold, <= 0 or inf disables},
    ``buffer_s`` (replay horizon), ``init_vel_sigma`` (m/s), ``init_yaw_rate_sigma`` (rad/s),
    ``max_step_s`` (longest single integration step), ``process_model`` (kinematic |
    model-aided), ``vehicle`` (a rov_msgs_py Vehicle or :class:`VehicleModel`; model-aided),
    ``extra_states`` (none | ned_velocity_bias | current_force | dvl_bias), ``extra_sigma``
    (random-walk density of the extra states: m/s/sqrt(s) or N/sqrt(s)), ``init_extra_sigma``
    (their initial standard deviation; None = the per-kind default), ``usbl_recovery`` (the
    USBL lock-out rule below, keys of :data:`DEFAULT_USBL_RECOVERY`).

    USBL lock-out. A USBL fix k whose NIS fails the gate is not fused; with y_k = z_k - H x_k^-
    its innovation against the dead-reckoned prior (DVL + compass + depth since the last fused
    fix), the gated fixes since the last fused one form the lock-out. The filter never follows
    them unless they are a persistent, consistent jump: fix k is fused by the recovery (the
    measured states' covariance widened by y_k y_k, as for the other sensors) only when

    * the lock-out has lasted ``window_s`` (t_k - t_lock >= W; default 20 s, longer than a
      multipath burst) and the gated fixes of the last W seconds, at least ``min_fixes``, span
      at least W (1 - 1 / min_fixes), and
    * every one of them, i, agrees with fix k: d2_ik = r^T C^-1 r <= ``gate`` with
      r = y_k - y_i = (z_k - z_i) - (H x_k^- - H x_i^-) (the fix-to-fix displacement minus the
      dead-reckoned displacement: a stable offset) and C = R_k + R_i + [H P_k^- H^T -
      H P_i^- H^T]+ (the dead reckoning's covariance growth between them).

    A fused fix (inside the gate) ends the lock-out, so a spoofer interleaved with the genuine
    fixes never gets a window, and a ghost that stops before W never gets fused; a USBL outage
    needs no recovery, because the Mahalanobis gate widens with the dead-reckoned covariance.
    The alarm (:meth:`position_alarm`) is raised at ``alarm_count`` consecutive gated fixes and
    held ``alarm_hold_s`` after the last of them. The state (:class:`UsblLock`) is kept per
    buffered entry, so a late fix re-decides the recovery exactly.
    """

    def __init__(
        self,
        accel_sigma=DEFAULT_ACCEL_SIGMA,
        yaw_accel_sigma=DEFAULT_YAW_ACCEL_SIGMA,
        accel_sigma_aided=DEFAULT_ACCEL_SIGMA_AIDED,
        aided_ramp_s: float = DEFAULT_AIDED_RAMP_S,
        gates: Optional[Dict[str, float]] = None,
        buffer_s: float = 3.0,
        init_vel_sigma: float = 0.5,
        init_yaw_rate_sigma: float = 0.1,
        max_step_s: float = 0.1,
        process_model: str = KINEMATIC,
        vehicle=None,
        extra_states: str = EXTRA_NONE,
        extra_sigma: Optional[float] = None,
        init_extra_sigma: Optional[float] = None,
        usbl_recovery: Optional[Dict[str, float]] = None,
    ):
        if process_model not in PROCESS_MODELS:
            raise ValueError(
                f'process_model must be one of {list(PROCESS_MODELS)}, got "{process_model}"'
            )
        if extra_states not in EXTRA_STATES:
            raise ValueError(
                f'extra_states must be one of {list(EXTRA_STATES)}, got "{extra_states}"'
            )
        reason = extra_states_reason(extra_states, process_model)
        if reason:
            raise ValueError(reason)
        self.process_model = process_model
        self.extra_states = extra_states
        self.model = None
        if process_model == MODEL_AIDED:
            if vehicle is None:
                raise ValueError('process_model "model-aided" needs a vehicle')
            self.model = (
                vehicle if isinstance(vehicle, VehicleModel) else VehicleModel.from_vehicle(vehicle)
            )
        self.n = N_STATES + (0 if extra_states == EXTRA_NONE else 2)
        self.labels = STATE_LABELS + EXTRA_LABELS[extra_states]
        super().__init__(dim_x=self.n, dim_z=1)
        self.x = np.zeros(self.n)
        self.P = np.eye(self.n)
        self.set_process_noise(accel_sigma, yaw_accel_sigma, accel_sigma_aided, aided_ramp_s)
        if extra_sigma is None:
            extra_sigma = {EXTRA_BIAS: 0.002, EXTRA_DVL_BIAS: DEFAULT_DVL_BIAS_RW}.get(
                extra_states, 0.5
            )
        if init_extra_sigma is None:
            init_extra_sigma = {EXTRA_BIAS: 0.2, EXTRA_DVL_BIAS: DEFAULT_DVL_BIAS_SIGMA0}.get(
                extra_states, 100.0
            )
        if not (
            math.isfinite(extra_sigma)
            and extra_sigma >= 0
            and math.isfinite(init_extra_sigma)
            and init_extra_sigma > 0
        ):
            raise ValueError('extra_sigma must be >= 0 and init_extra_sigma > 0, finite')
        self._q_extra = float(extra_sigma) ** 2
        self.init_extra_sigma = float(init_extra_sigma)
        self.sensor_cfg: Dict[str, SensorConfig] = {s: SensorConfig() for s in SENSORS}
        self._mask_cache = {}  # fuse mask -> (rows, np.ix_) (_mask_rows)
        self.gates = {s: default_gate(_DIM[s]) for s in SENSORS}
        if gates:
            for s, g in gates.items():
                self.set_gate(s, g)
        self.stuck_samples = dict(STUCK_SAMPLES)
        self._last_z: Dict[str, np.ndarray] = {}
        self._repeats: Dict[str, int] = {}
        self.dvl_pair_recovery = True  # the DVL pair rule (DVL_PAIR_ACCEL_MPS2)
        self.usbl_recovery = dict(DEFAULT_USBL_RECOVERY)
        self.set_usbl_recovery(**(usbl_recovery or {}))
        self.buffer_s = float(buffer_s)
        self.init_vel_sigma = float(init_vel_sigma)
        self.init_yaw_rate_sigma = float(init_yaw_rate_sigma)
        self.max_step_s = float(max_step_s)
        if not (self.max_step_s > 0 and math.isfinite(self.max_step_s)):
            raise ValueError('max_step_s must be > 0')
        self._Hs = {s: np.eye(self.n)[list(_ROWS[s])] for s in SENSORS}
        if extra_states == EXTRA_DVL_BIAS:  # the DVL measures nu + [b_u, b_v, 0]
            self._Hs[DVL][0, IX_X1] = self._Hs[DVL][1, IX_X2] = 1.0
        self.reset()

    # ------------------------------------------------------------------------------------
    # configuration
    # ------------------------------------------------------------------------------------
    def set_process_noise(
        self, accel_sigma, yaw_accel_sigma, accel_sigma_aided=None, aided_ramp_s=None
    ):
        """accel_sigma: body x y z density without DVL (m/s^2/sqrt(Hz)); accel_sigma_aided:
        the density right after a fused DVL sample (capped at accel_sigma; None keeps the
        current value); aided_ramp_s: ramp from one to the other (None keeps it)."""
        a = np.asarray(accel_sigma, dtype=float).reshape(-1)
        if a.size != 3 or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ValueError(f'accel_sigma must be 3 finite values >= 0, got {accel_sigma}')
        if not math.isfinite(yaw_accel_sigma) or yaw_accel_sigma < 0:
            raise ValueError(f'yaw_accel_sigma must be finite and >= 0, got {yaw_accel_sigma}')
        if accel_sigma_aided is None:
            aa = getattr(self, '_sig_aided_set', a)
        else:
            aa = np.asarray(accel_sigma_aided, dtype=float).reshape(-1)
            if aa.size != 3 or not np.all(np.isfinite(aa)) or np.any(aa < 0):
                raise ValueError(
                    f'accel_sigma_aided must be 3 finite values >= 0, got {accel_sigma_aided}'
                )
        ramp = (
            getattr(self, 'aided_ramp_s', DEFAULT_AIDED_RAMP_S)
            if aided_ramp_s is None
            else float(aided_ramp_s)
        )
        if not math.isfinite(ramp) or ramp < 0:
            raise ValueError(f'aided_ramp_s must be finite and >= 0, got {aided_ramp_s}')
        self._q_acc = a**2
        self._q_yaw = float(yaw_accel_sigma) ** 2
        self._sig_acc = a
        self._sig_aided_set = aa
        self._sig_aided = np.minimum(aa, a)
        self.aided_ramp_s = ramp

    def _q_acc_at(self, t0: float) -> np.ndarray:
        """Body acceleration density (variance) for a step starting at t0."""
        ld = self._last_dvl_t
        if ld is None or np.array_equal(self._sig_aided, self._sig_acc):
            return self._q_acc
        T = t0 - ld
        f = 1.0 if self.aided_ramp_s <= 0.0 else min(1.0, max(0.0, T / self.aided_ramp_s))
        if self.aided_ramp_s <= 0.0 and T <= 0.0:
            f = 0.0
        s_ = self._sig_aided + f * (self._sig_acc - self._sig_aided)
        return s_ * s_

    def set_usbl_recovery(
        self, window_s=None, min_fixes=None, gate=None, alarm_count=None, alarm_hold_s=None
    ):
        """The USBL lock-out rule (None keeps a value; see the class docstring): window_s >= 0,
        min_fixes >= 2, gate > 0 (pairwise d2 threshold), alarm_count >= 1, alarm_hold_s >= 0.
        Validated as a whole before anything changes."""
        new = dict(self.usbl_recovery)
        for k, v in (
            ('window_s', window_s),
            ('min_fixes', min_fixes),
            ('gate', gate),
            ('alarm_count', alarm_count),
            ('alarm_hold_s', alarm_hold_s),
        ):
            if v is not None:
                new[k] = float(v)
        ok = (
            all(math.isfinite(v) for v in new.values())
            and new['window_s'] >= 0.0
            and new['min_fixes'] >= 2
            and new['gate'] > 0.0
            and new['alarm_count'] >= 1
            and new['alarm_hold_s'] >= 0.0
        )
        if not ok:
            raise ValueError(
                f'usbl recovery: window_s >= 0, min_fixes >= 2, gate > 0, alarm_count >= 1, '
                f'alarm_hold_s >= 0, all finite; got {new}'
            )
        new['min_fixes'] = int(new['min_fixes'])
        new['alarm_count'] = int(new['alarm_count'])
        self.usbl_recovery = new

    def set_gate(self, sensor: str, threshold: float):
        if sensor not in _DIM:
            raise ValueError(f'unknown sensor "{sensor}"')
        th = float(threshold)
        if math.isnan(th):
            raise ValueError('gate threshold is NaN')
        self.gates[sensor] = math.inf if th <= 0.0 else th

    def configure_sensor(
        self,
        sensor: str,
        enabled: Optional[bool] = None,
        fuse=None,
        sigma=None,
        gate: Optional[float] = None,
        use_message_covariance=None,
    ):
        """Per-sensor settings. ``fuse``: bools per component (at least one true); ``sigma``:
        per-component override (> 0) used instead of the message covariance, or
        ``use_message_covariance=True`` to go back to it; ``gate``: NIS threshold (<= 0
        disables). A fuse mask that changes the fused dimension resets the gate to the 99.9 %
        chi-square value of the new dimension unless ``gate`` is given."""
        if sensor not in _DIM:
            raise ValueError(f'unknown sensor "{sensor}"')
        cfg = self.sensor_cfg[sensor]
        m = _DIM[sensor]
        if fuse is not None:
            f = tuple(bool(v) for v in fuse)
            if len(f) != m or not any(f):
                raise ValueError(f'{sensor}: fuse needs {m} booleans, at least one true')
            old = int(cfg.mask(sensor).sum())
            cfg.fuse = f
            if gate is None and sum(f) != old:
                self.gates[sensor] = default_gate(sum(f))
        if sigma is not None:
            sg = np.asarray(sigma, dtype=float).reshape(-1)
            if sg.size != m or not np.all(np.isfinite(sg)) or np.any(sg <= 0):
                raise ValueError(f'{sensor}: sigma needs {m} finite values > 0')
            cfg.sigma = tuple(float(v) for v in sg)
        if use_message_covariance:
            cfg.sigma = None
        if enabled is not None:
            cfg.enabled = bool(enabled)
        if gate is not None:
            self.set_gate(sensor, gate)

    def reset(self):
        """Back to uninitialized: buffers, pending init data and statistics are cleared."""
        self.initialized = False
        self.t = None  # filter time (stamp of the newest fused measurement)
        self.x = np.zeros(self.n)
        self.P = np.eye(self.n)
        self._entries: List[_Entry] = []
        self._base = None  # (key, x, P): state before the oldest buffered entry
        self._last_dvl_t: Optional[float] = None  # stamp of the last fused DVL sample
        self._base_last_dvl_t: Optional[float] = None  # ... at the buffer base
        self._init_meas: Dict[str, Tuple[float, np.ndarray, np.ndarray]] = {}
        self._init_keys = set()
        self.stats: Dict[str, SensorStats] = {s: SensorStats() for s in SENSORS}
        self._gated_run: Dict[str, int] = {s: 0 for s in SENSORS}  # consecutive gated
        # ... of the entries already pruned from the buffer, per sensor, ending at the base
        self._base_gated_run: Dict[str, int] = {s: 0 for s in SENSORS}
        self._lock = UsblLock()  # USBL lock-out state at the filter time
        self._base_lock = UsblLock()  # ... at the buffer base
        self.n_replays = 0
        self.n_input_replays = 0
        self._in_t: List[float] = []  # achieved-wrench inputs (model-aided), stamp order
        self._in_u: List[np.ndarray] = []
        self.last_input_t: Optional[float] = None

    # ------------------------------------------------------------------------------------
    # inputs (model-aided)
    # ------------------------------------------------------------------------------------
    def add_input(self, t: float, tau4) -> UpdateResult:
        """The achieved body wrench [X, Y, Z, N] from stamp t on (zero-order hold). A stamp
        older than the filter time re-filters from it. Ignored (but accepted) when kinematic."""
        try:
            t = float(t)
            u = np.array(tau4, dtype=float).reshape(-1)
        except (TypeError, ValueError) as e:
            return UpdateResult(False, f'malformed input: {e}', 'input', float('nan'))
        if u.size != 4 or not math.isfinite(t) or not np.all(np.isfinite(u)):
            return UpdateResult(False, 'non-finite or malformed wrench', 'input', t)
        if np.any(np.abs(u) > 1.0e5):
            return UpdateResult(False, 'absurd wrench (> 1e5 N)', 'input', t)
        self.last_input_t = t if self.last_input_t is None else max(self.last_input_t, t)
        if self.model is None:
            return UpdateResult(True, 'ignored (kinematic)', 'input', t)
        i = bisect.bisect_left(self._in_t, t)
        if i < len(self._in_t) and abs(self._in_t[i] - t) <= STAMP_TOL:
            self._in_u[i] = u  # newest value for a stamp wins
        else:
            self._in_t.insert(i, t)
            self._in_u.insert(i, u)
        if self.initialized and t < self.t - STAMP_TOL:
            keys = [b.t for b in self._entries]
            j = bisect.bisect_right(keys, t)
            if j < len(self._entries):
                self._replay_from(j)
                self.n_input_replays += 1
        self._prune_inputs()
        return UpdateResult(True, 'accepted', 'input', t)

    def _input_mean(self, t0: float, t1: float) -> Optional[np.ndarray]:
        """Time-weighted mean of the held input over [t0, t1] (None: no input yet)."""
        ts = self._in_t
        if not ts:
            return None
        j = bisect.bisect_right(ts, t0 + STAMP_TOL) - 1
        if j < 0:
            j = 0  # before the first input: use it
        if j + 1 >= len(ts) or ts[j + 1] >= t1 - STAMP_TOL or t1 <= t0:
            return self._in_u[j]
        acc = np.zeros(4)
        a = t0
        while j < len(ts):
            b = ts[j + 1] if j + 1 < len(ts) else t1
            b = min(b, t1)
            if b > a:
                acc += self._in_u[j] * (b - a)
                a = b
            if a >= t1 - 1e-15:
                break
            j += 1
        return acc / (t1 - t0)

    def _prune_inputs(self):
        if not self._in_t:
            return
        if self.initialized:
            t_keep = self._base[0][0] - self.max_step_s
        else:
            t_keep = self._in_t[-1] - self.buffer_s
        j = bisect.bisect_right(self._in_t, t_keep) - 1
        if j > 0:
            del self._in_t[:j]
            del self._in_u[:j]

    # ------------------------------------------------------------------------------------
    # prediction
    # ------------------------------------------------------------------------------------
    def predict_x(self, u=0):  # filterpy hook: the nonlinear state propagation
        self.x = self._x_next

    def _step(self, x, t0, h):
        tau = self._input_mean(t0, t0 + h) if self.model is not None else None
        return general_step(
            x, h, self._q_acc_at(t0), self._q_yaw, self.extra_states, self._q_extra, self.model, tau
        )

    def _propagate(self, x, P, dt, t0=None):
        """Pure propagation (x, P) over dt >= 0 from time t0 in steps <= max_step_s."""
        t0 = self.t if t0 is None else t0
        n = max(1, int(math.ceil(dt / self.max_step_s - 1e-9)))
        h = dt / n
        for k in range(n):
            x, F, Q = self._step(x, t0 + k * h, h)
            P = np.dot(F, P).dot(F.T) + Q
        return x, P

    def _predict(self, t: float):
        """Advance the filter itself to t (t >= self.t) through filterpy's predict()."""
        dt = t - self.t
        if dt > 0.0:
            n = max(1, int(math.ceil(dt / self.max_step_s - 1e-9)))
            h = dt / n
            t0 = self.t
            for k in range(n):
                self._x_next, self.F, self.Q = self._step(self.x, t0 + k * h, h)
                self.predict()  # x = x_next; P = F P F' + Q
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
    # covariance health
    # ------------------------------------------------------------------------------------
    def covariance_health(self, P=None) -> Dict[str, float]:
        """trace, max sigma (position / heading / velocity), min eigenvalue, asymmetry and
        a verdict ``ok`` (finite, symmetric, positive definite)."""
        P = self.P if P is None else P
        finite = bool(np.all(np.isfinite(P)))
        out = {
            'finite': finite,
            'trace': float('nan'),
            'min_eig': float('nan'),
            'asym': float('nan'),
            'sigma_h_m': float('nan'),
            'sigma_d_m': float('nan'),
            'sigma_psi_deg': float('nan'),
            'sigma_vel_mps': float('nan'),
            'cond': float('nan'),
            'ok': False,
        }
        if not finite:
            return out
        d = np.diag(P)
        ev = np.linalg.eigvalsh(0.5 * (P + P.T))
        out.update(
            trace=float(np.trace(P)),
            min_eig=float(ev[0]),
            asym=float(np.max(np.abs(P - P.T))),
            sigma_h_m=float(math.sqrt(max(d[IX_N], 0.0) + max(d[IX_E], 0.0))),
            sigma_d_m=float(math.sqrt(max(d[IX_D], 0.0))),
            sigma_psi_deg=float(math.degrees(math.sqrt(max(d[IX_PSI], 0.0)))),
            sigma_vel_mps=float(math.sqrt(max(np.max(d[IX_U : IX_W + 1]), 0.0))),
            cond=float(ev[-1] / ev[0]) if ev[0] > 0 else float('inf'),
        )
        out['ok'] = bool(
            ev[0] > 0.0 and out['asym'] <= 1e-9 * max(1.0, out['trace']) and np.all(d > 0.0)
        )
        return out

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
        return self._add(COMPASS, t, [psi], [[var]] if np.ndim(var) == 0 else var)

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
        cfg = self.sensor_cfg[sensor]
        if cfg.sigma is not None:  # noise override instead of the message's
            R = np.diag(np.asarray(cfg.sigma, dtype=float) ** 2)
        R = 0.5 * (R + R.T)
        if (R[0, 0] <= 0.0) if m == 1 else (np.min(np.linalg.eigvalsh(R)) <= 0.0):
            return 'covariance is not positive definite'
        if np.max(np.diag(R)) > MAX_VARIANCE:
            return f'absurd covariance (variance {np.max(np.diag(R)):.3g} > {MAX_VARIANCE:g})'
        lim = LIMITS[sensor]
        if np.max(np.abs(z)) > lim:
            return f'absurd measurement {np.array2string(z, precision=3)} (|value| > {lim:g})'
        if sensor == COMPASS:
            z[0] = wrap(z[0])
        return t, z, R

    def _add(self, sensor, t, z, R) -> UpdateResult:
        st = self.stats[sensor]
        v = self._validate(sensor, t, z, R)
        if isinstance(v, str):
            return self._reject(st, sensor, t, v, 'invalid')
        t, z, R = v
        n_stuck = self.stuck_samples.get(sensor, 0)
        if n_stuck:
            last = self._last_z.get(sensor)
            same = last is not None and np.array_equal(last, z)
            self._repeats[sensor] = self._repeats.get(sensor, 0) + 1 if same else 0
            self._last_z[sensor] = z.copy()
            if self._repeats[sensor] + 1 >= n_stuck:
                return self._reject(
                    st,
                    sensor,
                    t,
                    f'{sensor} stuck: {self._repeats[sensor] + 1} identical readings in a row '
                    f'({np.array2string(z, precision=4)}); rejected until it changes',
                    'stuck',
                )
        if not self.sensor_cfg[sensor].enabled:
            st.last_reason = f'{sensor} disabled by configuration'
            return UpdateResult(False, st.last_reason, sensor, t)
        st.last_t = t if st.last_t is None else max(st.last_t, t)
        if not self.initialized:
            return self._try_initialize(sensor, t, z, R)

        mask = self.sensor_cfg[sensor].mask(sensor)
        rows, ix = self._mask_rows(mask)
        e = _Entry(sensor, t, z[mask], R[ix], rows=rows)
        key = e.key
        if key <= self._base[0]:
            return self._reject(
                st,
                sensor,
                t,
                f'stamp {t:.3f} is older than the buffer (starts at {self._base[0][0]:.3f})',
                'too_old',
            )
        ents = self._entries
        late = bool(ents) and key < ents[-1].key
        if key in self._init_keys or self._is_duplicate(e):
            return self._reject(
                st, sensor, t, f'duplicate {sensor} at {t:.3f}: ignored', 'duplicate'
            )
        if late:
            i = bisect.bisect_right([b.key for b in ents], key)
        else:
            i = len(ents)
        if not late:
            self._predict(t)
            self._fuse(e)
            self._entries.append(e)
        else:  # late: roll back and re-filter
            self._entries.insert(i, e)
            self._replay_from(i)
            self.n_replays += 1
        self._prune()
        r = UpdateResult(
            e.status == 'accepted',
            'accepted' if e.status == 'accepted' else self._gate_reason(e),
            sensor,
            t,
            e.nis,
        )
        if late:
            r.reason += ' (late: re-filtered)'
        st.last_reason = r.reason
        return r

    def _mask_rows(self, mask):
        """(rows, np.ix_ index) of a sensor's component mask, cached by its value."""
        key = mask.tobytes()
        hit = self._mask_cache.get(key)
        if hit is None:
            rows = tuple(int(i) for i in np.flatnonzero(mask))
            hit = self._mask_cache[key] = (rows, np.ix_(mask, mask))
        return hit

    def _is_duplicate(self, e: _Entry) -> bool:
        """Same sensor, same stamp and same value already buffered (scans back only as far as
        needed). The same stamp with a different value is no repeat but a second source (a
        spoofer stamping on the sensor's clock): both are kept and gated on their own, and
        counted as ``conflicting``, so a fix cannot be suppressed by sending another first."""
        same_stamp = False
        for b in reversed(self._entries):
            if b.t < e.t - STAMP_TOL:  # stamp order: nothing older can match
                break
            if b.sensor == e.sensor and abs(b.t - e.t) <= STAMP_TOL:
                if b.z.shape == e.z.shape and np.array_equal(b.z, e.z):
                    return True
                same_stamp = True
        if same_stamp:
            self.stats[e.sensor].conflicting += 1
        return False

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
            self._count(e, -1)  # replay: undo the previous decision
        H = self._Hs[e.sensor][list(e.rows)]
        hx = H @ self.x
        y = e.z - hx
        if e.sensor == COMPASS:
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
        gated = not nis <= self.gates[e.sensor]
        pair = False  # fused by the DVL pair rule
        if e.sensor == USBL:
            lockout = self._usbl_lock_step(e, y, S - e.R, gated)
        else:
            counted = self._gated_run[e.sensor] >= GATE_LOCKOUT_COUNT.get(e.sensor, 10**9)
            pair = (
                gated
                and not counted
                and e.sensor == DVL
                and self.dvl_pair_recovery
                and self._gated_run[DVL] >= 1
                and self._dvl_pair_agrees(e)
            )
            lockout = gated and (counted or pair)
        if gated and not lockout:
            e.status = 'gated'
            self._gated_run[e.sensor] += 1
        else:
            if lockout:  # widen the measured states, then fuse
                # only the vehicle states: a DVL locked out by a sudden velocity change must
                # not make its slow bias states absorb that change (their random walk would
                # then take minutes to unlearn it)
                Hy = H.T @ (y * y)
                Hy[N_STATES:] = 0.0
                if e.sensor == DVL and self._last_dvl_t is not None:
                    # while the DVL was locked out the position was not DVL-propagated: it
                    # integrated the wrong velocity for T s, so widen it by that much as well
                    # (else the USBL, rightly disagreeing, would be locked out in turn)
                    T = max(0.0, e.t - self._last_dvl_t)
                    yv = np.zeros(3)
                    yv[list(e.rows)] = y
                    c, s_ = math.cos(self.x[IX_PSI]), math.sin(self.x[IX_PSI])
                    dp = T * np.array([c * yv[0] - s_ * yv[1], s_ * yv[0] + c * yv[1], yv[2]])
                    Hy[IX_N : IX_D + 1] += dp * dp
                self.P = self.P + np.diag(Hy)
                e.recovered = True
                self.stats[e.sensor].lockout_recoveries += 1
                if pair:
                    e.pair = True
                    self.stats[e.sensor].pair_recoveries += 1
            e.status = 'accepted'
            self._gated_run[e.sensor] = 0
            self.update(
                e.z, HJacobian=lambda _x, H=H: H, Hx=lambda x, H=H: H @ x, R=e.R, residual=residual
            )
            self.x[IX_PSI] = wrap(self.x[IX_PSI])
            self.P = 0.5 * (self.P + self.P.T)
        self._count(e, +1)
        if e.sensor == DVL and e.status == 'accepted':
            self._last_dvl_t = e.t
        e.x, e.P = self.x.copy(), self.P.copy()
        e.lock = self._lock

    def _dvl_pair_agrees(self, e: _Entry) -> bool:
        """The DVL pair rule (DVL_PAIR_ACCEL_MPS2): e and the DVL sample before it (gated)
        agree with each other."""
        ents = self._entries  # e is in them when replayed, not yet when fused in order
        end = next((i for i in range(len(ents) - 1, -1, -1) if ents[i] is e), len(ents))
        prev = next((b for b in reversed(ents[:end]) if b.sensor == DVL), None)
        if prev is None or prev.status != 'gated' or prev.rows != e.rows:
            return False
        dt = max(0.0, e.t - prev.t)
        C = e.R + prev.R + np.eye(len(e.rows)) * (DVL_PAIR_ACCEL_MPS2 * dt) ** 2
        r = e.z - prev.z
        try:
            d2 = float(r @ np.linalg.solve(C, r))
        except np.linalg.LinAlgError:
            return False
        return d2 <= self.gates[DVL]

    def _usbl_lock_step(self, e: _Entry, y, hph, gated: bool) -> bool:
        """Advance the USBL lock-out state by fix e (innovation y, prior H P H^T); True when
        this gated fix ends the lock-out (the recovery fuses it). See the class docstring."""
        L, cfg = self._lock, self.usbl_recovery
        if not gated:
            if L.run or L.cands:
                self._lock = UsblLock(t_alarm=L.t_alarm, alarm_text=L.alarm_text, why='fused')
            return False
        ne = [i for i, r in enumerate(e.rows) if r < 2]
        off = float(np.linalg.norm(y[ne] if len(ne) == 2 else y))
        run = L.run + 1
        t_lock = e.t if L.run == 0 else L.t_lock
        W = cfg['window_s']
        t0 = e.t - W - STAMP_TOL
        cands = tuple(c for c in L.cands if c[0] >= t0 and c[1].shape == y.shape) + (
            (e.t, y.copy(), e.R.copy(), np.array(hph, dtype=float)),
        )
        dur = e.t - t_lock
        n_min = cfg['min_fixes']
        span = e.t - cands[0][0]  # the window must be covered, not 5 fixes after a silence
        recover, d2max = False, float('nan')
        if dur < W - STAMP_TOL or len(cands) < n_min or span < W * (1.0 - 1.0 / n_min) - STAMP_TOL:
            why = (
                f'waiting: locked out {dur:.1f} of {W:.0f} s, {len(cands)} of {n_min} fixes '
                f'in the window'
            )
        else:
            d2 = _pairwise_d2(cands)
            d2max = float(np.max(d2))
            recover = d2max <= cfg['gate']
            why = (
                f'recovered: {len(cands)} fixes over {W:.0f} s consistent with the dead-reckoned '
                f'motion (d2 <= {d2max:.1f})'
                if recover
                else f'inconsistent: fix-to-fix motion contradicts the dead reckoning '
                f'(d2 {d2max:.1f} > {cfg["gate"]:.1f})'
            )
        t_alarm, text = L.t_alarm, L.alarm_text
        if run >= cfg['alarm_count']:
            t_alarm = e.t
            text = (
                f'USBL rejected: {run} fixes in a row over {dur:.1f} s, {off:.1f} m from the '
                f'dead-reckoned estimate ({why})'
            )
        if recover:
            self._lock = UsblLock(t_alarm=t_alarm, alarm_text=text, why=why, d2_max=d2max)
        else:
            self._lock = UsblLock(run, t_lock, cands, t_alarm, text, off, why, d2max)
        return recover

    def stuck(self) -> List[str]:
        """The sensors whose last readings were rejected as stuck (STUCK_SAMPLES)."""
        return [s for s, n in self.stuck_samples.items() if n and self._repeats.get(s, 0) + 1 >= n]

    def position_alarm(self) -> Dict[str, object]:
        """The USBL alarm at the filter time: ``active`` while alarm_count or more fixes in a row
        are rejected and for alarm_hold_s after the last of them (so a spoofer interleaved with
        the genuine fixes keeps it raised); ``locked_out`` / ``fixes`` / ``duration_s`` /
        ``offset_m`` / ``verdict``: the current lock-out; ``reason``: the alarm's text."""
        L, cfg = self._lock, self.usbl_recovery
        t = self.t if self.t is not None else 0.0
        held = L.t_alarm is not None and t - L.t_alarm <= cfg['alarm_hold_s'] + STAMP_TOL
        active = bool(self.initialized and (L.run >= cfg['alarm_count'] or held))
        return dict(
            active=active,
            reason=L.alarm_text if active else '',
            locked_out=L.run > 0,
            fixes=L.run,
            duration_s=(t - L.t_lock) if L.t_lock is not None else 0.0,
            offset_m=L.offset_m if L.run else 0.0,
            verdict=L.why,
        )

    def _replay_from(self, i: int):
        if i == 0:
            key, x, P = self._base
            t0 = key[0]
        else:
            prev = self._entries[i - 1]
            t0, x, P = prev.t, prev.x, prev.P
        self.x, self.P, self.t = x.copy(), P.copy(), t0
        self._lock = self._base_lock if i == 0 else self._entries[i - 1].lock
        for s_ in SENSORS:  # consecutive gated runs up to the replay point
            run = 0
            for b in reversed(self._entries[:i]):
                if b.sensor != s_:
                    continue
                if b.status != 'gated':
                    break
                run += 1
            else:  # gated back to the buffer base: go on there
                run += self._base_gated_run[s_]
            self._gated_run[s_] = run
        for b in self._entries[i:]:  # their recoveries are re-decided now
            if b.recovered:
                self.stats[b.sensor].lockout_recoveries -= 1
                b.recovered = False
            if b.pair:
                self.stats[b.sensor].pair_recoveries -= 1
                b.pair = False
        self._last_dvl_t = self._base_last_dvl_t
        for b in reversed(self._entries[:i]):
            if b.sensor == DVL and b.status == 'accepted':
                self._last_dvl_t = b.t
                break
        for e in self._entries[i:]:
            self._predict(e.t)
            self._fuse(e)

    def _prune(self):
        horizon = self.t - self.buffer_s
        while len(self._entries) > 1 and self._entries[0].t < horizon:
            e = self._entries.pop(0)
            self._base = (e.key, e.x, e.P)
            self._base_lock = e.lock
            if e.sensor == DVL and e.status == 'accepted':
                self._base_last_dvl_t = e.t
            if e.status == 'gated':
                self._base_gated_run[e.sensor] += 1
            elif e.status == 'accepted':
                self._base_gated_run[e.sensor] = 0
        self._init_keys = {k for k in self._init_keys if k[0] >= horizon}
        self._prune_inputs()

    def _try_initialize(self, sensor, t, z, R) -> UpdateResult:
        st = self.stats[sensor]
        if sensor == DVL:
            return self._reject(
                st, sensor, t, 'not initialized: waiting for USBL and compass', 'waiting'
            )
        old = self._init_meas.get(sensor)
        if old is not None and abs(old[0] - t) <= STAMP_TOL:
            return self._reject(
                st, sensor, t, f'duplicate {sensor} at {t:.3f}: ignored', 'duplicate'
            )
        if old is None or t >= old[0]:
            self._init_meas[sensor] = (t, z, R)
        if USBL not in self._init_meas or COMPASS not in self._init_meas:
            missing = [s for s in (USBL, COMPASS) if s not in self._init_meas]
            return self._reject(
                st, sensor, t, 'not initialized: waiting for ' + ' and '.join(missing), 'waiting'
            )
        tu, pu, Ru = self._init_meas[USBL]
        th, ph, Rh = self._init_meas[COMPASS]
        t0 = max(tu, th)
        x = np.zeros(self.n)
        P = np.zeros((self.n, self.n))
        x[0:3] = pu
        P[0:3, 0:3] = Ru
        used = [(USBL, tu), (COMPASS, th)]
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
            P[i, i] = self.init_vel_sigma**2
        P[IX_R, IX_R] = self.init_yaw_rate_sigma**2
        for i in range(N_STATES, self.n):
            P[i, i] = self.init_extra_sigma**2
        self.x, self.P, self.t = x, P, t0
        self._base = ((t0, -1), x.copy(), P.copy())
        self._entries = []
        self._base_gated_run = {s: 0 for s in SENSORS}
        self._lock = self._base_lock = UsblLock()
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
        return {
            s: {
                'accepted': v.accepted,
                'rejected': v.rejected,
                'gated': v.gated,
                'invalid': v.invalid,
                'too_old': v.too_old,
                'duplicate': v.duplicate,
                'waiting': v.waiting,
                'lockout_recoveries': v.lockout_recoveries,
                'pair_recoveries': v.pair_recoveries,
            }
            for s, v in self.stats.items()
        }


def _pairwise_d2(cands) -> np.ndarray:
    """d2 of every candidate fix i against the newest k: r = y_k - y_i, the fix-to-fix
    displacement minus the dead-reckoned one, with covariance R_k + R_i + [H P_k H^T - H P_i H^T]+
    (the dead reckoning's growth between them, negative eigenvalues clipped)."""
    Y = np.array([c[1] for c in cands])
    Rs = np.array([c[2] for c in cands])
    Hs = np.array([c[3] for c in cands])
    r = Y[-1] - Y[:-1]
    w, V = np.linalg.eigh(0.5 * (Hs[-1] - Hs[:-1] + np.swapaxes(Hs[-1] - Hs[:-1], 1, 2)))
    grow = np.einsum('nij,nj,nkj->nik', V, np.maximum(w, 0.0), V)
    C = Rs[-1] + Rs[:-1] + grow
    return np.einsum('ni,ni->n', r, np.linalg.solve(C, r[..., None])[..., 0])


def _heading_residual(a, b):
    y = np.subtract(a, b)
    y[0] = wrap(y[0])
    return y
