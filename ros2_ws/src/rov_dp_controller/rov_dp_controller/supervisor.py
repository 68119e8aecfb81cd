"""DP supervisor: every decision of the DP controller, without ROS (pure). controller_node.py
is its ROS I/O; a headless run calls the same methods in the lockstep order.

It runs the selected DP law (laws/, the reference model of reference_model.py) on EVERY odometry
while DP is engaged and answers each odometry with the wrench for dp/wrench, stamped with the
odometry stamp (the lockstep ack chain of docs/architecture.md; with ``ack_when_off`` a zero
wrench while DP is off, which the allocator acks with zero thrust). Safety: setpoints that are
non-finite, outside the workspace or carry a bad quaternion are rejected (old one kept); when
odometry is older than odom_timeout_s (node clock) the mode becomes 'stale' and no wrench is
given, so the allocator watchdog zeroes thrust. The EKF's position alarm (USBL fixes that the
DVL-propagated motion contradicts are rejected and the estimate dead-reckons) is forwarded into
dp/state (``position_alarm`` 1 / 0 and ``position_alarm_reason``, level WARN) and logged; DP
keeps holding on the estimate.

Fault heading (``fault_heading``, fault_heading.py): the supervisor follows ``thrusters/health``
with the allocator's DegradedAllocator (same vehicle file, the allocator's default strategy).
While the thrusters are healthy and DP holds, it estimates the horizontal environmental force in
NED from the commanded wrench (EnvironmentForceFilter); when a fault is flagged (and on later
health changes) the estimate freezes and, if the thrusters left cannot hold that force at the
setpoint heading, the setpoint heading (position unchanged) moves into a holdable sector
(``fault_heading_margin_deg`` inside it; the first sector the way the current turns the
vehicle), through the setpoint path (the reference model turns the vehicle): station first,
heading second. While degraded, operator setpoints (topic, parameter, dp/hold, engage) with an
unholdable heading are adjusted the same way (logged). Health back to all 1.0: logged, the
heading stays (the operator decides).

Time is explicit, nothing here reads a clock: ``now_ns`` is the node clock (int ns; sim time on
the graph) at which an input arrived or a timer fired, ``t`` the odometry's stamp time (s).
Every call returns what it produced, in order, as a list of events (tuples, the kind first):

- ``(LOG, level, text)``: level 'info' | 'warn' | 'error';
- ``(WRENCH, stamp_ns, tau)``: dp/wrench [X, Y, Z, N] with the odometry's stamp;
- ``(STATE, level, mode, values, estimates)``: dp/state (level OK / WARN / ERROR, the mode, the
  key -> value content) and dp/estimates (the law's Psi_hat);
- ``(ENABLED, on)``: dp/enabled;
- ``(SETPOINT, [N, E, D, yaw_deg])``: a latched setpoint to mirror into the ``setpoint``
  parameter (stored, not applied again).

Modes: ``MODES`` maps each mode to its dp/state level and whether DP is engaged in it; the
odometry is handled by ``_odom_<mode>``. A new mode is a new entry and its handler.
"""

import math
from dataclasses import dataclass

import numpy as np

from rov_dp_controller import fault_heading as fh
from rov_dp_controller.allocation import (
    DegradedAllocator,
    holding_headings,
    least_residual_heading,
    make_allocator,
    validate_health,
)
from rov_dp_controller.controller_params import FREEZE_AFTER_S
from rov_dp_controller.health import controller_health
from rov_dp_controller.laws import GAIN_KEYS, RESET_KEYS, law_keys, law_params, make_law
from rov_dp_controller.laws.adaptive_backstepping import EXT_LABELS
from rov_dp_controller.laws.adaptive_backstepping import warm_up as warm_up_law_kernel
from rov_dp_controller.reference_model import ReferenceModel
from rov_msgs_py import setpoint as sp
from rov_msgs_py.health import ERROR, OK, WARN
from rov_msgs_py.kinematics import J, wrap_angle_array
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

