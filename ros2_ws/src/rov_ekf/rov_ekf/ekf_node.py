"""ROS 2 I/O around rov_ekf.core.EkfCore (no decisions about data here).

Subscribes the four sensor topics, converts them with rov_msgs_py.convert (bad messages are
dropped with a throttled log line and counted), hands them to the core, and publishes
``odometry/filtered`` from a timer at ``publish_rate_hz`` on the node clock (sim time under
lockstep: /clock ticks once per sim frame, ``frame_period_s`` 0.02 s = 50 Hz, and with
``publish_rate_hz`` 50 (config/ekf.yaml) the timer fires on every clock tick and the message is
stamped ``now()`` = the last /clock). Nothing is published before the filter is initialized
(first USBL fix and first compass heading). Diagnostics at 1 Hz on /diagnostics (per-sensor
rate, age, rejections, covariance health: keys ``<sensor>_...``); ``ekf/reset`` service.
The USBL lock-out's position alarm (rov_ekf.lockout: fixes the dead-reckoned motion contradicts
are rejected, the estimate dead-reckons) is diagnostics WARN with the keys ``position_alarm`` /
``position_alarm_reason`` / ``usbl_lockout_*``, published at once when it is raised or cleared;
the controller forwards it into dp/state. Parameters: rov_ekf.ekf_params.

``process_model: model-aided`` also uses ``thrusters/achieved_wrench`` (the filter input) and the
vehicle file (M, D_l, D_n, g).
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy._rclpy_pybind11 import RCLError
from sensor_msgs.msg import FluidPressure, Imu
from std_srvs.srv import Trigger

from rov_ekf.core import DIAGNOSTICS, LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, EkfCore
from rov_ekf.ekf import warm_up as warm_up_kernels
from rov_ekf.ekf_params import CROSS_CHECKS, SPECS
from rov_ekf.layout import COMPASS, DEPTH, DVL, SENSORS, USBL
from rov_ekf.net_io import NetRelativeIO
from rov_ekf.process import MODEL_AIDED
from rov_ekf.rejections import WARN
from rov_msgs_py import contract as c
from rov_msgs_py import convert
from rov_msgs_py.node_utils import LeanNode, ParamSet, Throttle, spin_node

#: sensor id (= parameter prefix) -> (topic, message type)
_TOPICS = {
    DVL: (c.TOPIC_DVL, TwistWithCovarianceStamped),
    USBL: (c.TOPIC_USBL, PoseWithCovarianceStamped),
    DEPTH: (c.TOPIC_PRESSURE, FluidPressure),
    COMPASS: (c.TOPIC_COMPASS, Imu),
}
_LEVELS = {
    LEVEL_OK: DiagnosticStatus.OK,
    LEVEL_WARN: DiagnosticStatus.WARN,
    LEVEL_ERROR: DiagnosticStatus.ERROR,
}
#: wall seconds between two warnings of the same (sensor, reason): USBL lines cannot hide DVL ones
WARN_THROTTLE_S = 2.0


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return SPECS, CROSS_CHECKS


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
        self.core = EkfCore(p)
        warm_up_kernels()  # the JIT now, not at the first prediction on the running graph
        self._throttle = Throttle(WARN_THROTTLE_S)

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
            if p['process_model'] == MODEL_AIDED
            else None
        )
        # the forward DVL's beams -> net/relative, net/locked (issue 28)
        self.net = NetRelativeIO(self, p, self._publish) if p['net_relative'] else None
        self.srv_reset = self.create_service(
            Trigger, c.SRV_EKF_RESET, self._on_reset, qos_profile=c.QOS_SERVICE
        )
        self.timer = self.create_timer(timer_period_s(p['publish_rate_hz']), self._on_timer)
        self.diag_timer = self.create_timer(1.0, self._on_diagnostics)
        self._emit([self.core.startup_event()])

    @property
    def ekf(self):
        """The filter (rov_ekf.ekf.DpEkf)."""
        return self.core.ekf

    @property
    def msg_errors(self):
        """Conversion failures per sensor."""
        return self.core.msg_errors

    def _on_param(self, name, value):
        """Applies a value ParamSet accepted (after the whole set succeeded)."""
        if name == 'publish_rate_hz':
            self.destroy_timer(self.timer)
            self.timer = self.create_timer(timer_period_s(value), self._on_timer)
        else:
            self.core.on_param(name, value)

    def _emit(self, events):
        """Log the core's lines (a keyed one throttled per key) and publish its statuses."""
        log = self.get_logger()
        for ev in events:
            if ev.kind == DIAGNOSTICS:
                self._publish_status(ev.status)
            elif ev.key is None or self._throttle.ok(ev.key):
                text = ev.text if ev.key is None else ev.text + self._throttle.note(ev.key)
                if ev.kind == WARN:  # rclpy: one severity per call site
                    log.warn(text)
                else:
                    log.info(text)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_sensor(self, sensor: str, msg):
        now = self._now_s()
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
            self._emit(self.core.on_bad_message(sensor, now, e))
            return
        self._emit(self.core.on_sensor(sensor, now, t, z, R))

    def _on_wrench(self, data):
        now = self._now_s()
        try:
            t, tau, _ = convert.wrench_from_cdr(data)  # raw subscription: rov_msgs_py.cdr
        except convert.MessageError as e:
            self._emit(self.core.on_bad_wrench(now, e))
            return
        self._emit(self.core.on_wrench(now, t, tau))

    def _on_timer(self):
        ns = self.get_clock().now().nanoseconds
        events, out = self.core.on_timer(ns)
        self._emit(events)
        if out is None:
            return
        x, P = out
        # published in its wire form (rov_msgs_py.cdr: no message objects per frame)
        if self._publish(self.pub_odom, convert.odometry_to_cdr(ns, x[:4], x[4:], P)):
            self.core.published()

    def _on_reset(self, request, response):
        self._emit(self.core.reset())
        response.success = True
        response.message = 'ekf reset; re-initializes on the next USBL fix and compass heading'
        return response

    # ------------------------------------------------------------------------------------
    def diagnostic_status(self, rate: bool = True) -> DiagnosticStatus:
        """The EKF's status (rov_ekf.core.EkfCore.diagnostics) as a message."""
        return self._status_msg(self.core.diagnostics(self._now_s(), rate=rate))

    def _status_msg(self, status) -> DiagnosticStatus:
        st = DiagnosticStatus()
        st.name = f'{self.get_namespace().rstrip("/")}/{c.NODE_EKF}'
        st.hardware_id = 'rov'
        st.level = _LEVELS[status.level]  # DiagnosticStatus constants are 1-byte bytes
        st.message = status.message
        st.values = [KeyValue(key=k, value=v) for k, v in status.values]
        return st

    def _on_diagnostics(self):
        self._publish_status(self.core.diagnostics(self._now_s()))

    def _publish_status(self, status):
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self._status_msg(status)]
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
