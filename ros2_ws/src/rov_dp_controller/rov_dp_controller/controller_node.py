"""DP controller node (ROS I/O only; the equations live in reference_model.py and laws/).

Runs the selected DP law on EVERY odometry message while DP is enabled and publishes dp/wrench
stamped with the odometry stamp (the lockstep ack chain of docs/architecture.md; on simulated time
a zero wrench while DP is off, which the allocator acks with zero thrust). Safety: setpoints
that are non-finite, outside the workspace or carry a bad quaternion are rejected (old one kept);
when odometry is older than odom_timeout_s (node time) the mode becomes 'stale' and no wrench is
published, so the allocator watchdog zeroes thrust. The EKF's position alarm (its /diagnostics
status ``position_alarm``: USBL fixes that the DVL-propagated motion contradicts are rejected and
the estimate dead-reckons) is forwarded into dp/state (``position_alarm`` 1 / 0 and
``position_alarm_reason``, level WARN) and logged; DP keeps holding on the estimate.

Fault heading (``fault_heading``, fault_heading.py): the controller follows ``thrusters/health``
with the allocator's DegradedAllocator (same vehicle file, the allocator's default strategy).
While the thrusters are healthy and DP holds, it estimates the horizontal environmental force in
NED from the commanded wrench (EnvironmentForceFilter); when a fault is flagged (and on later
health changes) the estimate freezes and, if the thrusters left cannot hold that force at the
setpoint heading, the setpoint heading (position unchanged) moves into a holdable sector
(``fault_heading_margin_deg`` inside it; the first sector the way the current turns the
vehicle), through the setpoint path (the
reference model turns the vehicle): station first, heading second. While degraded, operator
setpoints (topic, parameter, dp/hold, engage) with an unholdable heading are adjusted the same
way (logged). Health back to all 1.0: logged, the heading stays (the operator decides).
"""

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import SubscriptionEventCallbacks
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from rov_dp_controller import fault_heading as fh
from rov_dp_controller.allocation import (
    DegradedAllocator,
    holding_headings,
    least_residual_heading,
    make_allocator,
    validate_health,
)
from rov_dp_controller.health import controller_health
from rov_dp_controller.laws import (
    GAIN_KEYS,
    RESET_KEYS,
    law_keys,
    law_names,
    law_params,
    make_law,
)
from rov_dp_controller.laws.adaptive_backstepping import (
    DISCRETIZATIONS,
    DISTURBANCE_MODELS,
    EXT_BOUND_DEFAULT,
    EXT_EPS_DEFAULT,
    EXT_LABELS,
    GAMMA_EXT_DEFAULT,
    PSI_EPS_DEFAULT,
    PSI_HI_DEFAULT,
    PSI_LO_DEFAULT,
    default_gamma,
)
from rov_dp_controller.laws.adaptive_backstepping import warm_up as warm_up_law_kernel
from rov_dp_controller.reference_model import ReferenceModel
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.kinematics import J, wrap_angle_array
from rov_msgs_py.node_utils import (
    CrossCheck,
    HealthPublisher,
    LeanNode,
    Param,
    ParamSet,
    spin_node,
)
from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

#: index of g_z in Psi (eq. 28 order)
GZ_INDEX = 12

#: the controller's default gains (issue 13): the field trial's (Appendix B) except heave,
#: K1_z 0.5 -> 1, K2_z 30 -> 90 and the g_z adaptation gain 50 -> 10 (its prior now comes from the
#: vehicle file, gz_prior_from_vehicle). With zero mass estimates the heave loop (eq. 15 with the
#: physical damping D) obeys, frozen-estimates, M s^3 + (D + K2) s^2 + (K1 K2 + 1 + g) s + K1 g = 0.
#: Routh-Hurwitz needs (D + K2)(K1 K2 + 1 + g) > M K1 g: the field trial's heave (0.5, 30, 50) only
#: just meets it for the Appendix A vehicle (slowest decay 0.017 /s: the slow +-0.2 m depth wander
#: measured on the 6-DOF plant) and misses it with +40 % mass or -40 % damping (a sustained depth
#: limit cycle, measured). (1, 90, 10) decays at >= 0.12 /s over M 270-630 kg, D 105-280 N s/m,
#: and a 49 N buoyancy error peaks at 0.5 m instead of 1.8 m (measured: scripts/robustness.py).
K1_DEFAULT = [0.5, 0.5, 1.0, 10.0]
K2_DEFAULT = [30.0, 30.0, 90.0, 0.5]
GZ_GAMMA_DEFAULT = 10.0
DEFAULT_GAMMA = [float(x) for x in default_gamma()]
DEFAULT_GAMMA[12] = GZ_GAMMA_DEFAULT

