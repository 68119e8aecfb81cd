"""ROS 2 I/O around rov_ekf.ekf.DpEkf (no equations here).

Subscribes the four sensor topics, converts them with rov_msgs_py.convert (bad messages are
dropped with a throttled log line and counted), feeds the filter, and publishes
``odometry/filtered`` from a timer at ``publish_rate_hz`` on the node clock (sim time under
lockstep: with /clock at 100 Hz the timer fires on every clock tick and the message is stamped
``now()`` = the last /clock). Nothing is published before the filter is initialized (first USBL
fix and first compass heading). Diagnostics at 1 Hz on /diagnostics; ``ekf/reset`` service.
"""
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy._rclpy_pybind11 import RCLError
from sensor_msgs.msg import FluidPressure, Imu
from std_srvs.srv import Trigger

from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.node_utils import LeanNode, Param, ParamSet, spin_node

from rov_ekf.ekf import DEPTH, DVL, HEADING, SENSORS, USBL, DpEkf, default_gate

#: std_srvs/Trigger: reset the filter (re-initializes on the next USBL + compass).

#: sensor id -> (topic, message type, parameter suffix)
_TOPICS = {
    DVL: (c.TOPIC_DVL, TwistWithCovarianceStamped),
    USBL: (c.TOPIC_USBL, PoseWithCovarianceStamped),
    DEPTH: (c.TOPIC_PRESSURE, FluidPressure),
    HEADING: (c.TOPIC_COMPASS, Imu),
}
_GATE_PARAM = {USBL: 'gate_usbl', DVL: 'gate_dvl', DEPTH: 'gate_depth', HEADING: 'gate_compass'}

SPECS = [
    Param('publish_rate_hz', 100.0, 'rate of odometry/filtered (timer on the node clock; period '
          'exactly 1/rate so that it fires on every /clock tick: 1 / the sim frame_period_s)', lo=1.0, hi=1000.0),
    Param('accel_noise_sigma', [0.05, 0.05, 0.05], 'process noise: white body acceleration '
          'density per axis x y z (m/s^2/sqrt(Hz))', length=3, lo=0.0, hi=100.0),
    Param('yaw_accel_noise_sigma', 0.02, 'process noise: white yaw acceleration density '
          '(rad/s^2/sqrt(Hz))', lo=0.0, hi=100.0),
    Param('gate_usbl', default_gate(3), 'chi-square gate on the USBL NIS (3 dof; 99.9 %); '
          '0 disables', lo=0.0, hi=1.0e6),
    Param('gate_dvl', default_gate(3), 'chi-square gate on the DVL NIS (3 dof; 99.9 %); '
          '0 disables', lo=0.0, hi=1.0e6),
    Param('gate_depth', default_gate(1), 'chi-square gate on the depth NIS (1 dof; 99.9 %); '
          '0 disables', lo=0.0, hi=1.0e6),
    Param('gate_compass', default_gate(1), 'chi-square gate on the heading NIS (1 dof; 99.9 %); '
          '0 disables', lo=0.0, hi=1.0e6),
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
]


def _period_s(rate_hz: float) -> float:
    """A period in float seconds whose int(period * 1e9) is exactly round(1e9 / rate)."""
    ns = int(round(1e9 / rate_hz))
    p = ns / 1e9
    while int(p * 1e9) < ns:
        p = math.nextafter(p, math.inf)
    return p


