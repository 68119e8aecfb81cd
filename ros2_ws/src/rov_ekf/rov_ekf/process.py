"""The EKF's process models (pure): one prediction step -> (x_new, F, Q), and the prediction
over a time span in steps of at most ``max_step_s``.

Kinematic (4 DOF, paper eq. 1): ``eta_dot = J(psi) nu`` with ``J = blockdiag(R_z(psi), 1)`` and
``nu`` constant, driven by continuous white acceleration noise (spectral densities
``accel_sigma**2`` per body axis and ``yaw_accel_sigma**2``). For constant ``nu`` the step is
integrated in closed form (exact for any dt; rotation over the step included):

    dN, dE = dt * sinc(r dt / 2) * R_z(psi + r dt / 2) [u, v]

and F is the exact Jacobian of that map. Q is the continuous white-noise-acceleration
discretisation, with the body-frame noise rotated by the mid-step heading.

The vehicle's acceleration is not white but correlated over seconds, so the white density that
matches it depends on the horizon (docs/results/ekf.md, "Process noise"): the body density
depends on the time T since the last fused DVL sample, ``accel_sigma_aided`` at T = 0 ramping
linearly to ``accel_sigma`` at T = ``aided_ramp_s`` (:class:`ProcessNoise`);
``accel_sigma_aided >= accel_sigma`` switches it off.

Model-aided (paper eq. 2): ``M nu_dot = tau + J(psi)^T tau_c - D_l nu - D_n |nu| nu - g`` driven
by the achieved wrench (zero-order hold, time-averaged over each step, kept in a stamped
:class:`InputBuffer` so that a replay uses the inputs of its time); the damping is integrated
with an exponential (exact for the linearized damping, stable for any step).
"""

import bisect
import math
from typing import Optional

import numpy as np

from rov_ekf.layout import (
    EXTRA_BIAS,
    EXTRA_CURRENT,
    EXTRA_DVL_BIAS,
    EXTRA_NONE,
    IX_E,
    IX_N,
    IX_PSI,
    IX_R,
    IX_U,
    IX_X1,
    IX_X2,
    N_STATES,
    STAMP_TOL,
)
from rov_msgs_py.jit import njit
from rov_msgs_py.jit import wrap_angle as jit_wrap

KINEMATIC = 'kinematic'
MODEL_AIDED = 'model-aided'
PROCESS_MODELS = (KINEMATIC, MODEL_AIDED)

#: dvl_bias defaults: bias random walk (m/s/sqrt(s)) and initial sigma (m/s); how they were
#: chosen and what they give: docs/results/ekf.md ("DVL bias states")
DEFAULT_DVL_BIAS_RW = 2e-4
DEFAULT_DVL_BIAS_SIGMA0 = 0.003

#: default kinematic process noise (white acceleration densities, body x y z in m/s^2/sqrt(Hz),
#: yaw in rad/s^2/sqrt(Hz)), from the truth's velocity increments over the horizons that matter
#: (docs/results/ekf.md, "Process noise"; z stays 0.05 for the live heave motion); config/ekf.yaml
#: and the node's parameters use the same values
DEFAULT_ACCEL_SIGMA = (0.04, 0.04, 0.05)
DEFAULT_YAW_ACCEL_SIGMA = 0.016
#: the body acceleration density while the velocity is observed by the DVL (the truth's
#: 0.5 s-horizon value), and the time over which it ramps up to DEFAULT_ACCEL_SIGMA after the
#: last fused DVL sample
DEFAULT_ACCEL_SIGMA_AIDED = (0.015, 0.015, 0.05)
DEFAULT_AIDED_RAMP_S = 2.0
#: those defaults as DpEkf keyword arguments
DEFAULT_PROCESS_NOISE = dict(
    accel_sigma=DEFAULT_ACCEL_SIGMA,
    yaw_accel_sigma=DEFAULT_YAW_ACCEL_SIGMA,
    accel_sigma_aided=DEFAULT_ACCEL_SIGMA_AIDED,
    aided_ramp_s=DEFAULT_AIDED_RAMP_S,
)


def extra_states_reason(extra_states: str, process_model: str) -> Optional[str]:
    """Why these extra states do not go with this process model, or None."""
    if extra_states == EXTRA_CURRENT and process_model != MODEL_AIDED:
        return 'extra_states "current_force" needs process_model "model-aided"'
    if extra_states == EXTRA_BIAS and process_model != KINEMATIC:
        return 'extra_states "ned_velocity_bias" needs process_model "kinematic"'
    return None