LOG, WRENCH, STATE, ENABLED, SETPOINT = 'log', 'wrench', 'state', 'enabled', 'setpoint'

#: index of g_z in Psi (eq. 28 order)
GZ_INDEX = 12
#: the allocator's defaults (allocator_node.py): strategy, [X, Y, Z, N] priorities, healthy and
#: degraded; the holdable headings do not depend on the priorities (an exact allocation within
#: the limits exists or not), only on the strategy, the vehicle file and the thrust curve
FAULT_ALLOCATOR = 'bounded-lsq'
FAULT_DOF_PRIORITY = [2, 2, 1, 1]
FAULT_DEGRADED_PRIORITY = [1, 1, 1, 2]

ZERO_WRENCH = np.zeros(4)
ACHIEVED_MAX_AGE_S = 0.1  # an achieved wrench older than this is not used for anti-windup
MAX_DT = 0.5  # a gap longer than this restarts the step instead of integrating it


@dataclass(frozen=True)
class Mode:
    """level: dp/state's level in the mode (a position alarm raises OK to WARN); engaged: DP is
    on (dp/enabled true, the law runs on odometry)."""

    level: int
    engaged: bool


MODES = {
    'off': Mode(OK, engaged=False),
    'dp': Mode(OK, engaged=True),
    'stale': Mode(ERROR, engaged=True),  # engaged, but no wrench until odometry is back
}


def fmt_setpoint(eta) -> str:
    return f'[{eta[0]:.2f}, {eta[1]:.2f}, {eta[2]:.2f}, {math.degrees(eta[3]):.1f} deg]'


def fmt_sectors(sectors) -> str:
    return (
        ', '.join(f'{fh.wrap_deg(lo):.0f}..{fh.wrap_deg(hi):.0f}' for lo, hi in sectors) or 'none'
    )


