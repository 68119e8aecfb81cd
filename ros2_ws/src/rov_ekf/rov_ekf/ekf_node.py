"""ROS 2 I/O around rov_ekf.ekf.DpEkf (no equations here).

Subscribes the four sensor topics, converts them with rov_msgs_py.convert (bad messages are
dropped with a throttled log line and counted), feeds the filter, and publishes
``odometry/filtered`` from a timer at ``publish_rate_hz`` on the node clock (sim time under
lockstep: /clock ticks once per sim frame, ``frame_period_s`` 0.02 s = 50 Hz, and with
``publish_rate_hz`` 50 (config/ekf.yaml) the timer fires on every clock tick and the message is
stamped ``now()`` = the last /clock). Nothing is published before the filter is initialized
(first USBL fix and first compass heading). Diagnostics at 1 Hz on /diagnostics (per-sensor
rate, age, rejections, covariance health: keys ``<sensor>_...``); ``ekf/reset`` service.
The USBL lock-out's position alarm (rov_ekf.ekf.DpEkf.position_alarm: fixes the dead-reckoned
motion contradicts are rejected, the estimate dead-reckons) is diagnostics WARN with the keys
``position_alarm`` / ``position_alarm_reason`` / ``usbl_lockout_*``, published at once when it
is raised or cleared; the controller forwards it into dp/state. Parameters ``usbl.recovery_*``
and ``usbl.alarm_*``.

``process_model: model-aided`` also uses ``thrusters/achieved_wrench`` (the filter input) and the
vehicle file (M, D_l, D_n, g). Per sensor (``usbl.*``, ``dvl.*``, ``depth.*``, ``compass.*``;
the sensor names of rov_ekf.ekf, also the prefixes of the diagnostics keys): ``enabled``,
``fuse`` (which components; at least one), ``sigma`` (noise override per component: all > 0, or
all zeros = use the message covariance) and ``gate`` (chi-square NIS threshold).
``usbl.delay_compensation: false`` applies a late USBL fix at its arrival time instead of
re-filtering from its stamp.
"""

import math
import re

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy._rclpy_pybind11 import RCLError
from sensor_msgs.msg import FluidPressure, Imu
from std_srvs.srv import Trigger

from rov_ekf.ekf import (
    COMPASS,
    DEFAULT_ACCEL_SIGMA,
    DEFAULT_ACCEL_SIGMA_AIDED,
    DEFAULT_AIDED_RAMP_S,
    DEFAULT_USBL_RECOVERY,
    DEFAULT_YAW_ACCEL_SIGMA,
    DEPTH,
    DVL,
    EXTRA_DVL_BIAS,
    EXTRA_STATES,
    KINEMATIC,
    MODEL_AIDED,
    PROCESS_MODELS,
    SENSORS,
    USBL,
    DpEkf,
    default_gate,
    extra_states_reason,
)
from rov_ekf.ekf import warm_up as warm_up_kernels
from rov_ekf.rejections import WARN, RejectionMonitor
from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.node_utils import CrossCheck, LeanNode, Param, ParamSet, Throttle, spin_node

#: std_srvs/Trigger: reset the filter (re-initializes on the next USBL + compass).

#: sensor id (= parameter prefix) -> (topic, message type)
_TOPICS = {
    DVL: (c.TOPIC_DVL, TwistWithCovarianceStamped),
    USBL: (c.TOPIC_USBL, PoseWithCovarianceStamped),
    DEPTH: (c.TOPIC_PRESSURE, FluidPressure),
    COMPASS: (c.TOPIC_COMPASS, Imu),
}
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
] + _sensor_specs()

CROSS_CHECKS = [
    CrossCheck(
        ('extra_states', 'process_model'),
        lambda v: extra_states_reason(v['extra_states'], v['process_model']),
    )
]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, CROSS_CHECKS
# fmt: on


#: wall seconds between two warnings of the same (sensor, reason): USBL lines cannot hide DVL ones
WARN_THROTTLE_S = 2.0
_NUMBER = re.compile(r'[-+]?\d+(\.\d*)?([eE][-+]?\d+)?')


def _reason_kind(reason: str) -> str:
    """The reason's wording without its numbers (a gate rejection's d2 changes every message)."""
    return _NUMBER.sub('#', reason)[:60]


def timer_period_s(rate_hz: float) -> float:
    """A period in float seconds whose int(period * 1e9) is exactly round(1e9 / rate)."""
    ns = int(round(1e9 / rate_hz))
    p = ns / 1e9
    while int(p * 1e9) < ns:
        p = math.nextafter(p, math.inf)
    return p


