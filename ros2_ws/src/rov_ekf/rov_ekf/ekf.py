"""Asynchronous, delay-tolerant EKF for an ROV (pure: numpy / scipy / filterpy, no ROS).

:class:`DpEkf` is filterpy's ExtendedKalmanFilter (it holds x and P and does every predict and
update) composed with the filter's jobs, one pure module each:

* ``rov_ekf.layout``: sensor ids, the state layout, the measurement matrices;
* ``rov_ekf.process``: the process models (kinematic, paper eq. 1; model-aided, eq. 2), their
  noise and the achieved-wrench input buffer;
* ``rov_ekf.checks``: input validation, per-sensor settings, stuck sensors;
* ``rov_ekf.history``: the measurement history and the replay point of a late stamp;
* ``rov_ekf.lockout``: gate lock-out recovery, the DVL pair rule, the USBL lock-out (spoof)
  state machine and its position alarm;
* ``rov_ekf.stats``: the outcome of an update, per-sensor counters, covariance health;
* ``rov_ekf.initial``: the initial state from the first USBL fix and compass heading.

Measurements (each with its own time stamp, in any arrival order):

* ``update_usbl(t, pos3, R3)``  - N, E, D in map_ned (D weighted by its given variance)
* ``update_dvl(t, v3, R3)``     - u, v, w in the body frame
* ``update_depth(t, d, var)``   - D
* ``update_heading(t, psi, var)`` - psi (sensor ``compass``), residual wrapped to (-pi, pi]

Selectable extensions (constructor arguments):

* ``process_model='model-aided'``: the body velocities follow the vehicle model driven by the
  achieved wrench (``add_input(t, tau4)``); the white acceleration noise then only covers the
  model error.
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
covariance), the NIS gate. Each update returns an :class:`UpdateResult` (truthy if fused) with
a reason.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from numpy.linalg import _umath_linalg

from rov_ekf.checks import (
    LIMITS,
    MAX_VARIANCE,
    STUCK_SAMPLES,
    SensorConfig,
    StuckDetector,
    default_gate,
    validate,
    validate_input,
    validate_scalar,
    validate_vector,
)
from rov_ekf.history import Entry, History
from rov_ekf.initial import Initializer
from rov_ekf.layout import (
    COMPASS,
    DEPTH,
    DIM,
    DVL,
    EXTRA_BIAS,
    EXTRA_CURRENT,
    EXTRA_DVL_BIAS,
    EXTRA_LABELS,
    EXTRA_NONE,
    EXTRA_STATES,
    IX_D,
    IX_E,
    IX_N,
    IX_PSI,
    IX_R,
    IX_U,
    IX_V,
    IX_W,
    IX_X1,
    IX_X2,
    N_STATES,
    RANK,
    SENSORS,
    STAMP_TOL,
    STATE_LABELS,
    USBL,
    measurement_matrices,
    n_states,
)
from rov_ekf.lockout import (
    DEFAULT_USBL_RECOVERY,
    DVL_PAIR_ACCEL_MPS2,
    GATE_LOCKOUT_COUNT,
    Lockout,
    UsblLock,
    usbl_recovery_config,
    widening,
)
from rov_ekf.process import (
    DEFAULT_ACCEL_SIGMA,
    DEFAULT_ACCEL_SIGMA_AIDED,
    DEFAULT_AIDED_RAMP_S,
    DEFAULT_DVL_BIAS_RW,
    DEFAULT_DVL_BIAS_SIGMA0,
    DEFAULT_PROCESS_NOISE,
    DEFAULT_YAW_ACCEL_SIGMA,
    KINEMATIC,
    MODEL_AIDED,
    PROCESS_MODELS,
    InputBuffer,
    ProcessModel,
    ProcessNoise,
    VehicleModel,
    extra_noise,
    extra_states_reason,
    general_step,
    transition,
)
from rov_ekf.process import warm_up as _warm_up_process
from rov_ekf.stats import (
    SensorStats,
    UpdateResult,
    count,
    counters,
    covariance_health,
    new_stats,
    reject,
)
from rov_msgs_py.jit import njit
from rov_msgs_py.kinematics import wrap_angle as wrap

#: the names callers import from here (the facade re-exports its modules' public API)
__all__ = [
    'COMPASS', 'DEPTH', 'DVL', 'USBL', 'SENSORS', 'N_STATES', 'STATE_LABELS',
    'IX_N', 'IX_E', 'IX_D', 'IX_PSI', 'IX_U', 'IX_V', 'IX_W', 'IX_R', 'IX_X1', 'IX_X2',
    'STAMP_TOL', 'EXTRA_NONE', 'EXTRA_BIAS', 'EXTRA_CURRENT', 'EXTRA_DVL_BIAS', 'EXTRA_STATES',
    'EXTRA_LABELS', 'KINEMATIC', 'MODEL_AIDED', 'PROCESS_MODELS', 'DEFAULT_ACCEL_SIGMA',
    'DEFAULT_ACCEL_SIGMA_AIDED', 'DEFAULT_AIDED_RAMP_S', 'DEFAULT_YAW_ACCEL_SIGMA',
    'DEFAULT_DVL_BIAS_RW', 'DEFAULT_DVL_BIAS_SIGMA0', 'DEFAULT_PROCESS_NOISE',
    'DEFAULT_USBL_RECOVERY', 'DVL_PAIR_ACCEL_MPS2', 'GATE_LOCKOUT_COUNT', 'STUCK_SAMPLES',
    'LIMITS', 'MAX_VARIANCE', 'SensorConfig', 'SensorStats', 'UpdateResult', 'UsblLock',
    'VehicleModel', 'DpEkf', 'default_gate', 'extra_states_reason', 'general_step',
    'transition', 'warm_up', 'wrap',
]  # fmt: skip


class DpEkf(ExtendedKalmanFilter):
    """The suite's navigation filter on filterpy's ExtendedKalmanFilter (see module docstring).

    Parameters: ``accel_sigma`` [3] (m/s^2/sqrt(Hz), body x y z), ``yaw_accel_sigma``
    (rad/s^2/sqrt(Hz)), ``accel_sigma_aided`` / ``aided_ramp_s`` (rov_ekf.process), ``gates``
    {sensor: NIS threshold, <= 0 or inf disables}, ``buffer_s`` (replay horizon),
    ``init_vel_sigma`` (m/s), ``init_yaw_rate_sigma`` (rad/s), ``max_step_s`` (longest single
    integration step), ``process_model`` (kinematic | model-aided), ``vehicle`` (a rov_msgs_py
    Vehicle or :class:`VehicleModel`; model-aided), ``extra_states`` (none | ned_velocity_bias |
    current_force | dvl_bias), ``extra_sigma`` (random-walk density of the extra states:
    m/s/sqrt(s) or N/sqrt(s)), ``init_extra_sigma`` (their initial standard deviation; None =
    the per-kind default), ``usbl_recovery`` (the USBL lock-out rule of rov_ekf.lockout, keys
    of :data:`DEFAULT_USBL_RECOVERY`).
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
        model = None
        if process_model == MODEL_AIDED:
            if vehicle is None:
                raise ValueError('process_model "model-aided" needs a vehicle')
            model = (
                vehicle if isinstance(vehicle, VehicleModel) else VehicleModel.from_vehicle(vehicle)
            )
        self.n = n_states(extra_states)
        self.labels = STATE_LABELS + EXTRA_LABELS[extra_states]
        super().__init__(dim_x=self.n, dim_z=1)
        self.x = np.zeros(self.n)
        self.P = np.eye(self.n)
        noise = ProcessNoise()
        noise.set(accel_sigma, yaw_accel_sigma, accel_sigma_aided, aided_ramp_s)
        extra_sigma, self.init_extra_sigma = extra_noise(
            extra_states, extra_sigma, init_extra_sigma
        )
        self.sensor_cfg: Dict[str, SensorConfig] = {s: SensorConfig() for s in SENSORS}
        cfg = self.sensor_cfg  # configure_sensor changes these objects, never replaces them
        self._cfg_usbl, self._cfg_dvl = cfg[USBL], cfg[DVL]
        self._cfg_depth, self._cfg_compass = cfg[DEPTH], cfg[COMPASS]
        self._mask_cache = {}  # (sensor, fuse) -> (rows, mask, np.ix_) (_fused_rows)
        self._H_cache = {}  # (sensor, rows) -> H (_H)
        self.gates = {s: default_gate(DIM[s]) for s in SENSORS}
        if gates:
            for s, g in gates.items():
                self.set_gate(s, g)
        self.stuck_detector = StuckDetector()
        self.lockout = Lockout()
        self.set_usbl_recovery(**(usbl_recovery or {}))
        self.buffer_s = float(buffer_s)
        self.init_vel_sigma = float(init_vel_sigma)
        self.init_yaw_rate_sigma = float(init_yaw_rate_sigma)
        self.process = ProcessModel(
            process_model, extra_states, model, noise, extra_sigma**2, max_step_s
        )
        self._Hs = measurement_matrices(extra_states)
        self.reset()

    # ------------------------------------------------------------------------------------
    # configuration
    # ------------------------------------------------------------------------------------
    @property
    def model(self) -> Optional[VehicleModel]:
        return self.process.model

    @property
    def max_step_s(self) -> float:
        return self.process.max_step_s

    @property
    def usbl_recovery(self) -> Dict[str, float]:
        return self.lockout.recovery

    @property
    def dvl_pair_recovery(self) -> bool:
        return self.lockout.dvl_pair

    @dvl_pair_recovery.setter
    def dvl_pair_recovery(self, on: bool):
        self.lockout.dvl_pair = bool(on)

    def set_process_noise(
        self, accel_sigma, yaw_accel_sigma, accel_sigma_aided=None, aided_ramp_s=None
    ):
        """accel_sigma: body x y z density without DVL (m/s^2/sqrt(Hz)); accel_sigma_aided:
        the density right after a fused DVL sample (capped at accel_sigma; None keeps the
        current value); aided_ramp_s: ramp from one to the other (None keeps it)."""
        self.process.noise.set(accel_sigma, yaw_accel_sigma, accel_sigma_aided, aided_ramp_s)

    def set_usbl_recovery(
        self, window_s=None, min_fixes=None, gate=None, alarm_count=None, alarm_hold_s=None
    ):
        """The USBL lock-out rule (None keeps a value; rov_ekf.lockout): window_s >= 0,
        min_fixes >= 2, gate > 0 (pairwise d2 threshold), alarm_count >= 1, alarm_hold_s >= 0.
        Validated as a whole before anything changes."""
        self.lockout.recovery = usbl_recovery_config(
            self.lockout.recovery, window_s=window_s, min_fixes=min_fixes, gate=gate,
            alarm_count=alarm_count, alarm_hold_s=alarm_hold_s,
        )  # fmt: skip

    def set_gate(self, sensor: str, threshold: float):
        if sensor not in DIM:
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
        if sensor not in DIM:
            raise ValueError(f'unknown sensor "{sensor}"')
        cfg = self.sensor_cfg[sensor]
        m = DIM[sensor]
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
        """Back to uninitialized: buffers, pending init data and statistics are cleared (a
        sensor found stuck stays so)."""
        self.initialized = False
        self.t = None  # filter time (stamp of the newest fused measurement)
        self.x = np.zeros(self.n)
        self.P = np.eye(self.n)
        self.history = History()
        self._last_dvl_t: Optional[float] = None  # stamp of the last fused DVL sample
        self._init = Initializer()
        self.stats: Dict[str, SensorStats] = new_stats()
        self.lockout.runs = {s: 0 for s in SENSORS}
        self.lockout.usbl = UsblLock()
        self.n_replays = 0
        self.n_input_replays = 0
        self.process.inputs = InputBuffer()

    # ------------------------------------------------------------------------------------
    # inputs (model-aided)
    # ------------------------------------------------------------------------------------
    def add_input(self, t: float, tau4) -> UpdateResult:
        """The achieved body wrench [X, Y, Z, N] from stamp t on (zero-order hold). A stamp
        older than the filter time re-filters from it. Ignored (but accepted) when kinematic."""
        t, u, reason = validate_input(t, tau4)
        if reason is not None:
            return UpdateResult(False, reason, 'input', t)
        if self.model is None:
            return UpdateResult(True, 'ignored (kinematic)', 'input', t)
        self.process.inputs.add(t, u)
        if self.initialized and t < self.t - STAMP_TOL:
            j = self.history.first_after(t)
            if j < len(self.history.entries):
                self._replay_from(j)
                self.n_input_replays += 1
        self._prune_inputs()
        return UpdateResult(True, 'accepted', 'input', t)

    def _prune_inputs(self):
        inputs = self.process.inputs
        if not inputs.t:
            return
        if self.initialized:
            t_keep = self.history.base_t - self.max_step_s
        else:
            t_keep = inputs.t[-1] - self.buffer_s
        inputs.prune(t_keep)

    # ------------------------------------------------------------------------------------
    # prediction
    # ------------------------------------------------------------------------------------
    def predict_x(self, u=0):  # filterpy hook: the nonlinear state propagation
        self.x = self._x_next

    def _predict(self, t: float):
        """Advance the filter itself to t (t >= self.t) through filterpy's predict()."""
        dt = t - self.t
        if dt > 0.0:
            steps = self.process.steps(self.x, self.t, dt, self._last_dvl_t)
            for self._x_next, self.F, self.Q in steps:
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
        # propagate leaves its inputs alone and returns new arrays (at least one step)
        return self.process.propagate(self.x, self.P, self.t, dt, self._last_dvl_t)

    def covariance_health(self, P=None) -> Dict[str, float]:
        """rov_ekf.stats.covariance_health of P (default: the filter's)."""
        return covariance_health(self.P if P is None else P)

    # ------------------------------------------------------------------------------------
    # measurement entry points
    # ------------------------------------------------------------------------------------
    def update_usbl(self, t: float, pos3, R3) -> UpdateResult:
        return self._add(USBL, t, pos3, R3, validate_vector(USBL, t, pos3, R3, self._cfg_usbl))

    def update_dvl(self, t: float, v3, R3) -> UpdateResult:
        return self._add(DVL, t, v3, R3, validate_vector(DVL, t, v3, R3, self._cfg_dvl))

    def update_depth(self, t: float, d: float, var: float) -> UpdateResult:
        v = validate_scalar(DEPTH, t, d, var, self._cfg_depth)
        if v is not None:
            return self._add(DEPTH, t, None, None, v)
        return self._add(DEPTH, t, [d], [[var]] if np.ndim(var) == 0 else var)

    def update_heading(self, t: float, psi: float, var: float) -> UpdateResult:
        v = validate_scalar(COMPASS, t, psi, var, self._cfg_compass)
        if v is not None:
            return self._add(COMPASS, t, None, None, v)
        return self._add(COMPASS, t, [psi], [[var]] if np.ndim(var) == 0 else var)

    # ------------------------------------------------------------------------------------
    # internals
    # ------------------------------------------------------------------------------------
    def _add(self, sensor, t, z, R, v=None) -> UpdateResult:
        """A measurement; ``v``: its (t, z, R) when a fast path of rov_ekf.checks has
        validated it already."""
        st = self.stats[sensor]
        if v is None:
            v = validate(sensor, t, z, R, self.sensor_cfg[sensor])
            if isinstance(v, str):
                return reject(st, sensor, t, v, 'invalid')
        t, z, R = v
        stuck = self.stuck_detector.check(sensor, z)
        if stuck is not None:
            return reject(st, sensor, t, stuck, 'stuck')
        if not self.sensor_cfg[sensor].enabled:
            st.last_reason = f'{sensor} disabled by configuration'
            return UpdateResult(False, st.last_reason, sensor, t)
        st.last_t = t if st.last_t is None else max(st.last_t, t)
        if not self.initialized:
            return self._try_initialize(sensor, t, z, R)

        rows, mask, ix = self._fused_rows(sensor)
        if mask is None:  # every component: z and R are the validated copies
            e = Entry(sensor, t, z, R, rows=rows)
        else:
            e = Entry(sensor, t, z[mask], R[ix], rows=rows)
        key = e.key
        hist = self.history
        if key <= hist.base[0]:
            reason = f'stamp {t:.3f} is older than the buffer (starts at {hist.base_t:.3f})'
            return reject(st, sensor, t, reason, 'too_old')
        late = hist.is_late(e)
        repeat = '' if key in hist.init_keys else hist.repeat(e)
        if repeat == 'conflicting':
            st.conflicting += 1
        if key in hist.init_keys or repeat == 'duplicate':
            return reject(st, sensor, t, f'duplicate {sensor} at {t:.3f}: ignored', 'duplicate')
        if not late:
            self._predict(t)
            self._fuse(e)
            hist.entries.append(e)
        else:  # late: roll back and re-filter
            self._replay_from(hist.insert(e))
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

    def _fused_rows(self, sensor):
        """(rows, mask, np.ix_ index) of the sensor's fuse mask (mask and index None when
        every component is fused), cached by the mask's value."""
        fuse = self.sensor_cfg[sensor].fuse
        hit = self._mask_cache.get((sensor, fuse))
        if hit is None:
            mask = self.sensor_cfg[sensor].mask(sensor)
            rows = tuple(int(i) for i in np.flatnonzero(mask))
            full = bool(mask.all())
            hit = (rows, None, None) if full else (rows, mask, np.ix_(mask, mask))
            self._mask_cache[(sensor, fuse)] = hit
        return hit

    def _H(self, sensor, rows):
        """(H, H^T, filterpy's HJacobian and Hx of H, the state indices H selects or None) of a
        sensor's fused rows (cached). A selection (one 1 per row, zeros elsewhere): H x and
        H P H^T are x and P at those indices, exactly (products with 1 and 0, sums with 0)."""
        hit = self._H_cache.get((sensor, rows))
        if hit is None:
            H = self._Hs[sensor][list(rows)]
            cols = [int(np.flatnonzero(h)[0]) for h in H] if _is_selection(H) else None
            sel = None if cols is None else (np.array(cols), np.ix_(cols, cols))
            hit = (H, H.T, lambda _x: H, lambda x: H @ x, sel)
            self._H_cache[(sensor, rows)] = hit
        return hit

    def _gate_reason(self, e: Entry) -> str:
        return f'gate: NIS {e.nis:.2f} > {self.gates[e.sensor]:.2f}'

    def _fuse(self, e: Entry):
        """Gate and fuse entry e at the current filter time; store the posterior in it."""
        sensor = e.sensor
        st = self.stats[sensor]
        if e.status:
            count(st, e.status, -1)  # replay: undo the previous decision
        H, HT, h_jac, h_x, sel = self._H(sensor, e.rows)
        if sel is None:
            y = e.z - H @ self.x
            S = H @ self.P @ HT + e.R
        else:  # z - x[cols], P[cols, cols] + R
            y, S = _select_innovation(e.z, self.x, self.P, e.R, sel[0])
        if sensor == COMPASS:
            y[0] = wrap(y[0])
            residual = _heading_residual
        else:
            residual = np.subtract
        if S.shape[0] == 1:  # what solve gives for a 1 x 1 (y0 / s), without LAPACK
            s0, y0 = float(S[0, 0]), float(y[0])
            nis = y0 * (y0 / s0) if s0 != 0.0 else math.inf
        else:
            nis = _nis(S, y)
        e.nis = nis
        gate = self.gates[sensor]
        gated = not nis <= gate
        lock = self.lockout
        hph = S - e.R if sensor == USBL else None
        lockout, pair = lock.decide(e, y, hph, gated, self.history.entries, self.gates[DVL])
        if gated and not lockout:
            e.status = 'gated'
            lock.runs[sensor] += 1  # Lockout.gated
            st.gated += 1  # count(st, 'gated', +1)
            st.rejected += 1
        else:
            if lockout:  # widen the measured states, then fuse
                self.P = self.P + np.diag(widening(H, y, e, self._last_dvl_t, self.x[IX_PSI]))
                e.recovered = True
                st.lockout_recoveries += 1
                if pair:
                    e.pair = True
                    st.pair_recoveries += 1
            e.status = 'accepted'
            lock.runs[sensor] = 0  # Lockout.fused
            self.update(e.z, HJacobian=h_jac, Hx=h_x, R=e.R, residual=residual)
            x = self.x
            x[IX_PSI] = wrap(x[IX_PSI])
            self.P = _symmetrize(self.P)  # 0.5 (P + P^T)
            st.accepted += 1  # count(st, 'accepted', +1)
            if sensor == DVL:
                self._last_dvl_t = e.t
        e.x, e.P = self.x.copy(), self.P.copy()
        e.lock = lock.usbl

    def _replay_from(self, i: int):
        """Back to the state before buffered entry i, then re-filter it and every later one."""
        r = self.history.restore(i)
        self.x, self.P, self.t = r.x.copy(), r.P.copy(), r.t
        self.lockout.usbl = r.lock
        self.lockout.runs = r.runs
        for b in self.history.entries[i:]:  # their recoveries are re-decided now
            if b.recovered:
                self.stats[b.sensor].lockout_recoveries -= 1
                b.recovered = False
            if b.pair:
                self.stats[b.sensor].pair_recoveries -= 1
                b.pair = False
        self._last_dvl_t = r.last_dvl_t
        for e in self.history.entries[i:]:
            self._predict(e.t)
            self._fuse(e)

    def _prune(self):
        self.history.prune(self.t - self.buffer_s)
        self._prune_inputs()

    def _try_initialize(self, sensor, t, z, R) -> UpdateResult:
        st = self.stats[sensor]
        wait = self._init.offer(sensor, t, z, R)
        if wait is not None:
            return reject(st, sensor, t, wait[1], wait[0])
        t0, x, P, used = self._init.initial_state(
            self.n, self.init_vel_sigma, self.init_yaw_rate_sigma, self.init_extra_sigma
        )
        self.x, self.P, self.t = x, P, t0
        self.history.start(t0, x, P, {(ts, RANK[s]) for s, ts in used})
        self.lockout.usbl = UsblLock()
        for s, _ in used:
            self.stats[s].accepted += 1
        self.initialized = True
        st.last_reason = f'initialized at t={t0:.3f}'
        return UpdateResult(True, st.last_reason, sensor, t)

    # ------------------------------------------------------------------------------------
    # introspection
    # ------------------------------------------------------------------------------------
    def stuck(self) -> List[str]:
        """The sensors whose last readings were rejected as stuck (STUCK_SAMPLES)."""
        return self.stuck_detector.stuck()

    def position_alarm(self) -> Dict[str, object]:
        """The USBL alarm at the filter time (rov_ekf.lockout.position_alarm)."""
        return self.lockout.alarm(self.t, self.initialized)

    def counters(self) -> Dict[str, Dict[str, int]]:
        return counters(self.stats)