#: Upper bounds of the gain parameters: rclpy / ParamSet reject a value above them (and below the
#: minimum) with the reason logged and returned, the old value and its effect stay. Chosen from
#: the loop physics, far above any useful value (10x to 1e4x the defaults) and far below the
#: absurd (1e6 or 1e12 used to be accepted, measured: the vehicle 3.9 m off and 146 deg off a
#: minute after the gain was set back).
#: K1 (1/s) is the rate the kinematic error e1 is asked to decay at (eq. 13); the 50 Hz loop
#: (dt 0.02 s) cannot realise K1 dt >= 2 even with perfect velocity tracking (e1 <- (1 - K1 dt)
#: e1 diverges), so K1 < 2 / dt = 100 /s (defaults 0.5 .. 10).
K1_MAX = 100.0
#: K2 (N s/m, N m s/rad; eq. 15): 1e4 saturates max_wrench (800 N) at 0.08 m/s of velocity error
#: and is at the discrete damping limit 2 M / dt (M 144-450 kg: 1.4e4-4.5e4) of the
#: translational DOFs (defaults 0.5 .. 90).
K2_MAX = 1.0e4
#: Gamma (eq. 16): 10x the paper's largest (1000, Sec. 4.2), 200x the field trial's 50; above it
#: the update crosses the projection box psi_lo .. psi_hi within a few control steps.
GAMMA_MAX = 1.0e4
#: integral gains K_I (eq. 44; 1/s^2 per unit of K2): the Routh-Hurwitz limit of the field gains
#: is 5-31 (integral_backstepping.routh_hurwitz_ki_limit), 1e4 is far beyond any stable value.
K_I_MAX = 1.0e4
#: pd-bias (eq. 45): Kp (N/m, N m/rad) 1e4 saturates 800 N at 8 cm; Kd (N s/m) as K2.
KP_MAX = 1.0e4
KD_MAX = 1.0e4
#: sliding mode: the switching gain bound (N, N m) beyond ten times any max_wrench, its
#: adaptation rate (N per (m/s) s) 500x the default 2000, the boundary layer (m/s, rad/s) 10.
SMC_GAIN_MAX_MAX = 1.0e4
SMC_GAIN_RATE_MAX = 1.0e6
SMC_BOUNDARY_MAX = 10.0
#: bias observer time constants (s): a day
BIAS_TIME_CONSTANT_MAX = 1.0e5
#: |Psi| bounds of the projection box and of the prior psi_hat_initial: 20x the largest default
#: bound (5000)
PSI_ABS_MAX = 1.0e5
#: clip of the law output (N, N m): far above any thruster set of this class (the allocator clips
#: to what the thrusters can give)
MAX_WRENCH_MAX = 1.0e5

#: the odometry's horizontal velocity sigma (m/s) above which the adaptation is held: the EKF's
#: is ~0.010 with the field DVL (0.01 m/s at 5 Hz), ~0.02 with the harsh one, and passes
#: 0.05 about 2 s after the DVL is lost (issue 17, docs/results/faults.md: dvl-lost-30s); a
#: single missed DVL sample takes it to 0.03 (0.03 held the law 3 times in a nominal run)
FREEZE_VELOCITY_SIGMA_DEFAULT = 0.05
#: ... for this long (sim s) before the adaptation is held: the EKF's velocity sigma blips to
#: 0.05 for a frame now and then with the DVL present (twice in a nominal 300 s run)
FREEZE_AFTER_S = 0.5
#: the allocator's defaults (allocator_node.py): strategy, [X, Y, Z, N] priorities, healthy and
#: degraded; the holdable headings do not depend on the priorities (an exact allocation within
#: the limits exists or not), only on the strategy, the vehicle file and the thrust curve
FAULT_ALLOCATOR = 'bounded-lsq'
FAULT_DOF_PRIORITY = [2, 2, 1, 1]
FAULT_DEGRADED_PRIORITY = [1, 1, 1, 2]

ZERO_WRENCH = np.zeros(4)
ACHIEVED_MAX_AGE_S = 0.1  # an achieved wrench older than this is not used for anti-windup
MAX_DT = 0.5  # a gap longer than this restarts the step instead of integrating it