class EkfNode(LeanNode):
    def __init__(self, **kwargs):
        super().__init__(c.NODE_EKF, **kwargs)
        self.params = ParamSet(self, SPECS, on_change=self._on_param, cross_checks=CROSS_CHECKS)
        p = self.params
        vehicle = None
        extra = p['extra_states']
        if p['process_model'] == MODEL_AIDED:
            from rov_msgs_py.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

            vehicle = load_vehicle(p['vehicle_file'] or DEFAULT_VEHICLE_FILE)
        base = dict(
            accel_sigma=p['accel_noise_sigma'],
            yaw_accel_sigma=p['yaw_accel_noise_sigma'],
            accel_sigma_aided=p['accel_noise_sigma_aided'],
            aided_ramp_s=p['aided_ramp_s'],
            gates={s: p[f'{s}.gate'] for s in SENSORS},
            buffer_s=p['buffer_s'],
            init_vel_sigma=p['init_velocity_sigma'],
            process_model=p['process_model'],
            vehicle=vehicle,
        )
        kw = {}
        if p['extra_states_sigma'] > 0.0:
            kw['extra_sigma'] = p['extra_states_sigma']
        if p['extra_states_init_sigma'] > 0.0:
            kw['init_extra_sigma'] = p['extra_states_init_sigma']
        self.ekf = DpEkf(**base, extra_states=extra, **kw)
        for s in SENSORS:
            self._configure_sensor(s)
        self._configure_recovery()
        self.ekf.dvl_pair_recovery = p['dvl.pair_recovery']
        warm_up_kernels()  # the JIT now, not at the first prediction on the running graph
        self.alarm_published = False  # the position alarm of the last /diagnostics message
        self.msg_errors = {s: 0 for s in SENSORS}  # conversion failures (MessageError)
        self.rx_count = {s: 0 for s in SENSORS}
        self._rate_mark = (None, {s: 0 for s in SENSORS})
        self.rate_hz = {s: 0.0 for s in SENSORS}
        self.n_inputs = 0
        self.input_errors = 0
        self.last_input_rx = None
        self.future_drops = {s: 0 for s in SENSORS}
        self.last_rx = {s: None for s in SENSORS}  # node time (s) of the last message
        self.n_published = 0
        self._last_now_ns = None
        self._throttle = Throttle(WARN_THROTTLE_S)
        self.rejections = RejectionMonitor()

        self.pub_odom = self.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
        self.pub_diag = self.create_publisher(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, c.QOS_DIAGNOSTICS
        )
        self.subs = [
            self.create_subscription(
                _TOPICS[s][1], _TOPICS[s][0], lambda m, s=s: self._on_sensor(s, m), c.QOS_SENSOR
            )
            for s in SENSORS
        ]
        # the achieved wrench is an input of the model-aided process model only (a subscription
        # costs every frame a message take, so the kinematic filter does without)
        self.sub_wrench = (
            self.create_subscription(
                WrenchStamped, c.TOPIC_ACHIEVED_WRENCH, self._on_wrench, c.QOS_COMMAND, raw=True
            )
            if p['process_model'] == 'model-aided'
            else None
        )
        self.srv_reset = self.create_service(
            Trigger, c.SRV_EKF_RESET, self._on_reset, qos_profile=c.QOS_SERVICE
        )
        self.timer = self.create_timer(timer_period_s(p['publish_rate_hz']), self._on_timer)
        self.diag_timer = self.create_timer(1.0, self._on_diagnostics)
        self.get_logger().info(
            f'ekf up: {p["process_model"]} ({self.ekf.n} states), {p["publish_rate_hz"]:.0f} Hz '
            f'output, buffer {p["buffer_s"]:.1f} s, waiting for USBL + compass to initialize'
        )

    # ------------------------------------------------------------------------------------
    def _configure_sensor(self, s):
        """Apply the <sensor>.enabled / fuse / sigma / gate parameters (validated by their
        Param checks)."""
        p = self.params
        sig = [float(v) for v in p[f'{s}.sigma']]
        override = all(v > 0.0 for v in sig)
        self.ekf.configure_sensor(
            s,
            enabled=p[f'{s}.enabled'],
            fuse=[bool(v) for v in p[f'{s}.fuse']],
            sigma=sig if override else None,
            use_message_covariance=not override,
            gate=p[f'{s}.gate'],
        )

    def _configure_recovery(self):
        p = self.params
        self.ekf.set_usbl_recovery(
            window_s=p['usbl.recovery_window_s'],
            min_fixes=p['usbl.recovery_min_fixes'],
            gate=p['usbl.recovery_gate'],
            alarm_count=p['usbl.alarm_count'],
            alarm_hold_s=p['usbl.alarm_hold_s'],
        )

    def _on_param(self, name, value):
        """Applies a value ParamSet accepted (after the whole set succeeded)."""
        pre, _, key = name.partition('.')
        if pre == USBL and (key.startswith('recovery_') or key.startswith('alarm_')):
            self._configure_recovery()
        elif name == 'dvl.pair_recovery':
            self.ekf.dvl_pair_recovery = bool(value)
        elif pre in SENSORS and key == 'gate':
            self.ekf.set_gate(pre, value)
        elif pre in SENSORS and key in ('enabled', 'fuse', 'sigma'):
            self._configure_sensor(pre)
        elif name in (
            'accel_noise_sigma',
            'yaw_accel_noise_sigma',
            'accel_noise_sigma_aided',
            'aided_ramp_s',
        ):
            p = self.params
            self.ekf.set_process_noise(
                p['accel_noise_sigma'],
                p['yaw_accel_noise_sigma'],
                p['accel_noise_sigma_aided'],
                p['aided_ramp_s'],
            )
        elif name == 'buffer_s':
            self.ekf.buffer_s = float(value)
        elif name == 'init_velocity_sigma':
            self.ekf.init_vel_sigma = float(value)
        elif name == 'publish_rate_hz':
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(timer_period_s(value), self._on_timer)

    def _warn(self, key, text: str):
        """A warning throttled per key (sensor, reason): one line per WARN_THROTTLE_S each."""
        if self._throttle.ok(key):
            self.get_logger().warn(text + self._throttle.note(key))

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_sensor(self, sensor: str, msg):
        self.last_rx[sensor] = self._now_s()
        try:
            if sensor == DVL:
                t, z, R = convert.dvl_from_msg(msg)
            elif sensor == USBL:
                t, z, R = convert.usbl_from_msg(msg)
            elif sensor == DEPTH:
                t, z, R = convert.pressure_from_msg(
                    msg,
                    rho=self.params['water_density'],
                    p_atm=self.params['atmospheric_pressure_pa'],
                )
            else:
                t, z, R = convert.compass_from_msg(msg)
        except convert.MessageError as e:
            self.msg_errors[sensor] += 1
            self._warn((sensor, 'malformed'), f'dropped {sensor} message: {e}')
            return
        now = self._now_s()
        self.rx_count[sensor] += 1
        if sensor == USBL and not self.params['usbl.delay_compensation'] and now > 0.0:
            t = max(t, now)  # applied at arrival: ignore the stamp
        lim = self.params['max_future_s']
        if lim > 0.0 and now > 0.0 and t > now + lim:
            self.future_drops[sensor] += 1
            self._warn(
                (sensor, 'future'),
                f'dropped {sensor} message stamped {t:.3f} s, {t - now:.3f} s ahead of the clock',
            )
            return
        was_init = self.ekf.initialized
        fn = {
            DVL: self.ekf.update_dvl,
            USBL: self.ekf.update_usbl,
            DEPTH: self.ekf.update_depth,
            COMPASS: self.ekf.update_heading,
        }[sensor]
        res = fn(t, z, R)
        if not was_init and self.ekf.initialized:
            x = self.ekf.x
            self.get_logger().info(
                f'initialized at t={self.ekf.t:.3f}: N {x[0]:.2f} E {x[1]:.2f} D {x[2]:.2f} '
                f'psi {math.degrees(x[3]):.1f} deg'
            )
        elif 'duplicate' not in res.reason and 'not initialized' not in res.reason:
            # a single rejection is normal operation (INFO, counted); a lasting one is a WARN
            line = self.rejections.on_sample(sensor, t, res.ok, res.reason)
            if line is not None and line[0] == WARN:
                self.get_logger().warn(line[1])
                self._on_diagnostics(rate=False)
            elif line is not None:
                key = (sensor, 'rejected', _reason_kind(res.reason))
                if self._throttle.ok(key):
                    self.get_logger().info(line[1] + self._throttle.note(key))
        if sensor == USBL and self.ekf.initialized:
            alarm = self.ekf.position_alarm()
            if alarm['active'] != self.alarm_published:  # raise / clear it at once
                if alarm['active']:
                    self.get_logger().warn(
                        f'position alarm: {alarm["reason"]}: holding on dead reckoning'
                    )
                else:
                    self.get_logger().info('position alarm cleared: USBL fixes fused again')
                self._on_diagnostics(rate=False)

    def _on_wrench(self, data):
        self.last_input_rx = self._now_s()
        try:
            t, tau, _ = convert.wrench_from_cdr(data)  # raw subscription: rov_msgs_py.cdr
        except convert.MessageError as e:
            self.input_errors += 1
            self._warn(('wrench', 'malformed'), f'dropped achieved wrench: {e}')
            return
        r = self.ekf.add_input(t, tau)
        if r.ok:
            self.n_inputs += 1
        else:
            self.input_errors += 1
            self._warn(
                ('wrench', 'rejected', _reason_kind(r.reason)),
                f'achieved wrench rejected: {r.reason}',
            )

    def _on_timer(self):
        now = self.get_clock().now()
        ns = now.nanoseconds
        if self._last_now_ns is not None and ns < self._last_now_ns - 1_000_000_000:
            self.get_logger().warn(
                f'clock jumped back by more than 1 s '
                f'({self._last_now_ns * 1e-9:.3f} -> {ns * 1e-9:.3f} s): '
                'resetting the filter'
            )
            self.ekf.reset()
            self.rejections.reset()
        self._last_now_ns = ns
        if not self.ekf.initialized:
            return
        x, P = self.ekf.predict_to(ns * 1e-9)
        # published in its wire form (rov_msgs_py.cdr: no message objects per frame)
        msg = convert.odometry_to_cdr(ns, x[:4], x[4:], P)
        if self._publish(self.pub_odom, msg):
            self.n_published += 1

    def _on_reset(self, request, response):
        self.ekf.reset()
        self.rejections.reset()
        self.get_logger().info('filter reset on request; waiting for USBL + compass')
        response.success = True
        response.message = 'ekf reset; re-initializes on the next USBL fix and compass heading'
        return response

    # ------------------------------------------------------------------------------------
    def diagnostic_status(self, rate: bool = True) -> DiagnosticStatus:
        """The EKF's status; rate False: an extra message (alarm edge) that leaves the per-sensor
        rate window alone."""
        now = self._now_s()
        st = DiagnosticStatus()
        st.name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        st.hardware_id = 'rov'
        level, msg = DiagnosticStatus.OK, 'ok'
        kv = [
            KeyValue(key='initialized', value=str(self.ekf.initialized)),
            KeyValue(
                key='filter_time', value=f'{self.ekf.t if self.ekf.t is not None else -1.0:.3f}'
            ),
            KeyValue(key='published', value=str(self.n_published)),
            KeyValue(key='replays', value=str(self.ekf.n_replays)),
        ]
        t_mark, n_mark = self._rate_mark
        if rate and t_mark is not None and now > t_mark:
            self.rate_hz = {s: (self.rx_count[s] - n_mark[s]) / (now - t_mark) for s in SENSORS}
        if rate:
            self._rate_mark = (now, dict(self.rx_count))
        kv += [
            KeyValue(key='process_model', value=self.ekf.process_model),
            KeyValue(key='states', value=' '.join(self.ekf.labels)),
        ]
        for s in SENSORS:
            stt = self.ekf.stats[s]
            rx = self.last_rx[s]
            age = now - rx if rx is not None else float('inf')
            kv += [
                KeyValue(key=f'{s}_rate_hz', value=f'{self.rate_hz[s]:.2f}'),
                KeyValue(key=f'{s}_invalid', value=str(stt.invalid)),
                KeyValue(key=f'{s}_accepted', value=str(stt.accepted)),
                KeyValue(
                    key=f'{s}_rejected',
                    value=str(stt.rejected + self.msg_errors[s] + self.future_drops[s]),
                ),
                KeyValue(key=f'{s}_gated', value=str(stt.gated)),
                KeyValue(key=f'{s}_bad_messages', value=str(self.msg_errors[s])),
                KeyValue(key=f'{s}_age_s', value=f'{age:.3f}'),
                KeyValue(key=f'{s}_last_reason', value=stt.last_reason),
                KeyValue(key=f'{s}_rejected_in_a_row', value=str(self.rejections.run_length(s))),
                KeyValue(key=f'{s}_rejected_longest', value=str(self.rejections.longest(s)[0])),
                KeyValue(
                    key=f'{s}_rejected_longest_s', value=f'{self.rejections.longest(s)[1]:.3f}'
                ),
            ]
        alarm = self.ekf.position_alarm()
        kv += [
            KeyValue(key='position_alarm', value=str(alarm['active'])),
            KeyValue(key='position_alarm_reason', value=alarm['reason']),
            KeyValue(key='usbl_lockout_fixes', value=str(alarm['fixes'])),
            KeyValue(key='usbl_lockout_s', value=f'{alarm["duration_s"]:.1f}'),
            KeyValue(key='usbl_offset_m', value=f'{alarm["offset_m"]:.2f}'),
            KeyValue(key='usbl_lockout_verdict', value=alarm['verdict']),
            KeyValue(key='usbl_recoveries', value=str(self.ekf.stats[USBL].lockout_recoveries)),
            KeyValue(key='usbl_conflicting', value=str(self.ekf.stats[USBL].conflicting)),
            KeyValue(key='dvl_pair_recoveries', value=str(self.ekf.stats[DVL].pair_recoveries)),
            KeyValue(key='stuck_sensors', value=' '.join(self.ekf.stuck())),
        ]
        health = self.ekf.covariance_health() if self.ekf.initialized else None
        if health is not None:
            kv += [
                KeyValue(key='cov_trace', value=f'{health["trace"]:.6g}'),
                KeyValue(key='cov_min_eig', value=f'{health["min_eig"]:.3g}'),
                KeyValue(key='cov_positive_definite', value=str(health['ok'])),
                KeyValue(key='sigma_h_m', value=f'{health["sigma_h_m"]:.4f}'),
                KeyValue(key='sigma_d_m', value=f'{health["sigma_d_m"]:.4f}'),
                KeyValue(key='sigma_psi_deg', value=f'{health["sigma_psi_deg"]:.3f}'),
                KeyValue(key='sigma_vel_mps', value=f'{health["sigma_vel_mps"]:.4f}'),
            ]
        if self.ekf.model is not None:
            iage = now - self.last_input_rx if self.last_input_rx is not None else float('inf')
            kv += [
                KeyValue(key='inputs', value=str(self.n_inputs)),
                KeyValue(key='input_errors', value=str(self.input_errors)),
                KeyValue(key='input_age_s', value=f'{iage:.3f}'),
            ]
        if not self.ekf.initialized:
            level, msg = DiagnosticStatus.WARN, 'not initialized: waiting for USBL and compass'
        elif not health['ok']:
            level, msg = (
                DiagnosticStatus.ERROR,
                (
                    'covariance unhealthy (not finite / symmetric '
                    '/ positive definite): call ekf/reset'
                ),
            )
        elif alarm['active']:
            level = DiagnosticStatus.WARN
            msg = f'position alarm: {alarm["reason"]}: dead reckoning on DVL + compass'
        elif self.ekf.stuck():
            level = DiagnosticStatus.WARN
            msg = f'stuck sensor rejected: {" ".join(self.ekf.stuck())} (identical readings)'
        elif self.rejections.persistent():
            level = DiagnosticStatus.WARN
            msg = f'rejected persistently: {" ".join(self.rejections.persistent())}'
        else:
            usbl_age = self.ekf.t - (self.ekf.stats[USBL].last_t or self.ekf.t)
            rx = self.last_rx[USBL]
            if rx is not None:
                usbl_age = max(usbl_age, now - rx)
            if usbl_age > self.params['stale_timeout_s']:
                level = DiagnosticStatus.WARN
                msg = f'no USBL fix for {usbl_age:.1f} s: dead reckoning'
            elif health['sigma_h_m'] > self.params['max_sigma_h_m']:
                level = DiagnosticStatus.WARN
                msg = f'horizontal sigma {health["sigma_h_m"]:.2f} m is large'
            elif self.ekf.model is not None and (
                self.last_input_rx is None
                or now - self.last_input_rx > self.params['input_timeout_s']
            ):
                level = DiagnosticStatus.WARN
                msg = 'model-aided without an achieved wrench: the model sees zero thrust'
        st.level = level  # DiagnosticStatus constants are 1-byte bytes
        st.message = msg
        st.values = kv
        return st

    def _on_diagnostics(self, rate: bool = True):
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        st = self.diagnostic_status(rate=rate)
        arr.status = [st]
        if self._publish(self.pub_diag, arr):
            self.alarm_published = any(
                kv.key == 'position_alarm' and kv.value == 'True' for kv in st.values
            )

    def _publish(self, pub, msg) -> bool:
        """Publish unless the context is shutting down (SIGTERM races a timer callback)."""
        if not self.context.ok():
            return False
        try:
            pub.publish(msg)
        except RCLError:
            if self.context.ok():
                raise
            return False
        return True


def main(args=None):
    spin_node(EkfNode, args=args)


if __name__ == '__main__':
    main()
