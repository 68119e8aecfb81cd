"""The DP controller's parameters: the Param list, its bounds and the cross checks (declared by
controller_node's ParamSet, checked by the launcher before a run: rov_bringup.config_check).
Pure."""

import math

import numpy as np

from rov_dp_controller import fault_heading as fh
from rov_dp_controller.laws import law_names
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
from rov_msgs_py import contract as c
from rov_msgs_py import setpoint as sp
from rov_msgs_py.joy import load_joy_mapping
from rov_msgs_py.params import CrossCheck, Param
from rov_msgs_py.site import load_site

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
#: absurd (1e6 or 1e12 leave the vehicle 3.9 m and 146 deg off a minute after the gain is set
#: back, measured).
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


def _site_file_reason(path):
    try:
        load_site(path)
    except (OSError, ValueError) as e:
        return f'site_file: {e}'
    return None


def _joy_file_reason(path):
    try:
        load_joy_mapping(path)
    except ValueError as e:
        return f'joy_file: {e}'
    return None


def controller_specs():
    """The Param list, in declaration order."""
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
              length=3, lo=-sp.SETPOINT_POSITION_LIMIT_M, hi=sp.SETPOINT_POSITION_LIMIT_M),
        Param('workspace_max', [50.0, 50.0, 100.0], 'setpoint bounds max [N, E, D] (m)',
              length=3, lo=-sp.SETPOINT_POSITION_LIMIT_M, hi=sp.SETPOINT_POSITION_LIMIT_M),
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
        # flying: the modes of supervisor.py (docs/architecture.md, Modes)
        Param('mode', 'off', 'the mode: off, manual (stick to wrench), assisted (stick to '
              'body velocity, released axes held), dp / station (hold the braking stop '
              'point), survey (start the survey_* pattern), net_follow (hold net_distance_m to '
              'the net facing it, along it at net_speed), net_survey (the net_sector_* rows); '
              'goto and path show while a dp/goto pose or a dp/path runs; refused with the '
              'reason (no fresh odometry, out of the cage, no net lock); mirrors the mode the '
              'controller is in', choices=c.DP_MODES),
        Param('depth_hold', False, 'manual and assisted: the law holds the depth (heave stick '
              'ignored)'),
        Param('heading_hold', False, 'manual and assisted: the law holds the heading (yaw '
              'stick ignored)'),
        Param('goto_speed', 0.3, 'dp/goto: speed along the straight line (m/s; acceleration '
              'and yaw limits guidance.Limits)', lo=0.01, hi=2.0),
        Param('path_speed', 0.25, 'dp/path: speed along each leg (m/s)', lo=0.01, hi=2.0),
        Param('path_heading', 'path', 'dp/path heading: path (along each leg, turned at the '
              'waypoints), fixed (path_heading_deg) or point (facing path_face_point)',
              choices=('path', 'fixed', 'point')),
        Param('path_heading_deg', 0.0, 'dp/path with path_heading fixed: the heading (deg)',
              lo=-360.0, hi=360.0),
        Param('path_face_point', [0.0, 0.0], 'dp/path with path_heading point: [N, E] (m) '
              'the vehicle faces', length=2, lo=-sp.SETPOINT_POSITION_LIMIT_M,
              hi=sp.SETPOINT_POSITION_LIMIT_M),
        Param('survey_pattern', 'lawnmower', 'mode survey: lawnmower (survey_origin, '
              'survey_length_m, survey_width_m, survey_line_heading_deg, survey_spacing_m) or '
              'transects (survey_lines)', choices=('lawnmower', 'transects')),
        Param('survey_origin', [0.0, 0.0], 'lawnmower: [N, E] (m) where the first line starts',
              length=2, lo=-sp.SETPOINT_POSITION_LIMIT_M, hi=sp.SETPOINT_POSITION_LIMIT_M),
        Param('survey_length_m', 10.0, 'lawnmower: length of each line (m)', lo=0.1, hi=1000.0),
        Param('survey_width_m', 3.0, 'lawnmower: width covered to starboard of the first line '
              '(m; floor(width / spacing) + 1 lines)', lo=0.0, hi=1000.0),
        Param('survey_line_heading_deg', 0.0, 'lawnmower: direction of the first line (deg '
              'from North)', lo=-360.0, hi=360.0),
        Param('survey_spacing_m', 1.0, 'lawnmower: line spacing (m)', lo=0.05, hi=100.0),
        Param('survey_lines', [0.0, 0.0, 10.0, 0.0], 'transects: N1, E1, N2, E2 (m) per line, '
              'flown in order from the first end'),
        Param('survey_depth_m', 5.0, 'survey depth (m)', lo=0.0, hi=sp.SETPOINT_POSITION_LIMIT_M),
        Param('survey_speed', 0.25, 'survey speed along the lines (m/s)', lo=0.01, hi=2.0),
        Param('survey_heading', 'fixed', 'survey heading: fixed (the line direction on every '
              'line, crabbing back) or path (along each line)', choices=('fixed', 'path')),
        # net following: the net_follow and net_survey modes (guidance/net_follow.py)
        Param('net_distance_m', 1.5, 'net_follow / net_survey: the distance held to the net '
              '(m, from the net-relative estimate of the forward DVL); at least net_keep_out_m '
              '+ 0.2', lo=0.5, hi=10.0),
        Param('net_speed', 0.2, 'net_follow / net_survey: the speed along the net (m/s; 0 = '
              'hold the distance and face the net)', lo=0.0, hi=1.0),
        Param('net_direction', 'right', 'net_follow: along the net to starboard (right: '
              'increasing azimuth from the cage centre) or port (left) of the vehicle facing it',
              choices=('right', 'left')),
        Param('net_keep_out_m', 1.0, 'the keep-out: no reference, setpoint, waypoint or stick '
              'toward the net closer than this to the last net plane seen (m); the distance '
              'reference is limited to it + 0.2', lo=0.3, hi=5.0),
        Param('net_backoff_m', 1.0, 'net lock lost: stop the traverse and back off this much '
              'from the last net plane (m), hold, resume when the lock returns', lo=0.0,
              hi=5.0),
        Param('net_sector_azimuth_deg', [0.0, 90.0], 'net_survey: [from, to] azimuth (deg, '
              'from the cage centre, from North, clockwise; span below 180) of the sector, the '
              'first row runs that way', length=2, lo=-360.0, hi=360.0),
        Param('net_sector_depth_m', [3.0, 8.0], 'net_survey: [top, bottom] depth of the sector '
              '(m)', length=2, lo=0.0, hi=sp.SETPOINT_POSITION_LIMIT_M),
        Param('net_row_spacing_m', 1.0, 'net_survey: the largest spacing of the rows (m; '
              'ceil(height / spacing) rows at the centres of equal depth bands)', lo=0.1,
              hi=20.0),
        Param('site_file', '', "the site's cage (rov_msgs_py/site.py; '' = rov_msgs_py "
              'config/site.yaml): setpoints, goals, paths and surveys outside it are refused, '
              'sticks toward the net fade', read_only=True, validator=_site_file_reason),
        Param('joy_file', '', "gamepad mapping of the joy input (rov_msgs_py/joy.py; '' = "
              'rov_msgs_py config/joy.yaml): axes, deadman, mode buttons', read_only=True,
              validator=_joy_file_reason),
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
    time DpSupervisor.check_setpoint also knows the active, latched setpoint)."""
    try:
        sp.setpoint_from_param(values['setpoint'], values['workspace_min'], values['workspace_max'])
    except ValueError as e:
        return str(e)
    return None


def _mode_off_at_start(values):
    """CrossCheck at start-up: DP starts off (auto_enable engages it on the first odometry);
    a mode needs the vehicle's state, which a starting node does not have."""
    if values['mode'] != 'off':
        return 'mode must be off at start (auto_enable engages DP on the first odometry)'
    return None