class EkfNode(LeanNode):

    def __init__(self, **kwargs):
        super().__init__(c.NODE_EKF, **kwargs)
        self.params = ParamSet(self, SPECS, on_change=self._on_param)
        p = self.params
        self.ekf = DpEkf(accel_sigma=p['accel_noise_sigma'],
                         yaw_accel_sigma=p['yaw_accel_noise_sigma'],
                         gates={s: p[_GATE_PARAM[s]] for s in SENSORS},
                         buffer_s=p['buffer_s'], init_vel_sigma=p['init_velocity_sigma'])
        self.msg_errors = {s: 0 for s in SENSORS}        # conversion failures (MessageError)
        self.future_drops = {s: 0 for s in SENSORS}
        self.last_rx = {s: None for s in SENSORS}        # node time (s) of the last message
        self.n_published = 0
        self._last_now_ns = None

        self.pub_odom = self.create_publisher(Odometry, c.TOPIC_ODOM_FILTERED, c.QOS_ODOM)
        self.pub_diag = self.create_publisher(DiagnosticArray, c.TOPIC_DIAGNOSTICS,
                                               c.QOS_DIAGNOSTICS)
        self.subs = [
            self.create_subscription(_TOPICS[s][1], _TOPICS[s][0],
                                     lambda m, s=s: self._on_sensor(s, m), c.QOS_SENSOR)
            for s in SENSORS]
        self.srv_reset = self.create_service(Trigger, c.SRV_EKF_RESET, self._on_reset)
        self.timer = self.create_timer(_period_s(p['publish_rate_hz']), self._on_timer)
        self.diag_timer = self.create_timer(1.0, self._on_diagnostics)
        self.get_logger().info(
            f'ekf up: {p["publish_rate_hz"]:.0f} Hz output, buffer {p["buffer_s"]:.1f} s, '
            f'waiting for USBL + compass to initialize')

    # ------------------------------------------------------------------------------------
    def _on_param(self, name, value):
        if name in ('accel_noise_sigma', 'yaw_accel_noise_sigma'):
            acc = value if name == 'accel_noise_sigma' else self.params['accel_noise_sigma']
            yaw = value if name == 'yaw_accel_noise_sigma' else \
                self.params['yaw_accel_noise_sigma']
            self.ekf.set_process_noise(acc, yaw)
        elif name in _GATE_PARAM.values():
            sensor = next(s for s, n in _GATE_PARAM.items() if n == name)
            self.ekf.set_gate(sensor, value)
        elif name == 'buffer_s':
            self.ekf.buffer_s = float(value)
        elif name == 'init_velocity_sigma':
            self.ekf.init_vel_sigma = float(value)
        elif name == 'publish_rate_hz':
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(_period_s(value), self._on_timer)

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
                t, z, R = convert.pressure_from_msg(msg, rho=self.params['water_density'],
                                                    p_atm=self.params['atmospheric_pressure_pa'])
            else:
                t, z, R = convert.compass_from_msg(msg)
        except convert.MessageError as e:
            self.msg_errors[sensor] += 1
            self.get_logger().warn(f'dropped {sensor} message: {e}', throttle_duration_sec=2.0)
            return
        now = self._now_s()
        lim = self.params['max_future_s']
        if lim > 0.0 and now > 0.0 and t > now + lim:
            self.future_drops[sensor] += 1
            self.get_logger().warn(f'dropped {sensor} message stamped {t:.3f} s, '
                                   f'{t - now:.3f} s ahead of the clock',
                                   throttle_duration_sec=2.0)
            return
        was_init = self.ekf.initialized
        fn = {DVL: self.ekf.update_dvl, USBL: self.ekf.update_usbl,
              DEPTH: self.ekf.update_depth, HEADING: self.ekf.update_heading}[sensor]
        res = fn(t, z, R)
        if not was_init and self.ekf.initialized:
            x = self.ekf.x
            self.get_logger().info(
                f'initialized at t={self.ekf.t:.3f}: N {x[0]:.2f} E {x[1]:.2f} D {x[2]:.2f} '
                f'psi {math.degrees(x[3]):.1f} deg')
        elif not res.ok and 'duplicate' not in res.reason and 'not initialized' not in res.reason:
            self.get_logger().warn(f'{sensor} at {t:.3f} rejected: {res.reason}',
                                   throttle_duration_sec=2.0)

    def _on_timer(self):
        now = self.get_clock().now()
        ns = now.nanoseconds
        if self._last_now_ns is not None and ns < self._last_now_ns - 1_000_000_000:
            self.get_logger().warn('clock jumped back by more than 1 s: resetting the filter')
            self.ekf.reset()
        self._last_now_ns = ns
        if not self.ekf.initialized:
            return
        x, P = self.ekf.predict_to(ns * 1e-9)
        msg = convert.odometry_to_msg(ns * 1e-9, x[:4], x[4:], P)
        msg.header.stamp = now.to_msg()
        if self._publish(self.pub_odom, msg):
            self.n_published += 1

    def _on_reset(self, request, response):
        self.ekf.reset()
        self.get_logger().info('filter reset on request; waiting for USBL + compass')
        response.success = True
        response.message = 'ekf reset; re-initializes on the next USBL fix and compass heading'
        return response

    # ------------------------------------------------------------------------------------
    def diagnostic_status(self) -> DiagnosticStatus:
        now = self._now_s()
        st = DiagnosticStatus()
        st.name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        st.hardware_id = 'rov'
        level, msg = DiagnosticStatus.OK, 'ok'
        kv = [KeyValue(key='initialized', value=str(self.ekf.initialized)),
              KeyValue(key='filter_time',
                       value=f'{self.ekf.t if self.ekf.t is not None else -1.0:.3f}'),
              KeyValue(key='published', value=str(self.n_published)),
              KeyValue(key='replays', value=str(self.ekf.n_replays))]
        for s in SENSORS:
            stt = self.ekf.stats[s]
            rx = self.last_rx[s]
            age = now - rx if rx is not None else float('inf')
            kv += [KeyValue(key=f'{s}_accepted', value=str(stt.accepted)),
                   KeyValue(key=f'{s}_rejected', value=str(stt.rejected + self.msg_errors[s]
                                                           + self.future_drops[s])),
                   KeyValue(key=f'{s}_gated', value=str(stt.gated)),
                   KeyValue(key=f'{s}_bad_messages', value=str(self.msg_errors[s])),
                   KeyValue(key=f'{s}_age_s', value=f'{age:.3f}'),
                   KeyValue(key=f'{s}_last_reason', value=stt.last_reason)]
        if not self.ekf.initialized:
            level, msg = DiagnosticStatus.WARN, 'not initialized: waiting for USBL and compass'
        else:
            usbl_age = self.ekf.t - (self.ekf.stats[USBL].last_t or self.ekf.t)
            rx = self.last_rx[USBL]
            if rx is not None:
                usbl_age = max(usbl_age, now - rx)
            if usbl_age > self.params['stale_timeout_s']:
                level = DiagnosticStatus.WARN
                msg = f'no USBL fix for {usbl_age:.1f} s: dead reckoning'
        st.level = level                 # DiagnosticStatus constants are 1-byte bytes
        st.message = msg
        st.values = kv
        return st

    def _on_diagnostics(self):
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self.diagnostic_status()]
        self._publish(self.pub_diag, arr)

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