@njit
def _select_innovation(z, x, P, R, cols):
    """(z - x[cols], P[cols][:, cols] + R): the innovation and its covariance for a selection H
    (each element the one subtraction / addition numpy does)."""
    m = cols.shape[0]
    y = np.empty(m)
    S = np.empty((m, m))
    for a in range(m):
        y[a] = z[a] - x[cols[a]]
        for b in range(m):
            S[a, b] = P[cols[a], cols[b]] + R[a, b]
    return y, S


@njit
def _symmetrize(P):
    """0.5 * (P + P.T), element by element as numpy computes it."""
    n = P.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (P[i, j] + P[j, i])
    return out


def warm_up():
    """Compile (or load from numba's cache) the filter's kernels now (the process model's,
    rov_ekf.process.warm_up, and the fuse's)."""
    _warm_up_process()
    z, x, P = np.zeros(1), np.zeros(N_STATES + 2), np.eye(N_STATES + 2)
    _select_innovation(z, x, P, np.eye(1), np.zeros(1, dtype=np.int64))
    _symmetrize(P)


def _is_selection(H) -> bool:
    """Every row of H one 1.0 and zeros."""
    return bool(np.all((H == 0.0) | (H == 1.0)) and np.all((H == 1.0).sum(axis=1) == 1))


_solve1 = _umath_linalg.solve1
_SOLVE_ERRSTATE = dict(invalid='ignore', over='ignore', divide='ignore', under='ignore')


def _nis(S, y) -> float:
    """y^T S^-1 y of a 2 x 2 or larger S: what ``y @ np.linalg.solve(S, y)`` gives (its gufunc
    without the wrapper), inf for a singular S (where solve raises LinAlgError)."""
    if S.dtype == np.float64 and y.dtype == np.float64:
        with np.errstate(**_SOLVE_ERRSTATE):
            v = _solve1(S, y, signature='dd->d')
        if np.isfinite(v).all():
            return float(y @ v)
    try:
        return float(y @ np.linalg.solve(S, y))
    except np.linalg.LinAlgError:
        return math.inf


def _heading_residual(a, b):
    y = np.subtract(a, b)
    y[0] = wrap(y[0])
    return y