class DpSupervisor:
    """The DP controller's logic. ``params``: a mapping name -> value of every parameter of
    controller_params.controller_specs() (the node's ParamSet, or a dict), read live; a change
    is announced with :meth:`param_changed` once the mapping holds it. ``ack_when_off``: answer
    every odometry with a zero wrench while DP is off (on simulated time: the lockstep ack)."""

    def __init__(self, params, ack_when_off: bool = False):
        self.params = p = params
        self.ack_when_off = bool(ack_when_off)
        self.mode = 'off'
        self.eta_r = None  # setpoint (rad)
        self.odom = None  # (t, eta, nu, stamp_ns)
        self.odom_rx_ns = None  # node-clock time of the last good odometry
        self.t_prev = None  # stamp time of the last law step
        self.last_state_t = None
        self.achieved_wrench = None  # (t, tau) from the allocator, for anti-windup
        self.last_ref = None
        self.last_tau = np.zeros(4)
        self.last_cmd = None  # (t, law output) of the last step
        self._bad_odom_logged = False
        self._auto_done = False
        self.position_alarm = (False, '')  # the EKF's
        self.adaptation_held = False  # freeze_adaptation_velocity_sigma exceeded
        self._sigma_high_since = None  # odometry time the velocity sigma went above it
        self._out = []
        self.vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
        self.gz_vehicle = float(self.vehicle.g[2])
        # fault heading: thrusters/health, the environmental force estimate, the sectors
        self.env_force = fh.EnvironmentForceFilter(p['environment_time_constant_s'])
        self._healthy_alloc = None  # built on the first fault
        self.degraded = None  # DegradedAllocator while thrusters/health reports a fault
        self.health = 'healthy'
        self.rejected_health = 0
        self.fault_sectors = None  # holdable headings (deg) at the frozen force estimate
        self.fault_heading_deg = None  # the heading the fault logic holds (deg) while degraded
        self.ref_model = ReferenceModel(p['ref_omega'], p['ref_zeta'])
        warm_up_law_kernel()  # the JIT now, not at the first control step on the graph
        self.law = make_law(p['controller'], self._gain_dict())
        self._gains_applied = {k: p[k] for k in RESET_KEYS}  # to see a real change
        # checked at start-up (controller_params._configured_setpoint)
        self.eta_r = self._validate_setpoint(sp.setpoint_from_param(p['setpoint']))

    @property
    def enabled(self) -> bool:
        return MODES[self.mode].engaged

    # ------------------------------------------------------------------ events
    def _begin(self) -> list:
        self._out = []
        return self._out

    def _log(self, level: str, text: str):
        self._out.append((LOG, level, text))

    def _mirror_setpoint(self, eta_r):
        self._out.append((SETPOINT, sp.setpoint_to_param(eta_r)))

    def start(self) -> list:
        """The outputs at start: dp/enabled and dp/state."""
        out = self._begin()
        self._out.append((ENABLED, self.enabled))
        self._publish_state(force=True)
        return out

    # ------------------------------------------------------------------ parameters
    def _gain_dict(self) -> dict:
        d = {k: self.params[k] for k in GAIN_KEYS}
        d['psi_hat_initial'] = self._psi_hat_initial(d['psi_hat_initial'])
        return d

    def _psi_hat_initial(self, value):
        v = [float(x) for x in value]
        if self.params['gz_prior_from_vehicle']:
            v[GZ_INDEX] = self.gz_vehicle
        return v

    def check_setpoint(self, values):
        """CrossCheck over setpoint, workspace_min, workspace_max (the staged values): a new
        setpoint must lie in the (new) workspace; a new workspace must contain the active
        setpoint. -> None or the reason."""
        eta_r = self.eta_r
        if values['setpoint'] != self.params['setpoint'] or eta_r is None:
            try:
                eta_r = self._param_setpoint(values['setpoint'])
            except ValueError as e:
                return str(e)
        try:
            self._validate_setpoint(eta_r, values['workspace_min'], values['workspace_max'])
        except ValueError as e:
            return str(e)
        return None

    def param_changed(self, name, value) -> list:
        """Apply a value the checks accepted and ``params`` holds (every value of a set is held
        before the first is applied). Nothing here may fail: the checks are in the Param specs
        and the cross checks."""
        out = self._begin()
        if name == 'setpoint':
            eta_r = self._validate_setpoint(self._param_setpoint(value))
            adj = self._fault_adjust(eta_r, 'setpoint parameter')
            self.eta_r = adj
            self.ref_model.end_braking()
            if adj is not eta_r:
                self._mirror_setpoint(adj)
            self._log('info', f'new setpoint {fmt_setpoint(eta_r)}')
            self._publish_state(force=True)
        elif name == 'gz_prior_from_vehicle':
            pi = self._psi_hat_initial(self.params['psi_hat_initial'])
            self.law.configure(law_params(self.params['controller'], {'psi_hat_initial': pi}))
        elif name in GAIN_KEYS:
            if name == 'psi_hat_initial':
                value = self._psi_hat_initial(value)
            law_name = self.params['controller']
            self.law.configure(law_params(law_name, {name: value}))
            if name in RESET_KEYS:
                changed = value != self._gains_applied[name]
                self._gains_applied[name] = value
                if (
                    changed
                    and name in law_keys(law_name)
                    and self.params['reset_estimates_on_gain_change']
                ):
                    self.law.reset()
                    self._log(
                        'info',
                        f'{name} changed: {law_name} states reset to the prior '
                        '(reset_estimates_on_gain_change)',
                    )
        elif name == 'controller':
            self.law = make_law(value, self._gain_dict())
            self.t_prev = None
            self._log('info', f'controller switched to {value} (states reset)')
        elif name == 'environment_time_constant_s':
            self.env_force.time_constant_s = float(value)
        elif name in ('fault_heading', 'fault_heading_margin_deg'):
            if self.degraded is not None:
                self._apply_fault_heading(f'{name} {value}')
        elif name in ('ref_omega', 'ref_zeta'):
            self.ref_model.set_params(self.params['ref_omega'], self.params['ref_zeta'])
        return out

    @staticmethod
    def _param_setpoint(value):
        try:
            return sp.setpoint_from_param(value)
        except sp.MessageError as e:
            raise ValueError(str(e)) from None

    def _validate_setpoint(self, eta_r, ws_min=None, ws_max=None) -> np.ndarray:
        """eta_r through setpoint.validate_setpoint (the one setpoint check: finite, yaw and hard
        position limits) with the workspace (default: the current one); yaw wrapped. Raises
        ValueError (MessageError) with the reason."""
        return sp.validate_setpoint(
            eta_r,
            self.params['workspace_min'] if ws_min is None else ws_min,
            self.params['workspace_max'] if ws_max is None else ws_max,
        )

    # ------------------------------------------------------------------ inputs
    def on_setpoint(self, eta_r) -> list:
        """A setpoint [N, E, D, psi (rad)] from dp/setpoint: checked, adjusted while degraded,
        latched."""
        out = self._begin()
        try:
            eta_r = self._validate_setpoint(eta_r)
        except ValueError as e:  # MessageError is a ValueError
            self._log('warn', f'setpoint rejected: {e}; keeping the old one')
            return out
        eta_r = self._fault_adjust(eta_r, 'setpoint')
        self.eta_r = eta_r
        self.ref_model.end_braking()
        self._mirror_setpoint(eta_r)
        self._log('info', f'new setpoint {fmt_setpoint(eta_r)}')
        self._publish_state(force=True)
        return out

    def on_setpoint_error(self, reason: str) -> list:
        """A dp/setpoint message that could not be read (reason)."""
        out = self._begin()
        self._log('warn', f'setpoint rejected: {reason}; keeping the old one')
        return out

    def on_achieved(self, t: float, tau):
        """thrusters/achieved_wrench (stamp time, [X, Y, Z, N]): the anti-windup input."""
        self.achieved_wrench = (t, tau)

    def on_position_alarm(self, alarm) -> list:
        """The EKF's position alarm (active, reason) from /diagnostics; None: not in the
        message."""
        out = self._begin()
        if alarm is None or alarm == self.position_alarm:
            return out
        was = self.position_alarm[0]
        self.position_alarm = alarm
        if alarm[0] and not was:
            self._log('warn', f'EKF position alarm: {alarm[1]}; DP holds on dead reckoning')
        elif was and not alarm[0]:
            self._log('info', 'EKF position alarm cleared')
        if alarm[0] != was:
            self._publish_state(force=True)
        return out

    # ------------------------------------------------------------------ fault heading
    def on_health(self, effort, stuck) -> list:
        """thrusters/health (available fraction and stuck command per thruster): follow the
        allocator's re-allocation; on a (changed) fault, freeze the environment estimate and
        move the heading if it cannot be held."""
        reason = validate_health(effort, stuck, self.vehicle.B.shape[1])
        if reason is not None:
            return self.on_health_error(reason)
        out = self._begin()
        e = np.asarray(effort, dtype=float)
        if np.all(e == 1.0) and not np.any(np.asarray(stuck) != 0.0):
            if self.degraded is not None:
                h = math.degrees(self.eta_r[3]) if self.eta_r is not None else float('nan')
                self._log(
                    'info',
                    f'thruster health restored (was: {self.health}): the setpoint heading stays '
                    f'{h:.1f} deg (the operator decides); environment estimate resumes',
                )
                self.degraded = None
                self.fault_sectors = None
                self.fault_heading_deg = None
                self.health = 'healthy'
                self.env_force.thaw()
                self._publish_state(force=True)
            return out
        if self._healthy_alloc is None:
            v = self.vehicle
            self._healthy_alloc = make_allocator(
                FAULT_ALLOCATOR, v.B, v.f_min, v.f_max, priority=FAULT_DOF_PRIORITY
            )
        alloc = DegradedAllocator(self._healthy_alloc, e, stuck, priority=FAULT_DEGRADED_PRIORITY)
        desc = alloc.describe()
        if self.degraded is not None and desc == self.health:
            return out
        self.degraded = alloc
        self.health = desc
        self.env_force.freeze()
        F = self.env_force.force
        self.fault_sectors = None if F is None else holding_headings(alloc, F)
        self._apply_fault_heading(desc)
        return out

    def on_health_error(self, reason: str) -> list:
        """A thruster health that cannot be used (reason): rejected, the health stays."""
        out = self._begin()
        self.rejected_health += 1
        self._log('error', f'rejected thruster health ({reason}); keeping: {self.health}')
        return out

    def _holdable(self, heading_deg):
        return fh.fault_heading(
            self.degraded,
            self.env_force.force,
            heading_deg,
            self.params['fault_heading_margin_deg'],
            sectors=self.fault_sectors,
            best_effort=True,  # no sector: where the thrusters left come closest
        )

    def _apply_fault_heading(self, cause: str):
        """Move the active setpoint's heading into a holdable sector (position unchanged)."""
        F = self.env_force.force
        if F is None or self.fault_sectors is None:
            self.fault_heading_deg = None
            self._log(
                'warn',
                f'{cause}: no estimate of the environmental force (DP has not held on healthy '
                'thrusters): heading kept',
            )
            self._publish_state(force=True)
            return
        if self.eta_r is None:
            return
        h0 = math.degrees(float(self.eta_r[3]))
        h = self._holdable(h0)
        force = f'[{F[0]:.1f}, {F[1]:.1f}] N (NED)'
        exact = bool(self.fault_sectors)
        if not exact:  # no heading holds exactly: h is where the thrusters left come closest
            _h, rf, rn = least_residual_heading(self.degraded, F)
            closest = f'closest at {h:.1f} deg (residual {rf:.2f} N, {rn:.2f} N m)'
        if not self.params['fault_heading']:
            self.fault_heading_deg = None
            if h != h0:
                self._log(
                    'warn',
                    f'{cause}: the thrusters left cannot hold {force} at heading {h0:.1f} deg '
                    + (
                        f'(holdable: {fmt_sectors(self.fault_sectors)} deg)'
                        if exact
                        else f'(no heading holds it exactly; {closest})'
                    )
                    + '; fault_heading is off: heading kept',
                )
        elif h == h0:
            self.fault_heading_deg = h
            if exact:
                self._log(
                    'info', f'{cause}: heading {h0:.1f} deg holds {force} with the thrusters left'
                )
            else:
                self._log(
                    'warn',
                    f'{cause}: no heading holds {force} exactly; heading {h0:.1f} kept, '
                    f'{closest}: station may drift',
                )
        else:
            self.fault_heading_deg = h
            eta_r = np.array(self.eta_r, dtype=float)
            eta_r[3] = math.radians(h)
            self.eta_r = eta_r
            self.ref_model.end_braking()
            self._mirror_setpoint(eta_r)
            self._log(
                'warn',
                f'{cause}: heading {h0:.1f} -> {h:.1f} deg so that the thrusters left hold the '
                f'current (environmental force {force}; '
                + (
                    f'holdable headings {fmt_sectors(self.fault_sectors)} deg'
                    if exact
                    else f'no heading holds it exactly, {closest}: station may drift'
                )
                + '; fault_heading)',
            )
        self._publish_state(force=True)

    def _fault_adjust(self, eta_r, source: str):
        """An operator setpoint while degraded: the same setpoint with its heading moved into a
        holdable sector, or to the least-residual heading if none holds exactly (logged), or
        eta_r itself (healthy, fault_heading off, holdable, no estimate)."""
        if self.degraded is None or not self.params['fault_heading'] or self.fault_sectors is None:
            return eta_r
        h0 = math.degrees(float(eta_r[3]))
        h = self._holdable(h0)
        if h is None or h == h0:
            if h is not None:
                self.fault_heading_deg = h
            return eta_r
        out = np.array(eta_r, dtype=float)
        out[3] = math.radians(h)
        self.fault_heading_deg = h
        self._log(
            'warn',
            f'{source}: heading {h0:.1f} deg cannot be held with {self.health}: using {h:.1f} '
            '(fault_heading; position as given)',
        )
        return out

    # ------------------------------------------------------------------ odometry
    def _fresh_odom(self, now_ns: int) -> bool:
        if self.odom is None or self.odom_rx_ns is None:
            return False
        age = (now_ns - self.odom_rx_ns) * 1e-9
        return age <= self.params['odom_timeout_s']

    def on_odometry_error(self, reason: str) -> list:
        """An odometry message that could not be read (reason): no output, logged once per run
        of bad ones."""
        out = self._begin()
        if not self._bad_odom_logged:
            self._log('warn', f'odometry unusable, no output: {reason}')
            self._bad_odom_logged = True
        return out

    def on_odometry(self, now_ns: int, t: float, eta, nu, P8, stamp_ns: int) -> list:
        """An odometry (received at node time now_ns; stamp time t, eta, nu, the 8x8 [eta, nu]
        covariance, the stamp in ns): the mode's step, with the WRENCH for it if there is one."""
        out = self._begin()
        self._bad_odom_logged = False
        self.odom = (t, eta, nu, stamp_ns)
        self.odom_rx_ns = now_ns
        if (
            self.params['auto_enable']
            and not self.enabled
            and self.mode == 'off'
            and self.eta_r is not None
            and not self._auto_done
        ):
            self._auto_done = True
            self._engage(latch=False)
        getattr(self, '_odom_' + self.mode)(t, eta, nu, P8, stamp_ns)
        return out

    def _odom_off(self, t, eta, nu, P8, stamp_ns):
        if self.ack_when_off:  # a zero wrench: the allocator acks it (zero thrust, DP off)
            self._out.append((WRENCH, stamp_ns, ZERO_WRENCH))
        self._publish_state(t=t)

    def _odom_stale(self, t, eta, nu, P8, stamp_ns):
        self._log('info', 'odometry is back: DP resumes')
        self.ref_model.reset(self.ref_model.eta_d)  # re-latch: no jump
        self.t_prev = None
        self._set_mode('dp')
        self._odom_dp(t, eta, nu, P8, stamp_ns)

    def _odom_dp(self, t, eta, nu, P8, stamp_ns):
        if self.t_prev is None:
            dt = 0.0
        else:
            dt = t - self.t_prev
            if dt <= 0.0:
                return  # duplicate / out of order
            if dt > MAX_DT:
                self._log('warn', f'odometry gap of {dt:.2f} s: restarting the step')
                dt = 0.0
        self.t_prev = t
        ref = self.ref_model.step(self.eta_r, dt)
        self._hold_adaptation(t, P8)
        if hasattr(self.law, 'set_achieved'):
            aw = self.achieved_wrench
            ok = (
                aw is not None
                and self.last_cmd is not None
                and abs(aw[0] - self.last_cmd[0]) <= ACHIEVED_MAX_AGE_S
            )
            self.law.set_achieved(self.last_cmd[1] if ok else None, aw[1] if ok else None)
        tau = self.law.compute(eta, nu, ref, dt)
        if not np.all(np.isfinite(tau)):
            self._log('error', 'law produced a non-finite wrench: no output, law reset')
            self.law.reset()
            return
        mw = np.asarray(self.params['max_wrench'])
        self.last_cmd = (t, np.array(tau))  # before the clip: anti-windup input
        tau = np.clip(tau, -mw, mw)
        self.last_ref, self.last_tau = ref, tau
        self._out.append((WRENCH, stamp_ns, tau))
        if self.degraded is None:  # the environment estimate, on healthy thrusters only
            self.env_force.update(t, float(eta[3]), float(tau[0]), float(tau[1]))
        self._publish_state(t=t)

    def _hold_adaptation(self, t, P8):
        """Hold the law's estimates while the velocity in the odometry is dead-reckoned (its
        horizontal sigma above freeze_adaptation_velocity_sigma for FREEZE_AFTER_S: no DVL),
        logged both ways."""
        if not hasattr(self.law, 'adaptation_frozen'):
            return
        thr = self.params['freeze_adaptation_velocity_sigma']
        sig = math.sqrt(max(float(P8[4, 4]), float(P8[5, 5]), 0.0))
        if thr > 0.0 and sig > thr:
            if self._sigma_high_since is None:
                self._sigma_high_since = t
        else:
            self._sigma_high_since = None
        held = self._sigma_high_since is not None and t - self._sigma_high_since >= FREEZE_AFTER_S
        if held != self.adaptation_held:
            if held:
                self._log(
                    'warn',
                    f'velocity sigma {sig:.3f} m/s > {thr:g} for {FREEZE_AFTER_S:g} s (no DVL?): '
                    'adaptation held, DP on the estimates it has',
                )
            else:
                self._log('info', f'velocity sigma {sig:.3f} m/s <= {thr:g}: adaptation resumes')
            self.adaptation_held = held
        self.law.adaptation_frozen = held

    # ------------------------------------------------------------------ mode
    def _engage(self, latch: bool):
        t, eta, nu, _ = self.odom
        T = self.params['engage_brake_s']
        if latch and T > 0.0:
            # the reference brakes the moving vehicle; its stop point is the setpoint
            stop = self.ref_model.start_braking(eta, J(float(eta[3])) @ nu, T)
            self.eta_r = self._clamp_ws(stop)
            adj = self._fault_adjust(self.eta_r, 'dp/enable')
            if adj is not self.eta_r:
                self.ref_model.end_braking()  # a new heading: eq. 43 from the braking state
                self.eta_r = adj
            self._mirror_setpoint(self.eta_r)
        else:
            if latch:
                self.eta_r = self._fault_adjust(self._clamp_ws(eta), 'dp/enable')
                self._mirror_setpoint(self.eta_r)
            self.ref_model.reset(eta)
        if self.params['reset_estimates_on_enable']:
            self.law.reset()
        self.t_prev = None
        self.last_cmd = None
        self._set_mode('dp')
        self._out.append((ENABLED, self.enabled))
        self._log('info', f'DP engaged, setpoint {fmt_setpoint(self.eta_r)}')

    def _clamp_ws(self, eta):
        out = np.array(eta, dtype=float)
        out[:3] = np.clip(out[:3], self.params['workspace_min'], self.params['workspace_max'])
        out[3] = wrap_angle_array(out[3])
        return out

    def _disengage(self):
        self.t_prev = None
        self._set_mode('off')
        self._out.append((ENABLED, self.enabled))
        self._log('info', 'DP disabled')

    def _set_mode(self, mode, reason=''):
        if mode != self.mode:
            self.mode = mode
            self._publish_state(force=True, reason=reason)

    def enable(self, now_ns: int, on: bool):
        """dp/enable: engage on the latched current position (braking a moving vehicle), or
        disengage. -> (success, message, events)."""
        out = self._begin()
        if on:
            if self.enabled:
                return True, 'DP already enabled', out
            if not self._fresh_odom(now_ns):
                msg = 'no fresh odometry: cannot latch the current position'
                self._log('warn', f'dp/enable refused: {msg}')
                return False, msg, out
            self._engage(latch=True)
            return True, f'DP enabled, holding {fmt_setpoint(self.eta_r)}', out
        if self.enabled:
            self._disengage()
        return True, 'DP disabled', out

    def hold(self, now_ns: int):
        """dp/hold: hold the current position (engage if off). -> (success, message, events)."""
        out = self._begin()
        if not self._fresh_odom(now_ns):
            msg = 'no fresh odometry: cannot hold the current position'
            self._log('warn', f'dp/hold refused: {msg}')
            return False, msg, out
        if not self.enabled:
            self._engage(latch=True)
        else:
            self.eta_r = self._fault_adjust(self._clamp_ws(self.odom[1]), 'dp/hold')
            self._mirror_setpoint(self.eta_r)
            self._publish_state(force=True)
        return True, f'holding {fmt_setpoint(self.eta_r)}', out

    def tick(self, now_ns: int) -> list:
        """The odometry watchdog (10 Hz timer): engaged without fresh odometry -> stale."""
        out = self._begin()
        if not self.enabled or self.mode != 'dp':
            return out
        if not self._fresh_odom(now_ns):
            self._log(
                'warn',
                f'odometry older than {self.params["odom_timeout_s"]} s: '
                'stale, wrench output stopped',
            )
            self._set_mode('stale', reason='odometry stale')
        return out

    # ------------------------------------------------------------------ outputs
    def _publish_state(self, t=None, force=False, reason=''):
        """A STATE event: at state_rate_hz on odometry time, at once when forced."""
        if t is None:
            t = self.odom[0] if self.odom is not None else 0.0
        period = 1.0 / self.params['state_rate_hz']
        if (
            not force
            and self.last_state_t is not None
            and self.last_state_t <= t < self.last_state_t + period - 1e-9
        ):
            return
        self.last_state_t = t
        level, mode, v = self.state(t, reason)
        self._out.append((STATE, level, mode, v, np.array(self.law.estimates, dtype=float)))

    def state(self, t: float, reason: str = ''):
        """dp/state's content at time t: (level, mode, key -> value)."""
        v = {'controller': self.params['controller'], 'time': float(t)}
        if reason:
            v['reason'] = reason
        alarm, why = self.position_alarm
        v['position_alarm'] = int(alarm)
        v['adaptation_held'] = int(self.adaptation_held)
        if alarm:
            v['position_alarm_reason'] = why
        if self.degraded is not None:
            v['thruster_health'] = self.health
            if self.env_force.force is not None:
                v['environment_force_n'] = float(self.env_force.force[0])
                v['environment_force_e'] = float(self.env_force.force[1])
            if self.fault_heading_deg is not None:
                v['fault_heading_deg'] = float(self.fault_heading_deg)
        if self.eta_r is not None:
            v.update(
                setpoint_n=float(self.eta_r[0]),
                setpoint_e=float(self.eta_r[1]),
                setpoint_d=float(self.eta_r[2]),
                setpoint_yaw_deg=math.degrees(self.eta_r[3]),
            )
        if self.enabled and self.last_ref is not None:
            r = self.last_ref[0]
            v.update(
                reference_n=float(r[0]),
                reference_e=float(r[1]),
                reference_d=float(r[2]),
                reference_yaw_deg=math.degrees(wrap_angle_array(r[3])),
            )
            w = self.last_tau
            v.update(
                wrench_x=float(w[0]),
                wrench_y=float(w[1]),
                wrench_z=float(w[2]),
                wrench_n=float(w[3]),
            )
            if getattr(self.law, 'extended', False):
                for lab, x in zip(EXT_LABELS, self.law.extended_estimates):
                    v[f'estimate_{lab}'] = float(x)
            aw = getattr(self.law, 'aw_active', None)
            if aw is not None:
                v['anti_windup_dofs'] = int(sum(1 << i for i, a in enumerate(aw) if a))
        if self.odom is not None:
            eta = self.odom[1]
            v.update(
                estimate_n=float(eta[0]),
                estimate_e=float(eta[1]),
                estimate_d=float(eta[2]),
                estimate_yaw_deg=math.degrees(eta[3]),
            )
            if self.eta_r is not None:
                e = eta - self.eta_r
                v.update(
                    error_n=float(e[0]),
                    error_e=float(e[1]),
                    error_d=float(e[2]),
                    error_yaw_deg=math.degrees(wrap_angle_array(e[3])),
                    error_ne=float(math.hypot(e[0], e[1])),
                )
        level = MODES[self.mode].level
        if alarm and level != ERROR:
            level = WARN
        return level, self.mode, v

    def diagnostics(self, now_ns: int):
        """The node's /diagnostics health (rov_msgs_py.health.Health) at node time now_ns."""
        age = None if self.odom_rx_ns is None else (now_ns - self.odom_rx_ns) * 1e-9
        return controller_health(
            self.mode,
            self.enabled,
            self.params['controller'],
            age,
            self.params['odom_timeout_s'],
            self.position_alarm[0],
            self.position_alarm[1],
            self.adaptation_held,
            self.health,
            self.eta_r is not None,
        )