def _net_distance_outside_keep_out(values):
    """CrossCheck: the net distance lies beyond the keep-out (and its buffer)."""
    from rov_dp_controller.guidance.net_follow import KEEP_OUT_BUFFER_M

    lo = values['net_keep_out_m'] + KEEP_OUT_BUFFER_M
    if values['net_distance_m'] < lo:
        return (
            f'net_distance_m {values["net_distance_m"]:g} is inside the keep-out: at least '
            f'net_keep_out_m {values["net_keep_out_m"]:g} + {KEEP_OUT_BUFFER_M:g}'
        )
    return None


def path_heading_args(values):
    """(heading, heading_value) of supervisor.follow_path from the path_heading parameters."""
    h = values['path_heading']
    if h == 'fixed':
        return h, math.radians(values['path_heading_deg'])
    if h == 'point':
        return h, list(values['path_face_point'])
    return h, None


CROSS_CHECKS = [
    CrossCheck(('mode',), _mode_off_at_start, at_run_time=False),
    CrossCheck(('psi_lo', 'psi_hi'), _below('psi_lo', 'psi_hi')),
    CrossCheck(('workspace_min', 'workspace_max'), _below('workspace_min', 'workspace_max')),
    CrossCheck(('composite_gain', 'disturbance_model'), _composite_paper_only),
    CrossCheck(('net_distance_m', 'net_keep_out_m'), _net_distance_outside_keep_out),
    # at run time DpSupervisor.check_setpoint checks the same with the latched setpoint
    CrossCheck(
        ('setpoint', 'workspace_min', 'workspace_max'), _configured_setpoint, at_run_time=False
    ),
]