def _specs():
    # fmt: off
    return [
        Param('odometry_topic', c.TOPIC_ODOM_FILTERED,
              'odometry input (odometry/filtered, or ground_truth/odometry for full state '
              'feedback)', choices=(c.TOPIC_ODOM_FILTERED, c.TOPIC_GROUND_TRUTH),
              read_only=True),
        Param('controller', 'adaptive-backstepping', 'DP law', choices=law_names()),
        Param('K1', list(K1_DEFAULT), 'K1 diagonal (eq. 13); default: the field trial\'s with '
              'heave 1 (see K1_DEFAULT)', length=4, lo=0.0,
              hi=K1_MAX),
        Param('K2', list(K2_DEFAULT), 'K2 diagonal (eq. 15); default: the field trial\'s with '
              'heave 90', length=4, lo=0.0, hi=K2_MAX),
        Param('gamma', list(DEFAULT_GAMMA), 'Gamma diagonal (eq. 16); default: the field '
              'trial\'s with the g_z entry 10 (see GZ_GAMMA_DEFAULT)',
              length=c.N_PSI, lo=0.0, hi=GAMMA_MAX),
        Param('psi_hat_initial', [0.0] * c.N_PSI, 'initial Psi_hat (eq. 28 order), the prior '
              'the estimates start from on enable and on a gain change',
              length=c.N_PSI, lo=-PSI_ABS_MAX, hi=PSI_ABS_MAX),
        Param('K_I', [50.0, 50.0, 20.0, 50.0], 'integral gains (eq. 44, integral-backstepping)',
              length=4, lo=0.0, hi=K_I_MAX),
        Param('discretization', 'implicit', 'update of eq. 16 per control step: implicit '
              '(stiff loop solved over the step, new estimate applied at once) or euler',
              choices=DISCRETIZATIONS),
        Param('projection', True, 'smooth projection of Psi_hat into [psi_lo, psi_hi]'),
        Param('psi_lo', list(PSI_LO_DEFAULT), 'lower bounds of Psi_hat (eq. 28 order); a change '
              'clamps the estimates into the new box', length=c.N_PSI, lo=-PSI_ABS_MAX,
              hi=PSI_ABS_MAX),
        Param('psi_hi', list(PSI_HI_DEFAULT), 'upper bounds of Psi_hat (eq. 28 order); a change '
              'clamps the estimates into the new box', length=c.N_PSI, lo=-PSI_ABS_MAX,
              hi=PSI_ABS_MAX),
        Param('psi_eps', list(PSI_EPS_DEFAULT), 'projection boundary layer widths',
              length=c.N_PSI, lo=1e-6, hi=1.0e3),
        Param('anti_windup', True, 'no adaptation toward a wrench the allocator did not deliver '
              '(thrusters/achieved_wrench)'),
        Param('composite_gain', 0.0, 'composite adaptation: weight kappa of the prediction-'
              'error term added to eq. 16 (0 = the paper\'s gradient law; see laws/'
              'adaptive_backstepping.py)', lo=0.0, hi=1.0e3),
        Param('composite_filter_s', 0.5, 'composite adaptation: time constant of the regressor / '
              'wrench filter (s)', lo=0.0, hi=100.0),
        Param('disturbance_model', 'extended', 'adaptive laws: paper (the 15 parameters of eq. '
              '28) or extended (plus a yaw moment and a body-fixed surge / sway force, see laws/'
              'adaptive_backstepping.py)', choices=DISTURBANCE_MODELS),
        Param('gamma_ext', list(GAMMA_EXT_DEFAULT), 'extended model: adaptation gains of '
              f'{list(EXT_LABELS)}', length=3, lo=0.0, hi=1.0e4),
        Param('ext_bound', list(EXT_BOUND_DEFAULT), 'extended model: projection bound |Theta_i| '
              '(N m, N, N)', length=3, lo=1e-3, hi=1.0e4),
        Param('ext_eps', list(EXT_EPS_DEFAULT), 'extended model: projection boundary layers',
              length=3, lo=1e-6, hi=1.0e3),
        Param('gz_prior_from_vehicle', True, "initial g_z estimate (and feedforward) := the "
              "vehicle file's net buoyancy instead of psi_hat_initial's g_z entry"),
        Param('vehicle_file', '', "vehicle description for gz_prior_from_vehicle ('' = "
              'rov_msgs_py argus_mini.yaml, the nominal vehicle)', read_only=True),
        Param('engage_brake_s', 2.0, 'engage on a moving vehicle: the reference starts at the '
              'measured velocity and brakes with this time constant (s), the stop point is '
              'latched; 0 = the paper (reference at rest at the latched position)',
              lo=0.0, hi=60.0),
        Param('Kp', [30.0, 30.0, 40.0, 10.0], 'pd-bias proportional gains (eq. 45)', length=4,
              lo=0.0, hi=KP_MAX),
        Param('Kd', [0.2, 0.2, 0.1, 0.2], 'pd-bias derivative gains (eq. 45)', length=4, lo=0.0,
              hi=KD_MAX),
        Param('bias_time_constant', [100.0, 100.0, 100.0, 100.0],
              'pd-bias bias observer time constants (s)', length=4, lo=0.1,
              hi=BIAS_TIME_CONSTANT_MAX),
        Param('smc_boundary', [0.05, 0.05, 0.05, 0.05], 'sliding-mode boundary layer (m/s, rad/s)',
              length=4, lo=1e-4, hi=SMC_BOUNDARY_MAX),
        Param('smc_gain_rate', [2000.0, 2000.0, 2000.0, 200.0],
              'sliding-mode switching gain adaptation rate', length=4, lo=0.0,
              hi=SMC_GAIN_RATE_MAX),
        Param('smc_gain_max', [300.0, 300.0, 300.0, 50.0], 'sliding-mode switching gain bound',
              length=4, lo=0.0, hi=SMC_GAIN_MAX_MAX),
        Param('ref_omega', [0.2, 0.2, 0.2, 0.5], 'reference model natural frequencies (eq. 43)',
              length=4, lo=1e-3, hi=100.0),
        Param('ref_zeta', [1.0, 1.0, 1.0, 1.0], 'reference model damping ratios (eq. 43)',
              length=4, lo=1e-3, hi=100.0),
        Param('workspace_min', [-50.0, -50.0, 0.0], 'setpoint bounds min [N, E, D] (m)',
              length=3, lo=-cv.SETPOINT_POSITION_LIMIT_M, hi=cv.SETPOINT_POSITION_LIMIT_M),
        Param('workspace_max', [50.0, 50.0, 100.0], 'setpoint bounds max [N, E, D] (m)',
              length=3, lo=-cv.SETPOINT_POSITION_LIMIT_M, hi=cv.SETPOINT_POSITION_LIMIT_M),
        Param('odom_timeout_s', 0.5, 'odometry older than this (node time) -> stale',
              lo=0.01, hi=10.0),
        Param('max_wrench', [800.0, 800.0, 400.0, 200.0], 'clip of the law output [X,Y,Z,N]',
              length=4, lo=0.0, hi=MAX_WRENCH_MAX),
        Param('setpoint', [0.0, 0.0, 5.0, 0.0], 'DP target [N, E, D, yaw_deg]: inside the '
              'workspace, yaw_deg within +-360 (convert.validate_setpoint)', length=4),
        Param('auto_enable', False,
              'engage DP on the first odometry with the setpoint parameter as target'),
        Param('reset_estimates_on_enable', True, 'Psi_hat := psi_hat_initial on each enable'),
        Param('reset_estimates_on_gain_change', True, "a change of the active law's gains (K1, "
              'K2, gamma, gamma_ext, K_I, Kp, Kd, smc_*, composite_gain, ...) resets its states '
              '(Psi_hat := psi_hat_initial, Theta_hat := 0, integrators) as on an enable: '
              'estimates adapted under other gains are not recoverable under the new ones '
              '(docs/architecture.md, Safety layers)'),
        Param('fault_heading', True, 'after a thruster fault flagged on thrusters/health: if '
              'the thrusters left cannot hold the estimated environmental force at the setpoint '
              'heading, move the setpoint heading (position kept) into a sector they can hold, the '
              'first one the way the current turns the vehicle (fault_heading.fault_heading; '
              'station first, heading second), or if none holds it exactly to the heading where '
              'they come closest (allocation.least_residual_heading); operator setpoints while '
              'degraded are adjusted the same way'),
        Param('fault_heading_margin_deg', fh.MARGIN_DEG_DEFAULT, 'fault heading: how far '
              'inside a holdable sector the heading is put (deg; the sector centre if it is '
              'narrower than twice this)', lo=0.0, hi=90.0),
        Param('environment_time_constant_s', fh.ENV_TIME_CONSTANT_S_DEFAULT, 'fault heading: '
              'time constant of the environmental force estimate (low-pass of the commanded '
              'horizontal force in NED while DP holds on healthy thrusters)', lo=1.0, hi=3600.0),
        Param('freeze_adaptation_velocity_sigma', FREEZE_VELOCITY_SIGMA_DEFAULT, 'hold the '
              "adaptive law's estimates while the odometry's horizontal velocity sigma is above "
              'this for 0.5 s (m/s; the DVL lost: a velocity only the USBL corrects would wind '
              'them up); 0 = never', lo=0.0, hi=10.0),
        Param('state_rate_hz', 10.0, 'dp/state and dp/estimates rate (message time)',
              lo=0.1, hi=100.0),
    ]
    # fmt: on


