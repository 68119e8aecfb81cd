"""The EKF node's parameters (declared by ekf_node's ParamSet, checked by the launcher before a
run: rov_bringup.config_check; read by rov_ekf.core.EkfCore). Pure.

Per sensor (``usbl.*``, ``dvl.*``, ``depth.*``, ``compass.*``; the sensor names of
rov_ekf.layout, also the prefixes of the diagnostics keys): ``enabled``, ``fuse`` (which
components; at least one), ``sigma`` (noise override per component: all > 0, or all zeros = use
the message covariance) and ``gate`` (chi-square NIS threshold). ``usbl.delay_compensation:
false`` applies a late USBL fix at its arrival time instead of re-filtering from its stamp.
"""

from rov_ekf.checks import default_gate
from rov_ekf.layout import COMPASS, DEPTH, DVL, EXTRA_DVL_BIAS, EXTRA_STATES, SENSORS, USBL
from rov_ekf.lockout import DEFAULT_USBL_RECOVERY
from rov_ekf.process import (
    DEFAULT_ACCEL_SIGMA,
    DEFAULT_ACCEL_SIGMA_AIDED,
    DEFAULT_AIDED_RAMP_S,
    DEFAULT_YAW_ACCEL_SIGMA,
    KINEMATIC,
    PROCESS_MODELS,
    extra_states_reason,
)
from rov_msgs_py import contract as c
from rov_msgs_py.params import CrossCheck, Param

_FIELDS = {USBL: 'N E D', DVL: 'u v w', DEPTH: 'D', COMPASS: 'psi'}
_DIMS = {USBL: 3, DVL: 3, DEPTH: 1, COMPASS: 1}
_GATE_TEXT = {
    USBL: 'the USBL NIS (3 dof; 99.9 %)',
    DVL: 'the DVL NIS (3 dof; 99.9 %)',
    DEPTH: 'the depth NIS (1 dof; 99.9 %)',
    COMPASS: 'the compass (heading) NIS (1 dof; 99.9 %)',
}


def _fuse_check(name):
    def check(v):
        if not any(bool(x) for x in v):
            return f'{name}: at least one component must be fused'
        return None

    return check


def _sigma_check(name):
    def check(v):
        sig = [float(x) for x in v]
        if any(x > 0.0 for x in sig) and not all(x > 0.0 for x in sig):
            return f'{name}: all components > 0 (override) or all 0 (message covariance)'
        return None

    return check


def _sensor_specs():
    out = []
    # fmt: off
    for s in SENSORS:
        m = _DIMS[s]
        out += [Param(f'{s}.enabled', True, f'fuse {s} at all'),
                Param(f'{s}.fuse', [True] * m, f'which {s} components to fuse ({_FIELDS[s]})',
                      length=m, validator=_fuse_check(f'{s}.fuse')),
                Param(f'{s}.sigma', [0.0] * m, f'{s} noise sigma override per component '
                      f'({_FIELDS[s]}); all 0 = use the message covariance', length=m,
                      lo=0.0, hi=1.0e3, validator=_sigma_check(f'{s}.sigma')),
                Param(f'{s}.gate', default_gate(m), f'chi-square gate on {_GATE_TEXT[s]}; '
                      '0 disables', lo=0.0, hi=1.0e6)]
    out.append(Param('dvl.pair_recovery', True, 'a gated DVL sample that agrees with the gated '
                     'one before it is fused at once by the lock-out recovery (the filter, not '
                     'the DVL, is wrong: DP off, a current step); false: only after 10 gated '
                     'in a row (rov_ekf/ekf.py DVL_PAIR_ACCEL_MPS2)'))
    out.append(Param('usbl.delay_compensation', True, 'true: a late USBL fix is fused at its '
                     'stamp (re-filtering the buffer); false: at its arrival time'))
    r = DEFAULT_USBL_RECOVERY
    out += [
        Param('usbl.recovery_window_s', r['window_s'], 'USBL lock-out: gated fixes are fused by '
              'the recovery only after the lock-out lasted this long with consistent fixes '
              'throughout (longer than a multipath burst; docs/architecture.md)',
              lo=0.0, hi=3600.0),
        Param('usbl.recovery_min_fixes', r['min_fixes'], 'USBL lock-out: at least this many '
              'gated fixes in the recovery window', lo=2, hi=100000),
        Param('usbl.recovery_gate', r['gate'], 'USBL lock-out: pairwise consistency threshold '
              'on d2 of (fix-to-fix displacement - dead-reckoned displacement), chi-square '
              '99.9 % of 3 dof', lo=0.1, hi=1.0e6),
        Param('usbl.alarm_count', r['alarm_count'], 'position alarm (diagnostics WARN, dp/state '
              'position_alarm) at this many consecutive gated USBL fixes', lo=1, hi=100000),
        Param('usbl.alarm_hold_s', r['alarm_hold_s'], 'the alarm is held this long after the '
              'last of them (s)', lo=0.0, hi=3600.0),
    ]
    # fmt: on
    return out


