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
  parameter (stored, not applied again);
- ``(MODE, mode, depth_hold, heading_hold)``: the selected mode (the one that resumes while
  stale) and the holds, to mirror into the ``mode``, ``depth_hold`` and ``heading_hold``
  parameters (stored, not applied again).

Modes: ``MODES`` maps each mode to its dp/state level, whether DP is engaged in it (a wrench
on every odometry, dp/enabled true) and its kind; the odometry is handled by ``_odom_<mode>``.
A new mode is a new entry and its handler.

- ``off``: no wrench (the zero ack on simulated time); ``dp`` (station, alias 'station'):
  today's DP on the setpoint through eq. 43;
- pilot modes, the stick (``on_stick``: [surge, sway, heave, yaw] in [-1, 1], released after
  STICK_TIMEOUT_S without a new one): ``manual``, stick to wrench (STICK_WRENCH_FRACTION of
  max_wrench at full stick), and ``assisted``, the stick sets a body velocity reference per
  axis, a released axis is captured at its braking stop point (guidance.assisted); on either,
  the holds ``depth_hold`` and ``heading_hold`` give heave and yaw to the law;
- plan modes (guidance.plan): ``goto``, ``path`` and ``survey`` follow their plan and, at its
  end, hand over to ``dp`` at rest on the goal;
- ``stale``: engaged without fresh odometry, no wrench; back to the mode it left (a plan mode:
  ``dp`` braked from the vehicle's state, as dp/hold).
- net modes (guidance.net_follow, fed by ``on_net`` with the forward DVL's net-relative
  estimate): ``net_follow`` holds ``net_distance_m`` to the net facing it and traverses along it
  at ``net_speed`` (the surge stick moves the distance, down to the keep-out); ``net_survey``
  flies the boustrophedon rows of the ``net_sector_*`` sector (guidance.net_sector). A lost lock
  stops the traverse and backs off ``net_backoff_m``, the lock back resumes it. They start only
  on a lock; the cage geofence's margin does not apply to their reference (the net they measure
  does). Once a net plane has been seen, the keep-out (``net_keep_out_m`` + 0.2 m to that plane)
  refuses setpoints, go-to goals and waypoints closer than it, fades sticks toward the net and
  in manual pushes back like the cage's net wall.