def _below(lo_name: str, hi_name: str):
    """CrossCheck function: values[lo_name] < values[hi_name] elementwise."""

    def check(values):
        lo, hi = np.asarray(values[lo_name]), np.asarray(values[hi_name])
        bad = [int(i) for i in np.flatnonzero(~(lo < hi))]
        if bad:
            return (
                f'{lo_name} must be below {hi_name} elementwise; not at index '
                f'{bad}: {lo[bad].tolist()} >= {hi[bad].tolist()}'
            )
        return None

    return check


def _composite_paper_only(values):
    """CrossCheck: the composite term is defined on the paper's regressor only."""
    if values['composite_gain'] > 0.0 and values['disturbance_model'] != 'paper':
        return 'composite_gain > 0 needs disturbance_model paper'
    return None


def _configured_setpoint(values):
    """CrossCheck at start-up: the configured setpoint lies in the configured workspace (at run
    time ControllerNode._check_setpoint also knows the active, latched setpoint)."""
    try:
        cv.setpoint_from_param(values['setpoint'], values['workspace_min'], values['workspace_max'])
    except ValueError as e:
        return str(e)
    return None


CROSS_CHECKS = [
    CrossCheck(('psi_lo', 'psi_hi'), _below('psi_lo', 'psi_hi')),
    CrossCheck(('workspace_min', 'workspace_max'), _below('workspace_min', 'workspace_max')),
    CrossCheck(('composite_gain', 'disturbance_model'), _composite_paper_only),
    # at run time ControllerNode._check_setpoint checks the same with the latched setpoint
    CrossCheck(
        ('setpoint', 'workspace_min', 'workspace_max'), _configured_setpoint, at_run_time=False
    ),
]