def extra_noise(extra_states: str, extra_sigma=None, init_extra_sigma=None):
    """-> (random-walk density, initial sigma) of the extra states, None = the per-kind default;
    ValueError unless finite, density >= 0 and sigma > 0."""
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
    return float(extra_sigma), float(init_extra_sigma)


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


@njit
def _transition_extra(x, dt, q_n, q_e, q_d, q_yaw, q_x):
    """:func:`_transition` of the 8 vehicle states of x, the extra states (after them) a
    random walk of density q_x: what general_step assembles for extra states that the
    kinematics do not see (``dvl_bias``)."""
    xk, Fk, Qk = _transition(x[:8], dt, q_n, q_e, q_d, q_yaw)
    n = x.shape[0]
    xn = x.copy()
    xn[:8] = xk
    F = np.eye(n)
    F[:8, :8] = Fk
    Q = np.zeros((n, n))
    Q[:8, :8] = Qk
    qx = q_x * dt
    for i in range(8, n):
        Q[i, i] = qx
    return xn, F, Q


def warm_up():
    """Compile (or load from numba's cache) the filter's kernels now: a node calls this while it
    starts, so that the first prediction on the running graph does not stall its process for
    the JIT (in --multiprocess the simulator would run ahead of a stalled EKF)."""
    transition(np.zeros(N_STATES), 0.02, np.ones(3), 1.0)
    _transition_extra(np.zeros(N_STATES + 2), 0.02, 1.0, 1.0, 1.0, 1.0, 1.0)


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
        if n > N_STATES and extra != EXTRA_BIAS:  # the same assembly, compiled
            return _transition_extra(
                np.asarray(x, dtype=float), float(dt), float(q_acc[0]), float(q_acc[1]),
                float(q_acc[2]), float(q_yaw), float(q_extra),
            )  # fmt: skip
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


class ProcessNoise:
    """The white acceleration densities: body x y z without DVL (``sig_acc``), right after a
    fused DVL sample (``sig_aided``, capped at sig_acc), the ramp between them, and yaw."""

    def __init__(self):
        self.sig_aided_set = None  # as given (before the cap)
        self.aided_ramp_s = DEFAULT_AIDED_RAMP_S

    def set(self, accel_sigma, yaw_accel_sigma, accel_sigma_aided=None, aided_ramp_s=None):
        """Validated as a whole before anything changes; None keeps the aided density / ramp
        (the aided density defaults to accel_sigma)."""
        a = np.asarray(accel_sigma, dtype=float).reshape(-1)
        if a.size != 3 or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ValueError(f'accel_sigma must be 3 finite values >= 0, got {accel_sigma}')
        if not math.isfinite(yaw_accel_sigma) or yaw_accel_sigma < 0:
            raise ValueError(f'yaw_accel_sigma must be finite and >= 0, got {yaw_accel_sigma}')
        if accel_sigma_aided is None:
            aa = a if self.sig_aided_set is None else self.sig_aided_set
        else:
            aa = np.asarray(accel_sigma_aided, dtype=float).reshape(-1)
            if aa.size != 3 or not np.all(np.isfinite(aa)) or np.any(aa < 0):
                raise ValueError(
                    f'accel_sigma_aided must be 3 finite values >= 0, got {accel_sigma_aided}'
                )
        ramp = self.aided_ramp_s if aided_ramp_s is None else float(aided_ramp_s)
        if not math.isfinite(ramp) or ramp < 0:
            raise ValueError(f'aided_ramp_s must be finite and >= 0, got {aided_ramp_s}')
        self.q_acc = a**2
        self.q_yaw = float(yaw_accel_sigma) ** 2
        self.sig_acc = a
        self.sig_aided_set = aa
        self.sig_aided = np.minimum(aa, a)
        self.aided_ramp_s = ramp
        self._no_ramp = bool(np.array_equal(self.sig_aided, self.sig_acc))
        self._sig_pairs = tuple(zip(self.sig_aided.tolist(), self.sig_acc.tolist()))
        self._q_acc_values = tuple(self.q_acc.tolist())

    def q_acc_at(self, t0: float, last_dvl_t: Optional[float]) -> np.ndarray:
        """Body acceleration density (variance) for a step starting at t0 (each component in
        scalar arithmetic: the same operations as on the arrays)."""
        q = self.q_acc_values(t0, last_dvl_t)
        return self.q_acc if q is self._q_acc_values else np.array(q)

    def q_acc_values(self, t0: float, last_dvl_t: Optional[float]):
        """:meth:`q_acc_at` as a tuple of floats (the kernels' arguments)."""
        ld = last_dvl_t
        if ld is None or self._no_ramp:
            return self._q_acc_values
        T = t0 - ld
        ramp = self.aided_ramp_s
        f = 1.0 if ramp <= 0.0 else min(1.0, max(0.0, T / ramp))
        if ramp <= 0.0 and T <= 0.0:
            f = 0.0
        (l0, h0), (l1, h1), (l2, h2) = self._sig_pairs
        s0, s1, s2 = l0 + f * (h0 - l0), l1 + f * (h1 - l1), l2 + f * (h2 - l2)
        return (s0 * s0, s1 * s1, s2 * s2)