Every switch is bumpless: the new reference starts at the reference the law tracked (or at the
vehicle when none was tracked: off, manual), braked if it moves. ``dp/hold`` brakes from the
vehicle's state like the engage and holds the stop point. The site's cage (rov_msgs_py.site)
refuses setpoints, go-to goals and path or survey waypoints outside radius - margin with the
reason, clamps latched stop points into it, and fades stick commands toward the net.
"""

import math
from dataclasses import dataclass

import numpy as np

from rov_dp_controller import fault_heading as fh
from rov_dp_controller import guidance as gd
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
from rov_msgs_py.site import load_site
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

LOG, WRENCH, STATE, ENABLED, SETPOINT, MODE = (
    'log',
    'wrench',
    'state',
    'enabled',
    'setpoint',
    'mode',
)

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
#: a stick older than this (node clock, s) counts as released (a lost joystick stops flying)
STICK_TIMEOUT_S = 0.5
#: manual: the wrench at full stick, a fraction of max_wrench per axis
STICK_WRENCH_FRACTION = 0.5
#: flying: a reference slower than this (m/s, rad/s) and ...
FLY_REST_SPEED = 1e-3
#: ... accelerating less than this (m/s^2, rad/s^2) is at rest (the adaptation runs)
FLY_REST_ACCEL = 1e-3
#: flying with a moving reference: the Psi entries that adapt (1; g_z and the current) and
#: those held (0; M, D_l, D_n: the feed-forward carries the nominal model)
FLY_MASK = np.r_[np.zeros(12), np.ones(3)]
#: flying: the PD beside the law on the error to the reference, body [X, Y, Z, N] per m (rad)
#: and per m/s (rad/s)
FLY_KP = np.array([80.0, 80.0, 0.0, 20.0])
FLY_KD = np.array([120.0, 120.0, 0.0, 10.0])
#: flying: the Munk moment (M_A,v - M_A,u) u_r v_r of the relative flow (DpSupervisor.
#: _munk_moment) is fed forward with a coefficient k learnt while flying by a normalised
#: gradient, k_dot = -MUNK_GAIN e_psi phi / (phi^2 + MUNK_PHI_EPS) with phi = u_r v_r, within
#: [0, MUNK_K_MAX (M_A,v - M_A,u)], from MUNK_PRIOR (M_A,v - M_A,u) at every engage (kept across
#: mode switches). The paper's 4-DOF model (its plant and its law) has no such moment, the 6-DOF
#: plant has it (Fossen's C_A(nu_r) nu_r): learnt, not assumed (a prior at the vehicle file's
#: value is wrong on the 4-DOF plant: 2.7 deg there). It replaces a yaw integral (5 N m/(rad
#: s)), which held the moment of the motion after the stop (the heading error after a release).
#: The normalisation gives the learnt moment k phi an integral action of MUNK_GAIN N m/(rad s)
#: on the heading error at any speed above sqrt(MUNK_PHI_EPS) (0.14 m/s per axis): the plain
#: gradient (1000 e phi) had 1000 phi^2, 0.2 at the 0.14 m/s of a stick's first second, and
#: learnt the moment only after the heading had gone 3.9 deg off (the 6-DOF manual case);
#: faster is limited by the yaw loop (as is a stiffer yaw PD, FLY_KP): the gain 30 or the
#: eps 1e-4 oscillates on the 6-DOF plant, as did the plain gradient at 2000.
MUNK_GAIN = 16.0
MUNK_PHI_EPS = 4e-4
MUNK_K_MAX = 2.0
MUNK_PRIOR = 0.0
#: manual: the stick's wrench through a first-order lag of this time constant (s): a stick
#: step would step the thrust (slew-limited thrusters give the yaw a transient)
MANUAL_STICK_TAU_S = 0.5
#: manual entered from an engaged mode: the law's last wrench fades out over this (s)
MANUAL_TRIM_S = 5.0
#: flying: the share of the nominal inertia in the acceleration feed-forward. A switch starts a
#: new reference whose acceleration may step (a brake, a plan's ramp): the full M a would step
#: the thrust by M da (0.10 of the thrusters' maximum measured at goto -> manual); 0.6 keeps
#: the speed limit of a go-to within 0.33 m/s on both plants (scripts/missions.py)
FF_ACCEL = 0.6
#: manual: the net wall's spring (N/m) and damper (N s/m) beyond radius - margin - fade_m
NET_WALL_KP = 200.0
NET_WALL_KD = 400.0
#: net following: the surge stick moves the distance reference at this rate (m/s at full
#: stick, toward the net forward), up to NET_STICK_DISTANCE_MAX (m)
NET_STICK_DISTANCE_RATE = 0.2
NET_STICK_DISTANCE_MAX = 5.0
#: manual: the keep-out's wall, spring (N/m) and damper (N s/m) within fade of the keep-out
KEEP_OUT_WALL_KP = 800.0
KEEP_OUT_WALL_KD = 600.0
#: a stick limited by the keep-out is logged at most once per this (odometry s)
NET_LOG_S = 10.0
#: in_position: inside these of the setpoint (N-E distance and depth m, heading deg) ...
IN_POSITION_TOL = (0.10, 0.10, 2.0)
#: ... for this long (odometry time, s)
IN_POSITION_S = 5.0


@dataclass(frozen=True)
class Mode:
    """level: dp/state's level in the mode (a position alarm raises OK to WARN); engaged: DP is
    on (dp/enabled true, a wrench on every odometry); kind: 'station', 'pilot' (the stick),
    'plan' (a guidance plan) or ''."""

    level: int
    engaged: bool
    kind: str = ''


MODES = {
    'off': Mode(OK, engaged=False),
    'manual': Mode(OK, engaged=True, kind='pilot'),
    'assisted': Mode(OK, engaged=True, kind='pilot'),
    'dp': Mode(OK, engaged=True, kind='station'),
    'goto': Mode(OK, engaged=True, kind='plan'),
    'path': Mode(OK, engaged=True, kind='plan'),
    'survey': Mode(OK, engaged=True, kind='plan'),
    'net_follow': Mode(OK, engaged=True, kind='net'),  # guidance.net_follow
    'net_survey': Mode(OK, engaged=True, kind='net'),
    'stale': Mode(ERROR, engaged=True),  # engaged, but no wrench until odometry is back
}
#: other names of a mode
MODE_ALIASES = {'station': 'dp'}
#: the modes set_mode switches to (the plan modes start with goto / follow_path / survey)
SELECTABLE_MODES = ('off', 'manual', 'assisted', 'dp', 'net_follow', 'net_survey')
#: the values of the ``mode`` parameter: the selectable modes, their aliases and the plan modes
#: (shown while they run; survey starts the pattern of the survey_* parameters)
PARAM_MODES = SELECTABLE_MODES + tuple(MODE_ALIASES) + ('goto', 'path', 'survey')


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

    def __init__(self, params, ack_when_off: bool = False, site=None):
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
        # the pilot and plan modes (guidance), the cage (rov_msgs_py.site)
        self.site = site if site is not None else load_site(p['site_file'])
        self.cage = self.site.cage
        self.assist = gd.AssistedReference()
        self.stick = np.zeros(4)
        self.stick_rx_ns = None
        self._bad_stick_logged = False
        self.holds = {'depth': False, 'heading': False}
        self.plan = None
        self.plan_t0 = None  # odometry time of the plan's first step
        self.progress = None  # the plan's progress at the last step
        self._resume_mode = 'dp'  # the mode that went stale
        self._in_since = None  # odometry time since which the vehicle is in position
        self.in_position = False
        self._now_ns = 0  # node time of the odometry being handled
        # flown: a pilot or plan mode ran since the engage (the flying feed-forward and
        # adaptation hold apply from then until DP is off; station keeping never sets it)
        self.flown = False
        self._trim = None  # manual's fading trim: [start time or None, wrench]
        self._stick_f = np.zeros(4)  # manual's stick wrench through its first-order lag
        self._munk_k, self._munk_phi = 0.0, 0.0  # the Munk coefficient learnt while flying
        # net following (guidance.net_follow): the last net estimate, the keep-out, the follower
        self.net_est = None
        self.keep_out = gd.KeepOut(p['net_keep_out_m'])
        self.net = None
        self._net_fade_t = None  # odometry time of the last stick-limited warning
        self.net_limited = 0  # stick pushes toward the net that the keep-out limited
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
            self._station_for_setpoint('setpoint parameter')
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
        elif name in ('depth_hold', 'heading_hold'):
            p = self.params
            return self.set_holds(p['depth_hold'], p['heading_hold'], mirror=False)
        elif name.startswith('net_'):
            self._net_param(name, value)
        return out

    @staticmethod
    def _param_setpoint(value):
        try:
            return sp.setpoint_from_param(value)
        except sp.MessageError as e:
            raise ValueError(str(e)) from None

    def _validate_setpoint(self, eta_r, ws_min=None, ws_max=None, what='setpoint') -> np.ndarray:
        """eta_r through setpoint.validate_setpoint (the one setpoint check: finite, yaw and hard
        position limits) with the workspace (default: the current one), then the cage; yaw
        wrapped. Raises ValueError (MessageError) with the reason."""
        out = sp.validate_setpoint(
            eta_r,
            self.params['workspace_min'] if ws_min is None else ws_min,
            self.params['workspace_max'] if ws_max is None else ws_max,
        )
        why = self.cage.reason(out, what) or self.keep_out.reason(out, what)
        if why:
            raise ValueError(why)
        return out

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
        self._station_for_setpoint('setpoint')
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
        self._now_ns = now_ns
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
        mode = self._resume_mode
        self.t_prev = None
        if MODES[mode].kind == 'pilot':
            self._log('info', f'odometry is back: {mode} resumes')
            self.assist.reset(eta, nu, free=self._free_axes(mode))
            self._set_mode(mode)
        else:
            if mode != 'dp':  # the plan's clock ran on: hold where the vehicle stops
                self._log('info', f'odometry is back: {mode} ended, DP holds the stop point')
                self._latch_stop(eta, J(float(eta[3])) @ nu, 'odometry back')
                self.plan = None
            else:
                self._log('info', 'odometry is back: DP resumes')
                self.ref_model.reset(self.ref_model.eta_d)  # re-latch: no jump
            self._set_mode('dp')
        getattr(self, '_odom_' + self.mode)(t, eta, nu, P8, stamp_ns)

    def _step_dt(self, t):
        """The law's time step to the odometry time t, or None for a duplicate / out of order
        one (no output)."""
        if self.t_prev is None:
            dt = 0.0
        else:
            dt = t - self.t_prev
            if dt <= 0.0:
                return None
            if dt > MAX_DT:
                self._log('warn', f'odometry gap of {dt:.2f} s: restarting the step')
                dt = 0.0
        self.t_prev = t
        return dt

    def _odom_dp(self, t, eta, nu, P8, stamp_ns):
        dt = self._step_dt(t)
        if dt is None:
            return
        ref = self.ref_model.step(self.eta_r, dt)
        self._law_wrench(t, eta, nu, P8, stamp_ns, ref, dt)

    def _law_wrench(self, t, eta, nu, P8, stamp_ns, ref, dt, stick_tau=None, law_axes=None):
        """The law's wrench towards ref, published; law_axes: only those axes from the law, the
        others stick_tau (manual with holds)."""
        self._hold_adaptation(t, P8)
        if hasattr(self.law, 'set_achieved'):
            aw = self.achieved_wrench
            ok = (
                aw is not None
                and self.last_cmd is not None
                and abs(aw[0] - self.last_cmd[0]) <= ACHIEVED_MAX_AGE_S
            )
            self.law.set_achieved(self.last_cmd[1] if ok else None, aw[1] if ok else None)
        if self.flown and hasattr(self.law, 'adaptation_mask'):  # no model wind-up in motion
            self.law.adaptation_mask = FLY_MASK if self._ref_moving(ref) else None
        tau = self.law.compute(eta, nu, ref, dt)
        if self.flown:
            tau = tau + self._feed_forward(ref) + self._fly_pd(eta, nu, ref, dt)
        if not np.all(np.isfinite(tau)):
            self._log('error', 'law produced a non-finite wrench: no output, law reset')
            self.law.reset()
            return
        if law_axes is not None:
            tau = np.where(law_axes, tau, stick_tau)
        mw = np.asarray(self.params['max_wrench'])
        self.last_cmd = (t, np.array(tau))  # before the clip: anti-windup input
        tau = np.clip(tau, -mw, mw)
        self.last_ref, self.last_tau = ref, tau
        self._out.append((WRENCH, stamp_ns, tau))
        if self.degraded is None and law_axes is None:  # the environment, on healthy thrusters
            self.env_force.update(t, float(eta[3]), float(tau[0]), float(tau[1]))
        self._track_in_position(t, eta)
        self._publish_state(t=t)

    @staticmethod
    def _ref_moving(ref) -> bool:
        """The reference moves (flying): faster than FLY_REST_SPEED or accelerating."""
        v, a = np.asarray(ref[1], dtype=float), np.asarray(ref[2], dtype=float)
        return bool(np.max(np.abs(v)) > FLY_REST_SPEED or np.max(np.abs(a)) > FLY_REST_ACCEL)

    def _feed_forward(self, ref) -> np.ndarray:
        """Flying: the part of the nominal model (the vehicle file: M, D_l, D_n) along the
        reference that the law's estimates do not carry yet, tau_ff = (M - M_hat) nu_d_dot +
        ((D_l - D_l_hat) + (D_n - D_n_hat) |nu_d|) nu_d with nu_d = J(psi_d)^T eta_d_dot and
        nu_d_dot = J^T eta_d_ddot - S(r_d) nu_d: the law tracks a dynamically feasible
        reference from the first step instead of from its prior (zero by default); with
        estimates at the nominal model it adds nothing."""
        veh = self.vehicle
        M, Dl, Dn = veh.M, veh.D_l, veh.D_n
        est = getattr(self.law, 'Psi_hat', None)
        if est is not None:
            est = np.asarray(est, dtype=float)
            M, Dl, Dn = M - est[0:4], Dl - est[4:8], Dn - est[8:12]
        Jt = J(float(ref[0][3])).T
        nu_d = Jt @ np.asarray(ref[1], dtype=float)
        r = float(nu_d[3])
        nu_dd = Jt @ np.asarray(ref[2], dtype=float)
        nu_dd[0] += r * nu_d[1]
        nu_dd[1] -= r * nu_d[0]
        tau = FF_ACCEL * M * nu_dd + (Dl + Dn * np.abs(nu_d)) * nu_d
        tau[3] += self._munk_moment(ref, est)
        return tau

    def _munk_prior(self) -> float:
        return MUNK_PRIOR * max(float(self.vehicle.M_A[1] - self.vehicle.M_A[0]), 0.0)

    def _munk_moment(self, ref, est) -> float:
        """Flying: the yaw moment (N m) that cancels the added-mass (Munk) moment of the
        relative flow, (M_A,v - M_A,u) u_r v_r with nu_r = nu_d - R(psi_d)^T v_c: a body moving
        obliquely through the water turns (Fossen's C_A(nu_r) nu_r; the 6-DOF plant has it, the
        paper's 4-DOF model and its law do not). v_c is the current velocity that gives the law's
        current force estimate (Psi_hat 13:15, NED) through the surge / sway damping, as the
        simulator turns a current force into a current (0 without an estimate)."""
        veh = self.vehicle
        vc = np.zeros(2)
        if est is not None and len(est) >= 15:
            for i in range(2):
                f, dl, dn = float(est[13 + i]), float(veh.D_l[i]), float(veh.D_n[i])
                a = abs(f)
                v = a / dl if dn <= 0.0 else 2.0 * a / (dl + math.sqrt(dl * dl + 4.0 * dn * a))
                vc[i] = math.copysign(v, f)
        psi = float(ref[0][3])
        c, s = math.cos(psi), math.sin(psi)
        v = np.asarray(ref[1], dtype=float)
        ur = c * (v[0] - vc[0]) + s * (v[1] - vc[1])
        vr = -s * (v[0] - vc[0]) + c * (v[1] - vc[1])
        self._munk_phi = ur * vr
        return self._munk_k * ur * vr

    def _fly_pd(self, eta, nu, ref, dt=0.0) -> np.ndarray:
        """Flying: a body-frame PD on the error to the reference (FLY_KP, FLY_KD) beside the
        law, whose field-trial gains are soft in N, E and yaw (K1 0.5, K2 30: 16 N/m; yaw K1
        10, K2 0.5: 6 N m/rad) and rely on the adaptation, which a moving vehicle perturbs; the
        step also adapts the Munk coefficient on the heading error (MUNK_GAIN, normalised)."""
        e = np.asarray(eta, dtype=float) - np.asarray(ref[0], dtype=float)
        e[3] = wrap_angle_array(e[3])
        Jt = J(float(eta[3])).T
        ev = np.asarray(nu, dtype=float) - Jt @ np.asarray(ref[1], dtype=float)
        eb = Jt @ e
        kmax = MUNK_K_MAX * abs(float(self.vehicle.M_A[1] - self.vehicle.M_A[0]))
        phi = self._munk_phi
        k = self._munk_k - MUNK_GAIN * float(eb[3]) * phi / (phi * phi + MUNK_PHI_EPS) * dt
        self._munk_k = min(max(k, 0.0), kmax)
        return -FLY_KP * eb - FLY_KD * ev

    def _track_in_position(self, t, eta):
        """in_position: station or a plan, within IN_POSITION_TOL of the setpoint for
        IN_POSITION_S."""
        inside = False
        if MODES[self.mode].kind in ('station', 'plan') and self.eta_r is not None:
            e = np.asarray(eta, dtype=float) - self.eta_r
            tol_ne, tol_d, tol_yaw = IN_POSITION_TOL
            inside = (
                math.hypot(e[0], e[1]) <= tol_ne
                and abs(e[2]) <= tol_d
                and abs(math.degrees(wrap_angle_array(e[3]))) <= tol_yaw
            )
        if not inside:
            self._in_since = None
        elif self._in_since is None:
            self._in_since = t
        self.in_position = self._in_since is not None and t - self._in_since >= IN_POSITION_S

    def _odom_plan(self, t, eta, nu, P8, stamp_ns):
        dt = self._step_dt(t)
        if dt is None:
            return
        if self.plan_t0 is None:
            self.plan_t0 = t
        tp = t - self.plan_t0
        ref = self.plan.at(tp)
        self.progress = self.plan.progress(tp, eta)
        self._law_wrench(t, eta, nu, P8, stamp_ns, ref, dt)
        if self.plan.done(tp):  # eq. 43 at rest on the goal
            self.eta_r = self.plan.goal.copy()
            self.ref_model.reset(self.eta_r)
            self._log('info', f'{self.mode} done: holding {fmt_setpoint(self.eta_r)}')
            self.plan = None
            self._set_mode('dp')

    _odom_goto = _odom_path = _odom_survey = _odom_plan

    def _free_axes(self, mode):
        """The axes the reference leaves to the vehicle: manual's unheld ones."""
        if mode != 'manual':
            return (False,) * 4
        return (True, True, not self.holds['depth'], not self.holds['heading'])

    def _stick_now(self):
        if self.stick_rx_ns is None or (self._now_ns - self.stick_rx_ns) * 1e-9 > STICK_TIMEOUT_S:
            return np.zeros(4)
        return self.stick

    def _stick_wrench(self, eta, stick):
        """Manual: the stick's body wrench, its push toward the net faded (site.Cage.fade)."""
        tau = stick * STICK_WRENCH_FRACTION * np.asarray(self.params['max_wrench'], dtype=float)
        c, s = math.cos(float(eta[3])), math.sin(float(eta[3]))
        f = self._fence(eta[:3], [c * tau[0] - s * tau[1], s * tau[0] + c * tau[1], tau[2]])
        return np.array([c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2], tau[3]])

    def _trim_now(self, t) -> np.ndarray:
        """Manual entered from an engaged mode: the wrench the law gave last, faded out along a
        raised cosine over MANUAL_TRIM_S (the stick axes take over without a thrust step)."""
        if self._trim is None:
            return np.zeros(4)
        if self._trim[0] is None:
            self._trim[0] = t
        tau = t - self._trim[0]
        if tau >= MANUAL_TRIM_S:
            self._trim = None
            return np.zeros(4)
        return 0.5 * (1.0 + math.cos(math.pi * tau / MANUAL_TRIM_S)) * self._trim[1]

    def _net_wall(self, eta, nu) -> np.ndarray:
        """Manual: the net as a wall. Within fade_m of radius - margin (where the stick's push
        fades out) a radial spring and damper pushes back (only inward), so that neither the
        current nor the vehicle's momentum carries it into the net. -> body [X, Y, 0, 0]."""
        cg = self.cage
        dn, de = float(eta[0]) - cg.centre_n, float(eta[1]) - cg.centre_e
        r = math.hypot(dn, de)
        r_wall = cg.inner_radius_m - cg.fade_m
        if r <= r_wall or r < 1e-9:
            return np.zeros(4)
        c, s = math.cos(float(eta[3])), math.sin(float(eta[3]))
        un, ue = dn / r, de / r
        vr = (c * nu[0] - s * nu[1]) * un + (s * nu[0] + c * nu[1]) * ue
        f = -(NET_WALL_KP * (r - r_wall) + NET_WALL_KD * max(float(vr), 0.0))
        fn, fe = f * un, f * ue
        return np.array([c * fn + s * fe, -s * fn + c * fe, 0.0, 0.0])

    def _odom_pilot(self, t, eta, nu, P8, stamp_ns):
        dt = self._step_dt(t)
        if dt is None:
            return
        stick = self._stick_now()
        held = (False, False, self.holds['depth'], self.holds['heading'])
        free = self._free_axes(self.mode)
        if self.mode == 'manual':
            k = 1.0 - math.exp(-dt / MANUAL_STICK_TAU_S)
            self._stick_f = self._stick_f + k * (self._stick_wrench(eta, stick) - self._stick_f)
            tau_s = self._stick_f + self._net_wall(eta, nu) + self._trim_now(t)
            tau_s = tau_s + self._keep_out_wall(eta, nu)
            if not any(held):  # the stick alone; the reference follows the vehicle
                self.assist.step(dt, stick, eta, nu, free=free)
                mw = np.asarray(self.params['max_wrench'])
                tau = np.clip(tau_s, -mw, mw)
                self.last_cmd = (t, np.array(tau_s))
                self.last_ref, self.last_tau = None, tau
                self._out.append((WRENCH, stamp_ns, tau))
                self._track_in_position(t, eta)
                self._publish_state(t=t)
                return
            ref = self.assist.step(dt, stick, eta, nu, held=held, free=free)
            self._law_wrench(t, eta, nu, P8, stamp_ns, ref, dt, tau_s, np.array(held))
            return
        ref = self.assist.step(dt, stick, eta, nu, held=held, free=free, fence=self._fence)
        self._law_wrench(t, eta, nu, P8, stamp_ns, ref, dt)

    _odom_manual = _odom_assisted = _odom_pilot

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
    def _latch_stop(self, eta, eta_dot, source):
        """The reference brakes from (eta, eta_dot) with engage_brake_s (0: at rest at eta) and
        its stop point, clamped into the cage and the workspace, becomes the setpoint."""
        T = self.params['engage_brake_s']
        if T > 0.0:
            # the reference brakes the moving vehicle; its stop point is the setpoint
            stop = self.ref_model.start_braking(eta, eta_dot, T)
            self.eta_r = self._clamp_ws(self.cage.clamp(stop))
            adj = self._fault_adjust(self.eta_r, source)
            if adj is not self.eta_r:
                self.ref_model.end_braking()  # a new heading: eq. 43 from the braking state
                self.eta_r = adj
        else:
            self.eta_r = self._fault_adjust(self._clamp_ws(self.cage.clamp(eta)), source)
            self.ref_model.reset(eta)
        self._mirror_setpoint(self.eta_r)

    def _engage(self, latch: bool):
        t, eta, nu, _ = self.odom
        if latch:
            self._latch_stop(eta, J(float(eta[3])) @ nu, 'dp/enable')
        else:
            self.ref_model.reset(eta)
        self._engaged_from_off('dp')
        self._log('info', f'DP engaged, setpoint {fmt_setpoint(self.eta_r)}')

    def _engaged_from_off(self, mode):
        if self.params['reset_estimates_on_enable']:
            self.law.reset()
        self.flown = False
        self._munk_k, self._munk_phi = self._munk_prior(), 0.0
        if hasattr(self.law, 'adaptation_mask'):
            self.law.adaptation_mask = None
        self.t_prev = None
        self.last_cmd = None
        self._set_mode(mode)
        self._out.append((ENABLED, self.enabled))

    def _reference(self):
        """(eta, eta_dot, eta_ddot, from_law) to start a new reference at: the one the law
        tracked at the last step, else the vehicle's pose and NED velocity."""
        if MODES[self.mode].engaged and self.mode != 'stale' and self.last_ref is not None:
            return tuple(np.array(x, dtype=float) for x in self.last_ref) + (True,)
        _t, eta, nu, _ = self.odom
        eta = np.array(eta, dtype=float)
        return eta, J(float(eta[3])) @ np.asarray(nu, dtype=float), np.zeros(4), False

    def _station_for_setpoint(self, source):
        """A new setpoint in a pilot or plan mode: station (dp) from the current reference."""
        if MODES[self.mode].kind not in ('pilot', 'plan', 'net'):
            return
        eta, v, a, _law = self._reference()
        self.ref_model.reset(eta, v, a)
        self.plan = None
        self._log('info', f'{source}: {self.mode} ends, DP to the new setpoint')
        self._set_mode('dp')

    def _clamp_ws(self, eta):
        out = np.array(eta, dtype=float)
        out[:3] = np.clip(out[:3], self.params['workspace_min'], self.params['workspace_max'])
        out[3] = wrap_angle_array(out[3])
        return out

    def _disengage(self):
        self.t_prev = None
        self.plan = None
        self._set_mode('off')
        self._out.append((ENABLED, self.enabled))
        self._log('info', 'DP disabled')

    def _set_mode(self, mode, reason=''):
        if MODES[mode].kind in ('pilot', 'plan', 'net'):
            self.flown = True
        if mode != self.mode:
            self._stick_f = np.zeros(4)
            self.mode = mode
            self._in_since, self.in_position = None, False
            self._publish_state(force=True, reason=reason)
            self._mirror_mode()

    def param_mode(self) -> str:
        """The mode as the ``mode`` parameter shows it: the mode, or while stale the one that
        resumes."""
        return self._resume_mode if self.mode == 'stale' else self.mode

    def _mirror_mode(self):
        self._out.append((MODE, self.param_mode(), self.holds['depth'], self.holds['heading']))

    def _refuse(self, what, msg, out):
        self._log('warn', f'{what} refused: {msg}')
        return False, msg, out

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
        """dp/hold: brake from the vehicle's state like the engage and hold the stop point
        (engage if off; a pilot or plan mode ends in dp). -> (success, message, events)."""
        out = self._begin()
        if not self._fresh_odom(now_ns):
            msg = 'no fresh odometry: cannot hold the current position'
            self._log('warn', f'dp/hold refused: {msg}')
            return False, msg, out
        if not self.enabled:
            self._engage(latch=True)
        else:
            _t, eta, nu, _ = self.odom
            self._latch_stop(eta, J(float(eta[3])) @ nu, 'dp/hold')
            self.plan = None
            if self.mode != 'dp':
                self._set_mode('dp')
            else:
                self._publish_state(force=True)
        return True, f'holding {fmt_setpoint(self.eta_r)}', out

    def set_mode(self, now_ns: int, mode: str, depth_hold=None, heading_hold=None):
        """Switch to ``mode`` (SELECTABLE_MODES or a MODE_ALIASES name), bumpless;
        depth_hold / heading_hold (None: unchanged) give heave / yaw to the law in manual and
        assisted. -> (success, message, events)."""
        out = self._begin()
        mode = MODE_ALIASES.get(mode, mode)
        if mode not in SELECTABLE_MODES:
            names = ', '.join(SELECTABLE_MODES + tuple(MODE_ALIASES))
            why = 'started by its own command' if mode in MODES else f'not one of {names}'
            return self._refuse('mode', f'{mode!r}: {why}', out)
        if mode == 'off':
            if self.enabled:
                self._disengage()
            return True, 'DP disabled', out
        if not self._fresh_odom(now_ns):
            return self._refuse('mode', f'no fresh odometry: cannot start {mode}', out)
        if MODES[mode].kind == 'net':
            return self._start_net(mode, out)
        holds = dict(self.holds)
        if depth_hold is not None:
            self.holds['depth'] = bool(depth_hold)
        if heading_hold is not None:
            self.holds['heading'] = bool(heading_hold)
        hold_text = ', '.join(k + ' hold' for k, v in self.holds.items() if v) or 'no holds'
        pilot = MODES[mode].kind == 'pilot'
        if holds != self.holds:
            self._mirror_mode()
        if mode == self.mode:
            if holds != self.holds and pilot:
                self._log('info', f'mode {mode}: {hold_text}')
                self._publish_state(force=True)
            return True, f'mode {mode}' + (f' ({hold_text})' if pilot else ''), out
        if not self.enabled:
            if mode == 'dp':
                self._engage(latch=True)
                return True, f'mode dp, holding {fmt_setpoint(self.eta_r)}', out
            _t, eta, nu, _ = self.odom
            self.assist.reset(eta, nu, free=self._free_axes(mode))
            self._engaged_from_off(mode)
        else:
            eta_d, v, a, from_law = self._reference()
            self.plan = None
            if mode == 'dp':
                self._latch_stop(eta_d, v, f'mode {mode}')
            else:
                _t, eta, nu, _ = self.odom
                ref = (eta_d, v, a) if from_law else None
                self.assist.reset(eta, nu, ref=ref, free=self._free_axes(mode))
                if mode == 'manual' and self.mode != 'stale':
                    self._trim = [None, np.array(self.last_tau, dtype=float)]
            self._set_mode(mode)
        text = f'mode {mode}' + (f' ({hold_text})' if pilot else '')
        if mode == 'dp':
            text += f', holding {fmt_setpoint(self.eta_r)}'
        self._log('info', text)
        return True, text, out

    def on_stick(self, now_ns: int, axes) -> list:
        """A stick [surge, sway, heave, yaw] in [-1, 1] (clipped) at node time now_ns, used by
        the pilot modes until STICK_TIMEOUT_S without a new one."""
        out = self._begin()
        a = np.asarray(axes, dtype=float).reshape(-1)
        if a.shape != (4,) or not np.all(np.isfinite(a)):
            self._log('warn', f'stick rejected: need 4 finite axes, got {list(a)}')
            return out
        self.stick = np.clip(a, -1.0, 1.0)
        self.stick_rx_ns = now_ns
        self._bad_stick_logged = False
        return out

    def on_stick_error(self, now_ns: int, reason: str) -> list:
        """A stick input (joy, dp/cmd_vel) that could not be used (reason): dropped, and the
        stick is released at once (a garbled stream never flies on its last good value);
        logged once per run of bad ones."""
        out = self._begin()
        self.stick = np.zeros(4)
        self.stick_rx_ns = now_ns
        if not self._bad_stick_logged:
            self._log('warn', f'stick input dropped, stick released: {reason}')
            self._bad_stick_logged = True
        return out

    def on_cmd_vel(self, now_ns: int, velocity) -> list:
        """A body velocity [u, v, w, r] (m/s, rad/s) for assisted flying: the stick that asks
        for it (guidance.AssistLimits: clipped to the full-stick velocity per axis, 0 =
        released), through on_stick."""
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if v.shape != (4,) or not np.all(np.isfinite(v)):
            return self.on_stick_error(now_ns, f'cmd_vel needs 4 finite values, got {list(v)}')
        lim = self.assist.limits
        frac = np.minimum(np.abs(v) / np.asarray(lim.velocity, dtype=float), 1.0)
        stick = np.where(v != 0.0, np.sign(v) * (lim.deadband + frac * (1.0 - lim.deadband)), 0.0)
        return self.on_stick(now_ns, stick)

    def set_holds(self, depth_hold=None, heading_hold=None, mirror=True) -> list:
        """Auto-depth / auto-heading of manual and assisted (None: unchanged), in any mode
        (used when a pilot mode runs); mirror: a MODE event (not for the parameters' own
        change: the rest of their set is not applied yet)."""
        out = self._begin()
        new = dict(self.holds)
        if depth_hold is not None:
            new['depth'] = bool(depth_hold)
        if heading_hold is not None:
            new['heading'] = bool(heading_hold)
        if new == self.holds:
            return out
        self.holds = new
        if MODES[self.mode].kind == 'pilot':
            text = ', '.join(k + ' hold' for k, v in new.items() if v) or 'no holds'
            self._log('info', f'mode {self.mode}: {text}')
            self._publish_state(force=True)
        if mirror:
            self._mirror_mode()
        return out

    def on_input_error(self, what: str, reason: str) -> list:
        """A go-to goal or a path message that could not be read: refused with the reason."""
        out = self._begin()
        self._refuse(what, reason, out)
        return out

    def pilot_action(self, now_ns: int, action: str) -> list:
        """A gamepad button (rov_msgs_py.joy.ACTIONS): a mode (holds unchanged), dp/hold, or
        a hold toggled."""
        if action in ('depth_hold', 'heading_hold'):
            key = action.split('_')[0]
            return self.set_holds(**{action: not self.holds[key]})
        if action == 'hold':
            return self.hold(now_ns)[2]
        return self.set_mode(now_ns, action)[2]

    # ------------------------------------------------------------------ the mode parameter
    @staticmethod
    def _param_survey(values):
        """The survey the survey_* parameters describe (guidance.Survey); ValueError."""
        pattern = values['survey_pattern']
        if pattern == 'lawnmower':
            return gd.lawnmower(
                values['survey_origin'],
                values['survey_length_m'],
                values['survey_width_m'],
                values['survey_line_heading_deg'],
                values['survey_spacing_m'],
                values['survey_depth_m'],
                values['survey_speed'],
                values['survey_heading'],
            )
        flat = list(values['survey_lines'])
        if len(flat) % 4:
            raise ValueError(f'survey_lines holds N1, E1, N2, E2 per line: {len(flat)} values')
        lines = [(flat[i : i + 2], flat[i + 2 : i + 4]) for i in range(0, len(flat), 4)]
        return gd.transects(
            lines, values['survey_depth_m'], values['survey_speed'], values['survey_heading']
        )

    def check_mode_param(self, now_ns: int, values):
        """Why the ``mode`` parameter cannot take values['mode'] (the staged full set), or
        None: the checks of set_mode, and for survey those of the survey_* parameters'
        pattern (follow_path's)."""
        mode = MODE_ALIASES.get(values['mode'], values['mode'])
        if mode == 'survey':
            try:
                survey = self._param_survey(values)
            except ValueError as e:
                return f'survey: {e}'
            return self._path_reason(now_ns, survey.waypoints, 'survey')
        if mode in ('goto', 'path'):
            if mode == self.param_mode():
                return None
            return (
                f'mode {mode} starts with its input (goto: a pose on dp/goto; path: a '
                'nav_msgs/Path on dp/path), not with the mode parameter'
            )
        if mode in ('off', self.mode):
            return None
        if not self._fresh_odom(now_ns):
            return f'no fresh odometry: cannot start {mode}'
        if MODES.get(mode) is not None and MODES[mode].kind == 'net':
            return self._net_reason(mode, values)
        return None

    def apply_mode_param(self, now_ns: int) -> list:
        """The ``mode`` parameter (checked by check_mode_param) applied: set_mode with the
        depth_hold / heading_hold parameters, or survey starts the survey_* pattern."""
        p = self.params
        mode = MODE_ALIASES.get(p['mode'], p['mode'])
        if mode == 'survey':
            try:
                _ok, _msg, out = self.survey(now_ns, self._param_survey(p))
            except ValueError as e:  # checked before: not reached
                out = self._begin()
                self._refuse('survey', str(e), out)
        elif mode in ('goto', 'path'):
            out = self._begin()
        else:
            _ok, _msg, out = self.set_mode(now_ns, mode, p['depth_hold'], p['heading_hold'])
        if p['mode'] != self.param_mode():  # an alias, or refused after all
            self._mirror_mode()
        return out

    def goto(self, now_ns: int, goal, speed=None, limits=None):
        """To goal [N, E, D, psi (rad)] on a straight line from the current reference, within
        ``limits`` (guidance.Limits; ``speed`` m/s overrides its speed), at rest there, then
        dp. Refused outside the workspace or the cage. -> (success, message, events)."""
        out = self._begin()
        lim = limits or gd.Limits()
        try:
            if speed is not None:
                lim = gd.Limits(**{**lim.__dict__, 'speed': float(speed)})
            lim.check()
            goal = self._validate_setpoint(np.asarray(goal, dtype=float), what='goto goal')
        except ValueError as e:
            return self._refuse('goto', str(e), out)
        if not self._fresh_odom(now_ns):
            return self._refuse('goto', 'no fresh odometry', out)
        goal = self._fault_adjust(goal, 'goto')
        eta_d, v, _a, from_law = self._reference()
        plan = gd.goto_plan(eta_d, v, goal, lim)
        self._start_plan('goto', plan, from_law)
        dist = float(np.linalg.norm(goal[:3] - eta_d[:3]))
        text = (
            f'goto {fmt_setpoint(goal)} at {lim.speed:g} m/s: {dist:.2f} m in {plan.duration:.1f} s'
        )
        self._log('info', text)
        return True, text, out

    def follow_path(
        self,
        now_ns: int,
        waypoints,
        speed,
        heading='path',
        heading_value=None,
        limits=None,
        kind='path',
    ):
        """Waypoints (N x 3 [N, E, D]) leg by leg at ``speed`` from the current reference
        (guidance.path_plan: heading 'path', 'fixed' (heading_value rad) or 'point'
        (heading_value (N, E))), then dp on the last one. Refused if a waypoint lies outside
        the workspace or the cage. -> (success, message, events)."""
        out = self._begin()
        what = kind
        try:
            wp = np.asarray(waypoints, dtype=float)
            why = self._path_reason(now_ns, wp, what)
            if why:
                raise ValueError(why)
            eta_d, v, _a, from_law = self._reference()
            plan = gd.path_plan(eta_d, v, wp, speed, heading, heading_value, limits, kind)
        except ValueError as e:
            return self._refuse(what, str(e), out)
        self._start_plan(kind, plan, from_law)
        text = (
            f'{kind}: {len(wp)} waypoints at {float(speed):g} m/s, heading {heading}, '
            f'{plan.duration:.1f} s'
        )
        self._log('info', text)
        return True, text, out

    def _path_reason(self, now_ns: int, wp, what: str):
        """Why the waypoints wp (N x 3) cannot be flown now, or None: shape, workspace,
        cage, fresh odometry."""
        if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) == 0 or not np.all(np.isfinite(wp)):
            return 'waypoints must be a non-empty, finite N x 3 list of [N, E, D]'
        lo = np.asarray(self.params['workspace_min'])
        hi = np.asarray(self.params['workspace_max'])
        for k, q in enumerate(wp):
            if np.any(q < lo) or np.any(q > hi):
                return f'{what} waypoint {k} {list(q)} is outside the workspace'
        why = self.cage.path_reason(wp, what) or self.keep_out.path_reason(wp, what)
        if why:
            return why
        if not self._fresh_odom(now_ns):
            return 'no fresh odometry'
        return None

    def survey(self, now_ns: int, survey, limits=None, **pattern_args):
        """A survey (guidance.Survey, or a guidance.PATTERNS name with its arguments) through
        follow_path in mode survey. -> (success, message, events)."""
        if isinstance(survey, str):
            try:
                survey = gd.PATTERNS[survey](**pattern_args)
            except (KeyError, TypeError, ValueError) as e:
                out = self._begin()
                return self._refuse('survey', f'{survey}: {e}', out)
        return self.follow_path(
            now_ns,
            survey.waypoints,
            survey.speed,
            survey.heading,
            survey.heading_value,
            limits,
            kind='survey',
        )

    def _start_plan(self, mode, plan, from_law):
        from_off = not self.enabled
        self.plan, self.progress = plan, None
        # the plan starts where the law's last reference was (its time), else at the next step
        self.plan_t0 = self.t_prev if (from_law and not from_off) else None
        self.eta_r = plan.goal.copy()
        self._mirror_setpoint(self.eta_r)
        if from_off:
            self._engaged_from_off(mode)
        elif mode != self.mode:
            self._set_mode(mode)
        else:
            self._in_since, self.in_position = None, False
            self._publish_state(force=True)

    def tick(self, now_ns: int) -> list:
        """The odometry watchdog (10 Hz timer): engaged without fresh odometry -> stale."""
        out = self._begin()
        if not self.enabled or self.mode == 'stale':
            return out
        if not self._fresh_odom(now_ns):
            self._log(
                'warn',
                f'odometry older than {self.params["odom_timeout_s"]} s: '
                'stale, wrench output stopped',
            )
            self._resume_mode = self.mode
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
        v['in_position'] = int(self.in_position)
        kind = MODES[self.mode].kind
        if kind == 'pilot':
            v['depth_hold'] = int(self.holds['depth'])
            v['heading_hold'] = int(self.holds['heading'])
        elif kind == 'plan' and self.progress is not None:
            v.update(self.progress)
        elif kind == 'net' and self.net is not None:
            v.update(self.net.progress())
        if self.net_est is not None:
            v.update(self._net_values())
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

    # ------------------------------------------------------------------ net following
    def _fence(self, point, v_ned):
        """A stick's velocity or force toward the outside faded: the cage (site.Cage.fade) and,
        once a net plane has been seen, the keep-out (guidance.KeepOut.fade; logged once per
        push into it, with the distance)."""
        v = self.cage.fade(point, v_ned)
        ko = self.keep_out
        if ko.plane is not None:
            w = ko.fade(point, v)
            cut = float(np.hypot(*(np.asarray(v[:2]) - w[:2])))
            t = self.odom[0] if self.odom is not None else 0.0
            if cut > 1e-6 and (self._net_fade_t is None or t - self._net_fade_t >= NET_LOG_S):
                self._log(
                    'warn',
                    f'stick toward the net limited: {ko.plane.distance(point):.2f} m from the '
                    f'net (keep-out {ko.keep_out_m:g} m + {ko.buffer_m:g} m, fading over '
                    f'{ko.fade_m:g} m)',
                )
                self.net_limited += 1
                self._net_fade_t = t
            v = w
        return v

    def _keep_out_wall(self, eta, nu) -> np.ndarray:
        """Manual: the keep-out as a wall. Within fade_m of the keep-out (where the stick's push
        toward the net fades out) a spring and damper along the net plane's normal pushes back,
        so that neither the current nor the momentum carries the vehicle into the net.
        -> body [X, Y, 0, 0]."""
        ko = self.keep_out
        if ko.plane is None:
            return np.zeros(4)
        d_wall = ko.limit_m + ko.fade_m
        d = ko.plane.distance(eta)
        if d >= d_wall:
            return np.zeros(4)
        n = ko.plane.normal
        c, s = math.cos(float(eta[3])), math.sin(float(eta[3]))
        v_toward = (c * nu[0] - s * nu[1]) * n[0] + (s * nu[0] + c * nu[1]) * n[1]
        f = -(KEEP_OUT_WALL_KP * (d_wall - d) + KEEP_OUT_WALL_KD * max(float(v_toward), 0.0))
        fn, fe = f * n[0], f * n[1]
        return np.array([c * fn + s * fe, -s * fn + c * fe, 0.0, 0.0])

    def _net_param(self, name, value):
        """A net_* parameter changed: the keep-out, and the follower of a running net mode."""
        p = self.params
        self.keep_out.keep_out_m = float(p['net_keep_out_m'])
        if self.net is not None and MODES[self.mode].kind == 'net':
            self.net.cfg = self._net_config()
            if name == 'net_distance_m':
                self.net.set_distance(float(value))
            if name == 'net_direction' and not self.net.rows:
                self.net.direction = str(value)
            self._net_log()

    def _net_config(self, values=None):
        return gd.net_config_from_params(self.params if values is None else values)

    def _net_rows(self, values):
        a0, a1 = values['net_sector_azimuth_deg']
        z0, z1 = values['net_sector_depth_m']
        cg = self.cage
        return gd.net_sector(
            (cg.centre_n, cg.centre_e),
            a0,
            a1,
            z0,
            z1,
            values['net_row_spacing_m'],
            values['net_distance_m'],
            values['net_speed'],
        )

    def _net_reason(self, mode, values):
        """Why mode (net_follow / net_survey) cannot start with the parameter values, or None."""
        try:
            self._net_config(values).check()
            if mode == 'net_survey':
                self._net_rows(values)
        except ValueError as e:
            return f'{mode}: {e}'
        why = gd.net_usable(self.net_est)
        if why is not None:
            return f'{mode}: no net lock ({why})'
        return None

    def _start_net(self, mode, out):
        """net_follow / net_survey from the current reference (bumpless), on a net lock."""
        why = self._net_reason(mode, self.params)
        if why:
            return self._refuse('mode', why, out)
        p = self.params
        rows = self._net_rows(p).rows if mode == 'net_survey' else None
        cg = self.cage
        follower = gd.NetFollower(self._net_config(), (cg.centre_n, cg.centre_e), rows)
        _t, eta, nu, _ = self.odom
        if not self.enabled:
            eta_d = np.array(eta, dtype=float)
            follower.reset(eta_d, J(float(eta[3])) @ np.asarray(nu, dtype=float))
            follower.on_estimate(self.net_est, eta)
            self.net = follower
            self._engaged_from_off(mode)
        else:
            eta_d, v, _a, _from_law = self._reference()
            follower.reset(eta_d, v)
            follower.on_estimate(self.net_est, eta)
            self.net = follower
            self.plan = None
            self._set_mode(mode)
        self._net_log()
        text = (
            f'mode {mode}: {follower.cfg.distance_m:g} m from the net, {follower.cfg.speed:g} m/s '
            + (f'{len(rows)} rows' if rows else follower.cfg.direction)
        )
        self._log('info', text)
        return True, text, out

    def _net_log(self):
        if self.net is not None:
            for level, text in self.net.events:
                self._log(level, text)
            self.net.events.clear()

    def on_net(self, estimate) -> list:
        """A net-relative estimate (rov_ekf.net_relative.NetEstimate: locked, distance_m,
        rel_heading_rad, cov): the keep-out's plane (at the last odometry), the follower's
        input in a net mode; a lock change is logged."""
        out = self._begin()
        was = gd.net_usable(self.net_est) is None
        self.net_est = estimate
        ok = gd.net_usable(estimate) is None
        if ok and self.odom is not None and getattr(estimate, 'fresh', True):
            self.keep_out.plane = gd.NetPlane.from_estimate(estimate, self.odom[1])
        if ok != was:
            self._log('info' if ok else 'warn', 'net lock ' + ('acquired' if ok else 'lost'))
        if self.net is not None and MODES[self.mode].kind == 'net' and self.odom is not None:
            self.net.on_estimate(estimate, self.odom[1])
            self._net_log()
        if ok != was:
            self._publish_state(force=True)
        return out

    def _net_values(self) -> dict:
        e = self.net_est
        return {
            'net_lock': int(gd.net_usable(e) is None),
            'net_distance_m': float(e.distance_m),
            'net_rel_heading_deg': math.degrees(float(e.rel_heading_rad)),
        }

    def _odom_net(self, t, eta, nu, P8, stamp_ns):
        dt = self._step_dt(t)
        if dt is None:
            return
        stick = self._stick_now()
        if stick[0] != 0.0:  # surge toward the net: a closer distance, limited by the keep-out
            d = self.net.distance_ref - stick[0] * NET_STICK_DISTANCE_RATE * dt
            self.net.set_distance(min(d, NET_STICK_DISTANCE_MAX))
        ref = self.net.step(dt)
        self._net_log()
        self._law_wrench(t, eta, nu, P8, stamp_ns, ref, dt)

    _odom_net_follow = _odom_net_survey = _odom_net