def param_schema():
    """(specs, start-up cross checks) of the node's parameters, for the launcher's check."""
    return _specs(), CROSS_CHECKS


class ControllerNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_CONTROLLER, **kwargs)
        self._internal_set = False
        self.enabled = False
        self.mode = 'off'
        self.eta_r = None  # setpoint (rad)
        self.odom = None  # (t, eta, nu, stamp_ns)
        self.odom_rx_ns = None  # node-clock time of the last good odometry
        self.t_prev = None  # stamp time of the last law step
        self.last_state_t = None
        self.achieved_wrench = None  # (t, tau) from the allocator, for anti-windup later
        self.last_ref = None
        self.last_tau = np.zeros(4)
        self.last_cmd = None  # (t, law output) of the last step
        self._bad_odom_logged = False
        self._auto_done = False
        self.position_alarm = (False, '')  # the EKF's, from /diagnostics
        self.adaptation_held = False  # freeze_adaptation_velocity_sigma exceeded
        self._sigma_high_since = None  # odometry time the velocity sigma went above it

        self.params = ParamSet(
            self,
            _specs(),
            on_change=self._on_param,
            cross_checks=CROSS_CHECKS
            + [
                # the configured setpoint is checked below (rejected: no target until one is set)
                CrossCheck(
                    ('setpoint', 'workspace_min', 'workspace_max'),
                    self._check_setpoint,
                    at_start=False,
                ),
            ],
        )
        p = self.params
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
        # checked at start-up (_configured_setpoint): the node does not start on a bad one
        self.eta_r = self._validate_setpoint(cv.setpoint_from_param(p['setpoint']))

        self.pub_wrench = self.create_publisher(WrenchStamped, c.TOPIC_WRENCH, c.QOS_COMMAND)
        # On simulated time the lockstep ack runs through this node while DP is off as well: a
        # zero wrench per odometry, which the allocator acks with zero thrust (allocator_node),
        # so the sim waits for the EKF and this node in every frame, in one process or many
        # (the allocator's idle timer used to ack alone, and across processes under CPU load the
        # sim outran a lagging EKF). On system time (a real vehicle) nothing is published off.
        self._chain_acks = bool(self.get_parameter('use_sim_time').value)
        self.pub_enabled = self.create_publisher(Bool, c.TOPIC_DP_ENABLED, c.QOS_LATCHED)
        self.pub_state = self.create_publisher(DiagnosticStatus, c.TOPIC_DP_STATE, c.QOS_LATCHED)
        self.pub_est = self.create_publisher(Float64MultiArray, c.TOPIC_DP_ESTIMATES, c.QOS_LATCHED)
        # the per-frame streams arrive serialized (raw: rov_msgs_py.cdr; no message objects)
        self.create_subscription(Odometry, p['odometry_topic'], self._on_odom, c.QOS_ODOM, raw=True)
        # user-facing input: keep rclpy's incompatible-QoS warning (see LeanNode)
        self.create_subscription(
            PoseStamped,
            c.TOPIC_SETPOINT,
            self._on_setpoint_msg,
            c.QOS_COMMAND,
            event_callbacks=SubscriptionEventCallbacks(),
        )
        self.create_subscription(
            WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, self._on_achieved, c.QOS_COMMAND, raw=True
        )
        self.create_subscription(
            JointState, c.TOPIC_THRUSTER_HEALTH, self._on_health, c.QOS_LATCHED
        )
        self._ekf_diag_name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        self.create_subscription(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, self._on_diagnostics, c.QOS_DIAGNOSTICS
        )
        self.create_service(SetBool, c.SRV_DP_ENABLE, self._srv_enable, qos_profile=c.QOS_SERVICE)
        self.create_service(Trigger, c.SRV_DP_HOLD, self._srv_hold, qos_profile=c.QOS_SERVICE)
        self.create_timer(0.1, self._check_stale)  # odometry watchdog (10 Hz)
        HealthPublisher(self, self._node_health)  # /diagnostics, 1 Hz
        self._publish_enabled()
        self._publish_state(force=True)
        self.get_logger().info(
            f'{p["controller"]} controller ready, odometry from {p["odometry_topic"]}'
        )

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

    def _check_setpoint(self, values):
        """CrossCheck: a new setpoint must lie in the (new) workspace; a new workspace must
        contain the active setpoint."""
        if self._internal_set:
            return None  # a latched setpoint, validated when it was latched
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

    def _on_param(self, name, value):
        """Applies a value ParamSet accepted (after the whole set succeeded; every new value of
        the set is in self.params already). Nothing here may fail: the checks are in the Param
        specs and the cross checks."""
        if name == 'setpoint':
            if self._internal_set:
                return
            eta_r = self._validate_setpoint(self._param_setpoint(value))
            adj = self._fault_adjust(eta_r, 'setpoint parameter')
            self.eta_r = adj
            self.ref_model.end_braking()
            if adj is not eta_r:
                self._set_setpoint_param(adj)
            self.get_logger().info(f'new setpoint {self._fmt(eta_r)}')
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
                    self.get_logger().info(
                        f'{name} changed: {law_name} states reset to the prior '
                        '(reset_estimates_on_gain_change)'
                    )
        elif name == 'controller':
            law = make_law(value, self._gain_dict())
            self.law = law
            self.t_prev = None
            self.get_logger().info(f'controller switched to {value} (states reset)')
        elif name == 'environment_time_constant_s':
            self.env_force.time_constant_s = float(value)
        elif name in ('fault_heading', 'fault_heading_margin_deg'):
            if self.degraded is not None:
                self._apply_fault_heading(f'{name} {value}')
        elif name in ('ref_omega', 'ref_zeta'):
            self.ref_model.set_params(self.params['ref_omega'], self.params['ref_zeta'])

    @staticmethod
    def _param_setpoint(value):
        try:
            return cv.setpoint_from_param(value)
        except cv.MessageError as e:
            raise ValueError(str(e)) from None

    def _validate_setpoint(self, eta_r, ws_min=None, ws_max=None) -> np.ndarray:
        """eta_r through convert.validate_setpoint (the one setpoint check: finite, yaw and hard
        position limits) with the workspace (default: the current one); yaw wrapped. Raises
        ValueError (MessageError) with the reason."""
        return cv.validate_setpoint(
            eta_r,
            self.params['workspace_min'] if ws_min is None else ws_min,
            self.params['workspace_max'] if ws_max is None else ws_max,
        )

    def _set_setpoint_param(self, eta_r):
        """Mirror a latched setpoint into the `setpoint` parameter without re-applying it."""
        self._internal_set = True
        try:
            self.params.set_quietly('setpoint', cv.setpoint_to_param(eta_r))
        finally:
            self._internal_set = False

    @staticmethod
    def _fmt(eta):
        return f'[{eta[0]:.2f}, {eta[1]:.2f}, {eta[2]:.2f}, {math.degrees(eta[3]):.1f} deg]'

    # ------------------------------------------------------------------ inputs
    def _on_setpoint_msg(self, msg):
        try:
            eta_r = self._validate_setpoint(cv.setpoint_from_msg(msg))
        except ValueError as e:  # MessageError is a ValueError
            self.get_logger().warn(f'setpoint rejected: {e}; keeping the old one')
            return
        eta_r = self._fault_adjust(eta_r, 'setpoint')
        self.eta_r = eta_r
        self.ref_model.end_braking()
        self._set_setpoint_param(eta_r)
        self.get_logger().info(f'new setpoint {self._fmt(eta_r)}')
        self._publish_state(force=True)

    def _on_achieved(self, data):
        try:
            self.achieved_wrench = cv.wrench_from_cdr(data)[:2]
        except cv.MessageError:
            pass

    def _on_diagnostics(self, msg):
        a = cv.position_alarm_from_diagnostics(msg, self._ekf_diag_name)
        if a is None or a == self.position_alarm:
            return
        was = self.position_alarm[0]
        self.position_alarm = a
        if a[0] and not was:
            self.get_logger().warn(f'EKF position alarm: {a[1]}; DP holds on dead reckoning')
        elif was and not a[0]:
            self.get_logger().info('EKF position alarm cleared')
        if a[0] != was:
            self._publish_state(force=True)

    # ------------------------------------------------------------------ fault heading
    def _on_health(self, msg):
        """thrusters/health: follow the allocator's re-allocation; on a (changed) fault, freeze
        the environment estimate and move the heading if it cannot be held."""
        try:
            _t, effort, stuck = cv.thruster_health_from_msg(msg)
            reason = validate_health(effort, stuck, self.vehicle.B.shape[1])
            if reason is not None:
                raise ValueError(reason)
        except ValueError as e:  # MessageError is a ValueError
            self.rejected_health += 1
            self.get_logger().error(f'rejected thruster health ({e}); keeping: {self.health}')
            return
        e = np.asarray(effort, dtype=float)
        if np.all(e == 1.0) and not np.any(np.asarray(stuck) != 0.0):
            if self.degraded is not None:
                h = math.degrees(self.eta_r[3]) if self.eta_r is not None else float('nan')
                self.get_logger().info(
                    f'thruster health restored (was: {self.health}): the setpoint heading stays '
                    f'{h:.1f} deg (the operator decides); environment estimate resumes'
                )
                self.degraded = None
                self.fault_sectors = None
                self.fault_heading_deg = None
                self.health = 'healthy'
                self.env_force.thaw()
                self._publish_state(force=True)
            return
        if self._healthy_alloc is None:
            v = self.vehicle
            self._healthy_alloc = make_allocator(
                FAULT_ALLOCATOR, v.B, v.f_min, v.f_max, priority=FAULT_DOF_PRIORITY
            )
        alloc = DegradedAllocator(self._healthy_alloc, e, stuck, priority=FAULT_DEGRADED_PRIORITY)
        desc = alloc.describe()
        if self.degraded is not None and desc == self.health:
            return
        self.degraded = alloc
        self.health = desc
        self.env_force.freeze()
        F = self.env_force.force
        self.fault_sectors = None if F is None else holding_headings(alloc, F)
        self._apply_fault_heading(desc)

    def _holdable(self, heading_deg):
        return fh.fault_heading(
            self.degraded,
            self.env_force.force,
            heading_deg,
            self.params['fault_heading_margin_deg'],
            sectors=self.fault_sectors,
            best_effort=True,  # no sector: where the thrusters left come closest
        )

    @staticmethod
    def _fmt_sectors(sectors):
        return (
            ', '.join(f'{fh.wrap_deg(lo):.0f}..{fh.wrap_deg(hi):.0f}' for lo, hi in sectors)
            or 'none'
        )

    def _apply_fault_heading(self, cause: str):
        """Move the active setpoint's heading into a holdable sector (position unchanged)."""
        log = self.get_logger()
        F = self.env_force.force
        if F is None or self.fault_sectors is None:
            self.fault_heading_deg = None
            log.warn(
                f'{cause}: no estimate of the environmental force (DP has not held on healthy '
                'thrusters): heading kept'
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
                log.warn(
                    f'{cause}: the thrusters left cannot hold {force} at heading {h0:.1f} deg '
                    + (
                        f'(holdable: {self._fmt_sectors(self.fault_sectors)} deg)'
                        if exact
                        else f'(no heading holds it exactly; {closest})'
                    )
                    + '; fault_heading is off: heading kept'
                )
        elif h == h0:
            self.fault_heading_deg = h
            if exact:
                log.info(f'{cause}: heading {h0:.1f} deg holds {force} with the thrusters left')
            else:
                log.warn(f'{cause}: no heading holds {force} exactly; heading {h0:.1f} kept, '
                         f'{closest}: station may drift')  # fmt: skip
        else:
            self.fault_heading_deg = h
            eta_r = np.array(self.eta_r, dtype=float)
            eta_r[3] = math.radians(h)
            self.eta_r = eta_r
            self.ref_model.end_braking()
            self._set_setpoint_param(eta_r)
            log.warn(
                f'{cause}: heading {h0:.1f} -> {h:.1f} deg so that the thrusters left hold the '
                f'current (environmental force {force}; '
                + (
                    f'holdable headings {self._fmt_sectors(self.fault_sectors)} deg'
                    if exact
                    else f'no heading holds it exactly, {closest}: station may drift'
                )
                + '; fault_heading)'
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
        self.get_logger().warn(
            f'{source}: heading {h0:.1f} deg cannot be held with {self.health}: using {h:.1f} '
            '(fault_heading; position as given)'
        )
        return out

    def _fresh_odom(self) -> bool:
        if self.odom is None or self.odom_rx_ns is None:
            return False
        age = (self.get_clock().now().nanoseconds - self.odom_rx_ns) * 1e-9
        return age <= self.params['odom_timeout_s']

    def _on_odom(self, data):
        try:
            t, eta, nu, P8, stamp_ns = cv.odometry_from_cdr(data)
        except cv.MessageError as e:
            if not self._bad_odom_logged:
                self.get_logger().warn(f'odometry unusable, no output: {e}')
                self._bad_odom_logged = True
            return
        self._bad_odom_logged = False
        self.odom = (t, eta, nu, stamp_ns)
        self.odom_rx_ns = self.get_clock().now().nanoseconds
        if (
            self.params['auto_enable']
            and not self.enabled
            and self.mode == 'off'
            and self.eta_r is not None
            and not self._auto_done
        ):
            self._auto_done = True
            self._engage(latch=False)
        if not self.enabled:
            if self._chain_acks:  # a zero wrench: the allocator acks it (zero thrust, DP off)
                self.pub_wrench.publish(cv.wrench_to_cdr(stamp_ns, ZERO_WRENCH))
            self._publish_state(t=t)
            return
        if self.mode == 'stale':
            self.get_logger().info('odometry is back: DP resumes')
            self.ref_model.reset(self.ref_model.eta_d)  # re-latch: no jump
            self.t_prev = None
            self._set_mode('dp')
        if self.t_prev is None:
            dt = 0.0
        else:
            dt = t - self.t_prev
            if dt <= 0.0:
                return  # duplicate / out of order
            if dt > MAX_DT:
                self.get_logger().warn(f'odometry gap of {dt:.2f} s: restarting the step')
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
            self.get_logger().error('law produced a non-finite wrench: no output, law reset')
            self.law.reset()
            return
        mw = np.asarray(self.params['max_wrench'])
        self.last_cmd = (t, np.array(tau))  # before the clip: anti-windup input
        tau = np.clip(tau, -mw, mw)
        self.last_ref, self.last_tau = ref, tau
        # the odometry's exact stamp (the lockstep ack), in its wire form (rov_msgs_py.cdr)
        self.pub_wrench.publish(cv.wrench_to_cdr(stamp_ns, tau))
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
            log = self.get_logger()
            if held:
                log.warn(
                    f'velocity sigma {sig:.3f} m/s > {thr:g} for {FREEZE_AFTER_S:g} s (no DVL?): '
                    'adaptation held, DP on the estimates it has'
                )
            else:
                log.info(f'velocity sigma {sig:.3f} m/s <= {thr:g}: adaptation resumes')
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
            self._set_setpoint_param(self.eta_r)
        else:
            if latch:
                self.eta_r = self._fault_adjust(self._clamp_ws(eta), 'dp/enable')
                self._set_setpoint_param(self.eta_r)
            self.ref_model.reset(eta)
        if self.params['reset_estimates_on_enable']:
            self.law.reset()
        self.t_prev = None
        self.last_cmd = None
        self.enabled = True
        self._set_mode('dp')
        self._publish_enabled()
        self.get_logger().info(f'DP engaged, setpoint {self._fmt(self.eta_r)}')

    def _clamp_ws(self, eta):
        out = np.array(eta, dtype=float)
        out[:3] = np.clip(out[:3], self.params['workspace_min'], self.params['workspace_max'])
        out[3] = wrap_angle_array(out[3])
        return out

    def _disengage(self):
        self.enabled = False
        self.t_prev = None
        self._set_mode('off')
        self._publish_enabled()
        self.get_logger().info('DP disabled')

    def _set_mode(self, mode, reason=''):
        if mode != self.mode:
            self.mode = mode
            self._publish_state(force=True, reason=reason)

    def _srv_enable(self, req, res):
        if req.data:
            if self.enabled:
                res.success, res.message = True, 'DP already enabled'
                return res
            if not self._fresh_odom():
                res.success = False
                res.message = 'no fresh odometry: cannot latch the current position'
                self.get_logger().warn(f'dp/enable refused: {res.message}')
                return res
            self._engage(latch=True)
            res.success, res.message = True, f'DP enabled, holding {self._fmt(self.eta_r)}'
        else:
            if self.enabled:
                self._disengage()
            res.success, res.message = True, 'DP disabled'
        return res

    def _srv_hold(self, req, res):
        if not self._fresh_odom():
            res.success = False
            res.message = 'no fresh odometry: cannot hold the current position'
            self.get_logger().warn(f'dp/hold refused: {res.message}')
            return res
        if not self.enabled:
            self._engage(latch=True)
        else:
            self.eta_r = self._fault_adjust(self._clamp_ws(self.odom[1]), 'dp/hold')
            self._set_setpoint_param(self.eta_r)
            self._publish_state(force=True)
        res.success, res.message = True, f'holding {self._fmt(self.eta_r)}'
        return res

    def _check_stale(self):
        if not self.enabled or self.mode != 'dp':
            return
        if not self._fresh_odom():
            self.get_logger().warn(
                f'odometry older than {self.params["odom_timeout_s"]} s: '
                'stale, wrench output stopped'
            )
            self._set_mode('stale', reason='odometry stale')

    # ------------------------------------------------------------------ outputs
    def _publish_enabled(self):
        self.pub_enabled.publish(Bool(data=self.enabled))

    def _publish_state(self, t=None, force=False, reason=''):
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
        level = {
            'off': DiagnosticStatus.OK,
            'dp': DiagnosticStatus.OK,
            'stale': DiagnosticStatus.ERROR,
        }[self.mode]
        level = level if isinstance(level, int) else level[0]
        if alarm and self.mode != 'stale':
            w = DiagnosticStatus.WARN
            level = w if isinstance(w, int) else w[0]
        self.pub_state.publish(cv.dp_state_to_msg(level, self.mode, v))
        self.pub_est.publish(cv.estimates_to_msg(self.law.estimates))

    def _node_health(self):
        now = self.get_clock().now().nanoseconds
        age = None if self.odom_rx_ns is None else (now - self.odom_rx_ns) * 1e-9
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


def main(args=None):
    spin_node(ControllerNode, args=args)


if __name__ == '__main__':
    main()