class InputBuffer:
    """The achieved body wrench [X, Y, Z, N] (model-aided), a zero-order hold in stamp order."""

    def __init__(self):
        self.t = []
        self.u = []

    def add(self, t: float, u: np.ndarray):
        i = bisect.bisect_left(self.t, t)
        if i < len(self.t) and abs(self.t[i] - t) <= STAMP_TOL:
            self.u[i] = u  # newest value for a stamp wins
        else:
            self.t.insert(i, t)
            self.u.insert(i, u)

    def mean(self, t0: float, t1: float) -> Optional[np.ndarray]:
        """Time-weighted mean of the held input over [t0, t1] (None: no input yet)."""
        ts = self.t
        if not ts:
            return None
        j = bisect.bisect_right(ts, t0 + STAMP_TOL) - 1
        if j < 0:
            j = 0  # before the first input: use it
        if j + 1 >= len(ts) or ts[j + 1] >= t1 - STAMP_TOL or t1 <= t0:
            return self.u[j]
        acc = np.zeros(4)
        a = t0
        while j < len(ts):
            b = ts[j + 1] if j + 1 < len(ts) else t1
            b = min(b, t1)
            if b > a:
                acc += self.u[j] * (b - a)
                a = b
            if a >= t1 - 1e-15:
                break
            j += 1
        return acc / (t1 - t0)

    def prune(self, t_keep: float):
        """Drop the inputs superseded before t_keep (the one holding at t_keep stays)."""
        j = bisect.bisect_right(self.t, t_keep) - 1
        if j > 0:
            del self.t[:j]
            del self.u[:j]


class ProcessModel:
    """A configured process model: ``steps`` / ``propagate`` predict over a span in equal steps
    of at most ``max_step_s``; ``last_dvl_t`` (the stamp of the last fused DVL sample) selects
    the process noise of each step."""

    def __init__(self, kind, extra_states, model, noise: ProcessNoise, q_extra, max_step_s):
        self.kind = kind
        self.extra_states = extra_states
        self.model = model  # VehicleModel (model-aided) or None
        self.noise = noise
        self.q_extra = q_extra
        self.max_step_s = float(max_step_s)
        if not (self.max_step_s > 0 and math.isfinite(self.max_step_s)):
            raise ValueError('max_step_s must be > 0')
        self.inputs = InputBuffer()
        # the filter's extra states that the kinematics do not see: one compiled kernel
        self._compiled_extra = extra_states not in (EXTRA_NONE, EXTRA_BIAS)

    def step(self, x, t0, h, last_dvl_t):
        q_acc = self.noise.q_acc_values(t0, last_dvl_t)
        if self.model is None and self._compiled_extra:  # general_step's compiled case
            q_n, q_e, q_d = q_acc
            return _transition_extra(x, h, q_n, q_e, q_d, self.noise.q_yaw, self.q_extra)
        tau = self.inputs.mean(t0, t0 + h) if self.model is not None else None
        return general_step(
            x, h, q_acc, self.noise.q_yaw, self.extra_states, self.q_extra, self.model, tau
        )

    def steps(self, x, t0, dt, last_dvl_t):
        """The steps (x_new, F, Q) from x at t0 over dt > 0, each from the state before it (one
        step, the usual case: a tuple of it)."""
        n = max(1, int(math.ceil(dt / self.max_step_s - 1e-9)))
        h = dt / n
        if n == 1:
            return (self.step(x, t0 + 0 * h, h, last_dvl_t),)
        return self._steps(x, t0, h, n, last_dvl_t)

    def _steps(self, x, t0, h, n, last_dvl_t):
        for k in range(n):
            x, F, Q = self.step(x, t0 + k * h, h, last_dvl_t)
            yield x, F, Q

    def propagate(self, x, P, t0, dt, last_dvl_t):
        """(x, P) at t0 + dt (dt > 0), the filter's own prediction without the filter."""
        for x_k, F, Q in self.steps(x, t0, dt, last_dvl_t):
            P = np.dot(F, P).dot(F.T) + Q
            x = x_k
        return x, P