# fmt: off
SPECS = [
    Param('publish_rate_hz', 100.0, 'rate of odometry/filtered (timer on the node clock; period '
          'exactly 1/rate so that it fires on every /clock tick: 1 / the sim frame_period_s)',
          lo=1.0, hi=1000.0),
    Param('accel_noise_sigma', list(DEFAULT_ACCEL_SIGMA), 'process noise: white body '
          'acceleration density per axis x y z (m/s^2/sqrt(Hz); tuned in docs/results/ekf.md)',
          length=3, lo=0.0, hi=100.0),
    Param('accel_noise_sigma_aided', list(DEFAULT_ACCEL_SIGMA_AIDED), 'process noise right after '
          'a fused DVL sample (x y z, m/s^2/sqrt(Hz)), ramping to accel_noise_sigma over '
          'aided_ramp_s; capped at accel_noise_sigma (>= it: off)', length=3, lo=0.0, hi=100.0),
    Param('aided_ramp_s', DEFAULT_AIDED_RAMP_S, 'time after the last fused DVL sample over which '
          'the process noise ramps from accel_noise_sigma_aided to accel_noise_sigma (s)',
          lo=0.0, hi=600.0),
    Param('yaw_accel_noise_sigma', DEFAULT_YAW_ACCEL_SIGMA, 'process noise: white yaw '
          'acceleration density (rad/s^2/sqrt(Hz); tuned in docs/results/ekf.md)',
          lo=0.0, hi=100.0),
    Param('process_model', KINEMATIC, 'kinematic (constant velocity, white acceleration) or '
          'model-aided (vehicle model driven by thrusters/achieved_wrench); read at start-up',
          choices=PROCESS_MODELS, read_only=True),
    Param('extra_states', EXTRA_DVL_BIAS, 'dvl_bias (2 states: the DVL\'s body-frame bias b_u '
          'b_v), none, ned_velocity_bias (kinematic: 2 NED velocity-bias states) or current_force '
          '(model-aided: 2 NED current-force states); read at start-up', choices=EXTRA_STATES,
          read_only=True),
    Param('extra_states_sigma', 0.0, 'random-walk density of the extra states (m/s/sqrt(s) or '
          'N/sqrt(s)); 0 = the filter default', lo=0.0, hi=1.0e3, read_only=True),
    Param('extra_states_init_sigma', 0.0, 'initial standard deviation of the extra states (m/s '
          'or N); 0 = the filter default', lo=0.0, hi=1.0e4, read_only=True),
    Param('vehicle_file', '', 'vehicle description for model-aided ("" = the rov_msgs_py '
          'default argus_mini.yaml)', read_only=True),
    Param('input_timeout_s', 1.0, 'model-aided: no achieved wrench for this long -> '
          'diagnostics WARN', lo=0.01, hi=3600.0),
    Param('max_sigma_h_m', 5.0, 'horizontal position sigma above this -> diagnostics WARN',
          lo=0.01, hi=1.0e4),
    Param('buffer_s', 3.0, 'measurement / snapshot buffer for late (out-of-order) data (s)',
          lo=0.1, hi=60.0),
    Param('init_velocity_sigma', 0.5, 'initial velocity standard deviation (m/s)',
          lo=1e-3, hi=10.0),
    Param('water_density', c.SEAWATER_DENSITY, 'water density for pressure -> depth (kg/m^3)',
          lo=900.0, hi=1100.0),
    Param('atmospheric_pressure_pa', c.ATMOSPHERIC_PRESSURE_PA, 'surface pressure for '
          'pressure -> depth (Pa)', lo=5.0e4, hi=2.0e5),
    Param('stale_timeout_s', 5.0, 'no USBL fix for this long: diagnostics WARN (the estimate '
          'keeps being published with growing covariance)', lo=0.1, hi=3600.0),
    Param('max_future_s', 0.5, 'sensor stamps further than this ahead of the node clock are '
          'dropped (0 disables the check)', lo=0.0, hi=3600.0),
    # the net-relative estimator (issue 28, rov_ekf/net_relative.py; the forward DVL's geometry
    # from vehicle_file): runs on the sensors/dvl_forward beams when they come
    Param('net_relative', True, 'fit the net plane to the forward DVL beams and publish '
          'net/relative and net/locked (nothing runs while no beam arrives)', read_only=True),
    Param('net.range_sigma_m', 0.01, 'forward DVL range noise sigma0 (m): sigma = hypot(sigma0, '
          'frac * range)', lo=1e-6, hi=1.0, read_only=True),
    Param('net.range_sigma_frac', 0.005, 'forward DVL range noise, fraction of the range',
          lo=0.0, hi=0.2, read_only=True),
    Param('net.lock_samples', 3, 'good samples in a row that lock', lo=1, hi=100, read_only=True),
    Param('net.loss_timeout_s', 1.0, 'locked: no good sample for this long loses the lock (s)',
          lo=0.0, hi=60.0, read_only=True),
    Param('net.max_distance_m', 20.0, 'a fitted plane further than this is not a lock (m)',
          lo=0.1, hi=100.0, read_only=True),
    Param('net.max_residual_m', 0.15, '4-beam fit: RMS residual gate (m)', lo=0.0, hi=10.0,
          read_only=True),
] + _sensor_specs()

CROSS_CHECKS = [
    CrossCheck(
        ('extra_states', 'process_model'),
        lambda v: extra_states_reason(v['extra_states'], v['process_model']),
    )
]


# fmt: on
