"""The bridge node: a physical Argus-style ROV in place of the sim node (ROS I/O only).

Publishes exactly the sensor topics of the sim (contract topic names, types, QoS, frames and
covariances) from the real devices, and writes ``thrusters/command`` (JointState, effort u in
[-1, 1]) to the thrusters as IMC SetThrusterActuation frames or PWM microseconds:

==========================  ===============================================  ==============
topic                       from                                             frame
==========================  ===============================================  ==============
sensors/dvl                 Water Linked DVL A50 (JSON over TCP, or wrz)     base_link_frd
sensors/usbl                Kongsberg ``$PSIMSSB`` (UDP or serial)           map_ned
sensors/compass             ``$--HDT`` / ``$--HDG`` (+ declination)          base_link_frd
sensors/pressure            ``$--DPT`` / ``$--XDR`` / ``$PBAR30`` (Bar30)    base_link_frd
thrusters/command (in)      -> IMC 301 frames or ``$PROVPWM`` on the link
thrusters/enabled (in)      the allocator's latched gate: arming
/diagnostics                per-input age, staleness, counts, link state; thruster state
==========================  ===============================================  ==============

What the bridge decides about data (routing, decoding, stamps, statistics, the thruster
output and its rate limits, the diagnostics' content) is the pure ``rov_bridge.core.BridgeCore``
over the pure protocol modules (nmea, waterlinked, bar30, imc, pwm, frames, inputs, output,
safety, transport, logfile); its parameters are ``rov_bridge.bridge_params``. The node always
runs on system time (a bridge has no /clock): ``use_sim_time`` is forced to false, messages are
stamped with the arrival time on the node clock minus the configured latency (or with the
device's own time, ``<input>.stamp_source``), and the watchdog runs on the steady clock.
Thrusters are armed only through the explicit enable (``thrusters/enable`` service of the
allocator -> latched ``thrusters/enabled``), see safety.py; only ``command_source``'s commands
(the allocator's) reach the thrusters, any other publisher's are ignored, counted and logged
(rov_msgs_py.command_source.CommandSource); zero is written when commands stop for
``watchdog_timeout_s``, first thing after a link comes back, when the gate closes and on
shutdown. docs/bridge.md describes the configuration.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from rov_bridge.bridge_params import CROSS_CHECKS, param_schema, param_specs  # noqa: F401
from rov_bridge.core import THROTTLE_S, BridgeCore
from rov_bridge.forward_dvl_io import ForwardDvlPublishers
from rov_bridge.logfile import LogWriter
from rov_bridge.safety import Backoff
from rov_bridge.transport import Link
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.command_source import CommandSource
from rov_msgs_py.lean_node import LeanNode, create_sensor_publishers
from rov_msgs_py.lifecycle import spin_node
from rov_msgs_py.param_node import ParamSet

NODE_BRIDGE = 'bridge'
#: core.OK, WARN, ERROR -> the message's levels
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


class BridgeNode(LeanNode):
    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', c.DEFAULT_NAMESPACE)
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        overrides.append(Parameter('use_sim_time', value=False))  # hardware: system time
        super().__init__(NODE_BRIDGE, parameter_overrides=overrides, **kwargs)
        self.params = p = ParamSet(self, param_specs(), cross_checks=CROSS_CHECKS)
        self._t0 = time.monotonic()
        self.core = core = BridgeCore(p, self._t0)
        self.stats, self.guard, self.decoders = core.stats, core.guard, core.decoders
        self._closed = False
        self._log(core.startup_logs)

        # -------------------------------------------------------------- links
        self.links = {}  # transport string -> Link
        for tr, s in core.link_specs.items():
            self.links[tr] = Link(
                s.name,
                tr,
                s.baud,
                lines=s.lines,
                idle_timeout_s=s.idle_timeout_s,
                backoff=Backoff(initial=s.backoff[0], maximum=s.backoff[1]),
            )
        self.link_inputs = core.link_inputs
        tr = core.thruster_transport
        self.thruster_link = self.links.get(tr) if tr else None
        if self.thruster_link is not None:
            self.thruster_link.greeting = lambda: core.zero_frame(time.time())
        self.recorder = None
        self._record_fh = None
        if p['record_file']:
            try:
                self._record_fh = open(p['record_file'], 'a', buffering=1 << 16)
                self.recorder = LogWriter(self._record_fh, self._t0)
            except OSError as e:
                self.get_logger().error(f'record_file: {e}; not recording')

        # -------------------------------------------------------------- ROS I/O
        self.pub_dvl, self.pub_usbl, self.pub_pressure, self.pub_compass = create_sensor_publishers(
            self
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, c.TOPIC_DIAGNOSTICS, c.QOS_DIAGNOSTICS
        )
        # a forward-mounted A50 (issue 28): its beams and twist, as the sim publishes them
        self.pub_net = ForwardDvlPublishers(self, p) if 'dvl_forward' in core.decoders else None
        self.cmd_source = CommandSource(self, c.TOPIC_THRUSTER_CMD, p['command_source'])
        self.create_subscription(JointState, c.TOPIC_THRUSTER_CMD, self._on_cmd, c.QOS_COMMAND)
        self.create_subscription(Bool, c.TOPIC_THRUSTERS_ENABLED, self._on_gate, c.QOS_LATCHED)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._steady = steady
        self.create_timer(1.0 / p['poll_rate_hz'], self._on_poll, clock=steady)
        self.create_timer(1.0 / p['diagnostics_rate_hz'], self._on_diagnostics, clock=steady)
        for link in self.links.values():
            link.start()
        self.get_logger().info(
            'bridge: '
            + ', '.join(f'{name} <- {p[name + ".transport"]}' for name in self.decoders)
            + (f'; thrusters -> {tr} ({p["thrusters.protocol"]})' if tr else '; no thruster output')
            + f'; watchdog {p["watchdog_timeout_s"]} s; commands from '
            f'{self.cmd_source.expected or "any publisher"}; thrusters DISARMED until '
            'thrusters/enable'
        )

    def _log(self, logs):
        """The core's log lines; each throttled kind from its own call site (rclpy throttles
        per call site and refuses another severity at one)."""
        lg = self.get_logger()
        for e in logs:
            k = e.throttle
            if k == 'malformed':
                lg.warning(e.text, throttle_duration_sec=THROTTLE_S[k])
            elif k == 'rejected':
                lg.info(e.text, throttle_duration_sec=THROTTLE_S[k])
            elif k == 'unexpected':
                lg.error(e.text, throttle_duration_sec=THROTTLE_S[k])
            elif k == 'link_down':
                lg.warning(e.text, throttle_duration_sec=THROTTLE_S[k])
            elif e.level == 'info':
                lg.info(e.text)
            elif e.level == 'warning':
                lg.warning(e.text)
            else:
                lg.error(e.text)

    # ------------------------------------------------------------------ inputs
    def _on_poll(self):
        now_m = time.monotonic()
        now_ns = self.get_clock().now().nanoseconds
        for tr, link in self.links.items():
            for kind, payload, t in link.poll():
                if kind == 'line':
                    self._on_line(tr, payload, t, now_m, now_ns)
                elif kind in ('up', 'down'):
                    self._log(self.core.on_link_event(tr, kind, payload, time.monotonic()))
        self._drive_thrusters(now_m)

    def _on_line(self, tr, line, t, now_m, now_ns):
        names = self.link_inputs.get(tr)
        if not names:
            return
        if self.recorder is not None:
            try:
                self.recorder.write(t, names[0], line)
            except (OSError, ValueError):
                pass
        self._log(self.core.on_line(tr, line, t, now_m, now_ns, self._publish))

    def _publish(self, s):
        if s.name == 'dvl_forward':
            self.pub_net.publish(s)
            return
        if s.name == 'dvl':
            msg, pub = cv.dvl_to_msg(0.0, s.value, 0.0, cov3=s.cov), self.pub_dvl
        elif s.name == 'usbl':
            msg, pub = cv.usbl_to_msg(0.0, s.value, s.sigma[0], s.sigma[1]), self.pub_usbl
        elif s.name == 'compass':
            msg, pub = cv.compass_to_msg(0.0, s.value, s.sigma), self.pub_compass
        else:
            msg, pub = cv.fluid_pressure_to_msg(0.0, s.value, s.sigma), self.pub_pressure
        msg.header.stamp = cv.ns_to_stamp(s.stamp_ns)
        pub.publish(msg)

    # ------------------------------------------------------------------ thrusters
    def _on_gate(self, msg):
        self._log(self.core.on_gate(bool(msg.data), time.monotonic()))
        self._drive_thrusters(time.monotonic())

    def _on_cmd(self, msg):
        if not self.cmd_source.accept(msg.header.frame_id):
            return  # a foreign publisher: never reaches the thrusters (logged, counted)
        try:
            t, u = cv.thruster_command_from_msg(msg)
        except cv.MessageError as e:
            self.get_logger().warning(f'rejected thruster command ({e})', throttle_duration_sec=1.0)
            return
        self.core.on_command(u, time.monotonic(), cv.stamp_to_time(msg.header.stamp))
        self._drive_thrusters(time.monotonic())

    def _drive_thrusters(self, now_m):
        link = self.thruster_link
        logs, w = self.core.drive(now_m, link is not None and link.up, time.time())
        self._log(logs)
        if w is None:
            return
        if link.write(w.frame):
            # second line of the watchdog, independent of this executor: the link's own
            # thread writes zeros when the command written now gets too old
            link.set_deadline(self.core.wrote(w, now_m))
        else:
            self.core.write_failed()

    # ------------------------------------------------------------------ diagnostics
    def diagnostic_statuses(self):
        out = []
        for st in self.core.diagnostics(time.monotonic(), self.links, self.cmd_source):
            s = DiagnosticStatus()
            s.name, s.hardware_id = st.name, st.hardware_id
            s.level, s.message = LEVELS[st.level], st.message
            s.values = [KeyValue(key=k, value=v) for k, v in st.values.items()]
            out.append(s)
        return out

    def _on_diagnostics(self):
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = self.diagnostic_statuses()
        if self.context.ok():
            self.pub_diag.publish(arr)
        if self._record_fh is not None:
            try:
                self._record_fh.flush()
            except OSError:
                pass

    # ------------------------------------------------------------------ shutdown
    def on_shutdown(self):
        """Zero to every thruster, synchronously, then close the links."""
        if self._closed:
            return
        self._closed = True
        link = self.thruster_link
        ok = False
        if link is not None and link.up:
            frame = self.core.zero_frame(time.time())
            ok = link.write(frame)
            ok = link.write(frame) and ok
            self.core.shutdown_written(ok)
        for lk in self.links.values():
            lk.close()
        if self._record_fh is not None:
            try:
                self._record_fh.close()
            except OSError:
                pass
        self.get_logger().info(
            'bridge shutdown: '
            + (
                'zero thrust written to every thruster'
                if ok
                else 'thruster link not up: no zero could be written'
            )
        )

    def destroy_node(self):
        if not self._closed:
            try:
                self.on_shutdown()  # zero thrust even without the shutdown hook
            except Exception:  # noqa: BLE001 - the context may already be gone
                for lk in self.links.values():
                    lk.close()
        return super().destroy_node()


def main(args=None):
    spin_node(BridgeNode, args=args)


if __name__ == '__main__':
    main()
