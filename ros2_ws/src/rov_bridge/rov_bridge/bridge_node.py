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

The protocol parsing, the mounting transforms, the arming / watchdog state machine and the
transports live in pure modules (nmea, waterlinked, bar30, imc, pwm, frames, inputs, output,
safety, transport, logfile). The node always runs on system time (a bridge has no /clock):
``use_sim_time`` is forced to false, messages are stamped with the arrival time on the node
clock minus the configured latency (or with the device's own time, ``<input>.stamp_source``),
and the watchdog runs on the steady clock. Thrusters are armed only through the explicit enable
(``thrusters/enable`` service of the allocator -> latched ``thrusters/enabled``), see safety.py;
only ``command_source``'s commands (the allocator's) reach the thrusters, any other publisher's
are ignored, counted and logged (rov_msgs_py.node_utils.CommandSource);
zero is written when commands stop for ``watchdog_timeout_s``, first thing after a link comes
back, when the gate closes and on shutdown. docs/bridge.md describes the configuration.
"""

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from rov_bridge import ParseError
from rov_bridge.frames import (
    XY_AXES,
    DepthCorrection,
    DvlMounting,
    HeadingCorrection,
    UsblFrame,
    YawRateEstimator,
)
from rov_bridge.inputs import (
    DEPTH_FORMATS,
    DVL_FORMATS,
    INPUTS,
    SURFACE_BAND_M,
    CompassDecoder,
    DepthDecoder,
    DvlDecoder,
    Rejected,
    UsblDecoder,
    resolve_time_of_day,
)
from rov_bridge.logfile import LogWriter
from rov_bridge.output import PROTOCOLS, ThrusterEncoder
from rov_bridge.safety import ARMED, Backoff, ThrusterGuard
from rov_bridge.transport import Link, parse_transport
from rov_msgs_py import contract as c
from rov_msgs_py import convert as cv
from rov_msgs_py.node_utils import (
    CommandSource,
    CrossCheck,
    LeanNode,
    Param,
    ParamSet,
    create_sensor_publishers,
    node_name_check,
    spin_node,
)

NODE_BRIDGE = 'bridge'
NS = 1_000_000_000
#: diagnostics: bridge/thrusters is WARN for this long after a foreign command was ignored
FOREIGN_WARN_S = 5.0
STAMP_SOURCES = ('arrival', 'device')


def _transport_check(v):
    try:
        parse_transport(v)
    except ValueError as e:
        return str(e)
    return None


def param_specs():
    """The bridge's parameters (docs/bridge.md lists them; the packaged configs use them)."""
    P = Param
    # fmt: off
    out = [
        P('watchdog_timeout_s', 0.4, 'commands older than this (steady clock) -> zero thrust; zero '
          'reaches the link within watchdog_timeout_s + 1/poll_rate_hz (< 0.5 s)',
          lo=0.05, hi=0.45, read_only=True),
        P('poll_rate_hz', 100.0, 'rate of the timer that drains the links, checks the watchdog '
          'and writes the thrusters (steady clock)', lo=20.0, hi=1000.0, read_only=True),
        P('keepalive_rate_hz', 10.0, 'the current thruster output (zeros while disarmed) is '
          'written at least this often (ESCs disarm without a signal)', lo=1.0, hi=100.0,
          read_only=True),
        P('max_output_rate_hz', 50.0, 'non-zero commands are written at most this often (link '
          'bandwidth: 6 IMC frames are 162 bytes); zeros are written at once', lo=1.0,
          hi=1000.0, read_only=True),
        P('arm_requires_edge', True, 'arm only on a thrusters/enabled false -> true seen by the '
          'bridge (a latched true at start-up does not arm)', read_only=True),
        P('disarm_on_link_loss', False, 'a thruster link loss also disarms (re-arm through '
          'thrusters/enable); false: zeros first after the link is back, then fresh commands',
          read_only=True),
        P('reconnect_min_s', 0.1, 'first reconnect delay of a lost link (s; doubles)', lo=0.01,
          hi=10.0, read_only=True),
        P('reconnect_max_s', 2.0, 'longest reconnect delay (s)', lo=0.05, hi=60.0,
          read_only=True),
        P('tcp_idle_timeout_s', 3.0, 'a TCP link with no data for this long is reconnected '
          '(0 = never)', lo=0.0, hi=600.0, read_only=True),
        P('max_clock_skew_s', 2.0, "stamp_source 'device': a device time further than this "
          'from the arrival time is not trusted (arrival time used, counted)', lo=0.01,
          hi=3600.0, read_only=True),
        P('water_density', c.SEAWATER_DENSITY, 'kg/m^3, depth <-> pressure; must equal the '
          "EKF's water_density (997 fresh, 1025-1029 salt)", lo=900.0, hi=1100.0,
          read_only=True),
        P('surface_pressure_pa', 101300.0, 'absolute pressure the depth sensor reads at the '
          'surface (bench calibration); readings are shifted to the contract atmosphere',
          lo=50000.0, hi=150000.0, read_only=True),
        P('record_file', '', 'append every received raw line to this log (rov_bridge.logfile '
          "format, for rov_bridge.replay); '' = off", read_only=True),
        P('command_source', c.COMMAND_SOURCE_DEFAULT, 'the only node whose thrusters/command '
          "reaches the thrusters (name in this namespace, or /ns/name); other publishers' "
          "commands are ignored, counted (diagnostics) and logged; '' = any publisher",
          read_only=True, validator=node_name_check),
        P('diagnostics_rate_hz', 1.0, '/diagnostics rate (steady clock)', lo=0.1, hi=10.0,
          read_only=True),
    ]
    stale = {'dvl': 1.0, 'usbl': 3.0, 'compass': 1.0, 'depth': 1.0}
    for name in INPUTS:
        out += [
            P(f'{name}.transport', '', f'{name} link: tcp://HOST:PORT, udp://HOST:PORT, a serial '
              "device path or pyserial URL; '' = not connected", read_only=True,
              validator=_transport_check),
            P(f'{name}.baud', 115200, f'{name} serial baud rate (8N1)', lo=300, hi=4000000,
              read_only=True),
            P(f'{name}.stale_s', stale[name], f'no {name} message for this long -> diagnostics '
              'WARN (stale)', lo=0.05, hi=600.0),
            P(f'{name}.latency_s', 0.0, f'{name}: known delay from measurement to arrival (s), '
              'subtracted from the arrival stamp', lo=0.0, hi=10.0, read_only=True),
        ]
    out += [
        P('dvl.format', 'json', 'json (TCP reports) | serial (wrz/wrp lines)',
          choices=DVL_FORMATS, read_only=True),
        P('dvl.stamp_source', 'arrival', "arrival | device (the report's time_of_validity)",
          choices=STAMP_SOURCES, read_only=True),
        P('dvl.mount_rpy_deg', [0.0, 0.0, 0.0], 'DVL frame -> body rotation roll, pitch, yaw '
          '(deg, ZYX)', length=3, lo=-360.0, hi=360.0, read_only=True),
        P('dvl.mount_xyz_m', [0.0, 0.0, 0.0], 'DVL position in the body frame (m, FRD from the '
          'CO), for the lever-arm correction', length=3, lo=-5.0, hi=5.0, read_only=True),
        P('dvl.lever_arm_correction', True, 'v_body = R v_dvl - omega x r with the yaw rate '
          'from the heading', read_only=True),
        P('dvl.min_sigma', 0.005, 'floor of the DVL velocity sigma (m/s)', lo=1e-4, hi=1.0,
          read_only=True),
        P('dvl.max_sigma', 0.5, 'a report with a larger sigma is rejected (m/s)', lo=1e-3,
          hi=10.0, read_only=True),
        P('usbl.stamp_source', 'arrival', 'arrival | device (the sentence time, UTC of day)',
          choices=STAMP_SOURCES, read_only=True),
        P('usbl.transponder', '', "accept fixes of this transponder code only ('' = any)",
          read_only=True),
        P('usbl.accept_filters', 'MF', 'fix types accepted: M measured, F filtered, P predicted',
          read_only=True),
        P('usbl.transceiver_ned', [0.0, 0.0, 0.0], 'transceiver position in map_ned (m)',
          length=3, lo=-10000.0, hi=10000.0, read_only=True),
        P('usbl.transceiver_yaw_deg', 0.0, 'heading of the transceiver frame x axis (deg from '
          'north; 0 for north-up fixes)', lo=-360.0, hi=360.0, read_only=True),
        P('usbl.xy_axes', 'north_east', 'how the fix X, Y map to the transceiver frame',
          choices=XY_AXES, read_only=True),
        P('usbl.depth_relative', False, 'the fix depth is relative to the transceiver (else '
          'below the surface)', read_only=True),
        P('usbl.transponder_xyz_m', [0.0, 0.0, 0.0], 'transponder position on the vehicle '
          '(m, body FRD from the CO)', length=3, lo=-5.0, hi=5.0, read_only=True),
        P('usbl.sigma_h', 0.15, 'horizontal sigma when the fix has no expected accuracy (m)',
          lo=0.001, hi=100.0, read_only=True),
        P('usbl.min_sigma_h', 0.05, 'floor of the horizontal sigma (m)', lo=0.001, hi=100.0,
          read_only=True),
        P('usbl.sigma_v', 0.3, 'vertical sigma (m)', lo=0.001, hi=100.0, read_only=True),
        P('usbl.require_checksum', True, "reject $PSIMSSB without '*hh' (the checksum is "
          'optional in the Kongsberg format)', read_only=True),
        P('compass.declination_deg', 0.0, 'magnetic declination (deg, east positive) for HDG',
          lo=-180.0, hi=180.0, read_only=True),
        P('compass.use_sentence_variation', True, "HDG: use the sentence's variation field when "
          'present (else always declination_deg)', read_only=True),
        P('compass.mount_yaw_deg', 0.0, 'compass forward axis yaw from the body x axis (deg)',
          lo=-360.0, hi=360.0, read_only=True),
        P('compass.sigma_deg', 0.5, 'heading sigma (deg)', lo=0.01, hi=45.0, read_only=True),
        P('depth.format', 'dpt', 'dpt (NMEA depth) | xdr (NMEA pressure) | bar30 ($PBAR30 raw)',
          choices=DEPTH_FORMATS, read_only=True),
        P('depth.xdr_name', '', "XDR transducer name of the pressure ('' = the first P)",
          read_only=True),
        P('depth.sensor_z_m', 0.0, 'depth sensor z in the body frame (m below the CO)',
          lo=-5.0, hi=5.0, read_only=True),
        P('depth.sigma_m', 0.02, 'depth sigma (m)', lo=0.0001, hi=10.0, read_only=True),
        P('depth.surface_band_m', SURFACE_BAND_M, 'a depth reading up to this far above the '
          'surface (m; sensor offset, waves) is published with its value, not clamped; '
          'higher is rejected (counted, last_error)', lo=0.0, hi=5.0, read_only=True),
        P('depth.bar30_prom', [34982, 36352, 20328, 22354, 26646, 26146],
          'Bar30 PROM C1..C6 (or C0..C6 with the CRC-4) of the sensor; default: the datasheet '
          'example', lo=0, hi=65535, read_only=True),
        P('thrusters.transport', '', "thruster link (serial device, pyserial URL or tcp://); "
          "'' = no output", read_only=True, validator=_transport_check),
        P('thrusters.baud', 115200, 'thruster link baud rate (8N1)', lo=300, hi=4000000,
          read_only=True),
        P('thrusters.reconnect_max_s', 0.25, 'longest reconnect delay of the thruster link (s): '
          'zeros reach the thrusters at most this long after the link is back', lo=0.01,
          hi=10.0, read_only=True),
        P('thrusters.protocol', 'imc', 'imc (SetThrusterActuation frames) | pwm ($PROVPWM '
          'microseconds lines)', choices=PROTOCOLS, read_only=True),
        P('thrusters.ids', list(range(c.N_THRUSTERS)), 'IMC thruster id of thruster_1..6',
          length=c.N_THRUSTERS, lo=0, hi=255, read_only=True),
        P('thrusters.direction', [1.0] * c.N_THRUSTERS, '+1 / -1 per thruster (reversed '
          'propeller)', length=c.N_THRUSTERS, lo=-1.0, hi=1.0, read_only=True),
        P('thrusters.imc_src', 0x4001, 'IMC source system id of the topside', lo=0, hi=0xFFFF,
          read_only=True),
        P('thrusters.imc_src_ent', 0xFF, 'IMC source entity', lo=0, hi=0xFF, read_only=True),
        P('thrusters.imc_dst', 0xFFFF, 'IMC destination system id (0xFFFF = broadcast)', lo=0,
          hi=0xFFFF, read_only=True),
        P('thrusters.imc_dst_ent', 0xFF, 'IMC destination entity', lo=0, hi=0xFF,
          read_only=True),
    ]
    # fmt: on
    return out


def _dvl_sigma_check(v):
    if v['dvl.min_sigma'] >= v['dvl.max_sigma']:
        return (
            f'dvl.min_sigma {v["dvl.min_sigma"]} must be below dvl.max_sigma '
            f'{v["dvl.max_sigma"]} (every report would be rejected)'
        )
    return None


#: checks over several parameters (all read-only: applied to the configured values at start-up)
CROSS_CHECKS = [CrossCheck(('dvl.min_sigma', 'dvl.max_sigma'), _dvl_sigma_check)]


def param_schema():
    """(specs, cross checks) of the node's parameters, for the launcher's check."""
    return param_specs(), CROSS_CHECKS


class InputStats:
    def __init__(self):
        self.received = 0
        self.published = 0
        self.parse_errors = 0
        self.rejected = 0
        self.skew = 0
        self.last_error = ''
        self.last_rx = None  # monotonic
        self.last_pub = None  # monotonic


class BridgeNode(LeanNode):
    def __init__(self, **kwargs):
        kwargs.setdefault('namespace', c.DEFAULT_NAMESPACE)
        overrides = list(kwargs.pop('parameter_overrides', None) or [])
        overrides.append(Parameter('use_sim_time', value=False))  # hardware: system time
        super().__init__(NODE_BRIDGE, parameter_overrides=overrides, **kwargs)
        self.params = p = ParamSet(self, param_specs(), cross_checks=CROSS_CHECKS)
        self._t0 = time.monotonic()
        self.stats = {name: InputStats() for name in INPUTS}
        self.yaw_rate = YawRateEstimator()
        self._psi = None  # (monotonic, psi) of the last heading
        self._closed = False

        # -------------------------------------------------------------- decoders
        corr_depth = DepthCorrection(
            p['water_density'],
            c.ATMOSPHERIC_PRESSURE_PA,
            p['surface_pressure_pa'],
            p['depth.sensor_z_m'],
            c.GRAVITY,
        )
        self.decoders = {}
        builders = {
            'dvl': lambda: DvlDecoder(
                p['dvl.format'],
                DvlMounting(
                    p['dvl.mount_rpy_deg'], p['dvl.mount_xyz_m'], p['dvl.lever_arm_correction']
                ),
                p['dvl.min_sigma'],
                p['dvl.max_sigma'],
            ),
            'usbl': lambda: UsblDecoder(
                UsblFrame(
                    p['usbl.transceiver_ned'],
                    p['usbl.transceiver_yaw_deg'],
                    p['usbl.xy_axes'],
                    p['usbl.depth_relative'],
                    p['usbl.transponder_xyz_m'],
                ),
                p['usbl.transponder'],
                p['usbl.accept_filters'],
                p['usbl.sigma_h'],
                p['usbl.min_sigma_h'],
                p['usbl.sigma_v'],
                p['usbl.require_checksum'],
            ),
            'compass': lambda: CompassDecoder(
                HeadingCorrection(
                    p['compass.declination_deg'],
                    p['compass.use_sentence_variation'],
                    p['compass.mount_yaw_deg'],
                ),
                p['compass.sigma_deg'],
            ),
            'depth': lambda: DepthDecoder(
                p['depth.format'],
                corr_depth,
                p['depth.sigma_m'],
                p['depth.xdr_name'],
                p['depth.bar30_prom'],
                surface_band_m=p['depth.surface_band_m'],
            ),
        }
        for name in INPUTS:
            if not p[f'{name}.transport']:
                continue
            try:
                self.decoders[name] = builders[name]()
            except (ValueError, ParseError) as e:
                self.get_logger().error(f'{name}: configuration rejected ({e}); input disabled')
        self.depth_correction = corr_depth

        # -------------------------------------------------------------- thrusters
        self.guard = ThrusterGuard(
            c.N_THRUSTERS, p['watchdog_timeout_s'], p['arm_requires_edge'], p['disarm_on_link_loss']
        )
        self.encoder = ThrusterEncoder(
            p['thrusters.protocol'],
            c.N_THRUSTERS,
            p['thrusters.ids'],
            [1.0 if d >= 0 else -1.0 for d in p['thrusters.direction']],
            p['thrusters.imc_src'],
            p['thrusters.imc_src_ent'],
            p['thrusters.imc_dst'],
            p['thrusters.imc_dst_ent'],
        )
        self._zero_frame = lambda: self.encoder.encode(np.zeros(c.N_THRUSTERS), time.time())
        self.writes = 0
        self.write_failures = 0
        self.zero_writes = 0
        self._last_write_t = -math.inf
        self._last_written = None  # u last written (None = nothing yet)
        self._last_state = None

        # -------------------------------------------------------------- links
        self.links = {}  # transport string -> Link
        self.link_inputs = {}  # transport string -> [input names]
        backoff = dict(
            initial=p['reconnect_min_s'], maximum=max(p['reconnect_max_s'], p['reconnect_min_s'])
        )
        for name in INPUTS:
            tr = p[f'{name}.transport']
            if name not in self.decoders:
                continue
            if tr not in self.links:
                self.links[tr] = Link(
                    name,
                    tr,
                    p[f'{name}.baud'],
                    idle_timeout_s=p['tcp_idle_timeout_s'],
                    backoff=Backoff(**backoff),
                )
                self.link_inputs[tr] = []
            elif self.links[tr].baud != p[f'{name}.baud']:
                self.get_logger().error(
                    f'{name}: shares {tr} with {self.link_inputs[tr][0]} '
                    f'but asks for another baud rate; using '
                    f'{self.links[tr].baud}'
                )
            self.link_inputs[tr].append(name)
        tr = p['thrusters.transport']
        self.thruster_link = None
        if tr:
            if tr in self.links:  # one tether for telemetry in and commands out
                self.thruster_link = self.links[tr]
                self.thruster_link.greeting = self._zero_frame
            else:
                tb = dict(
                    initial=min(backoff['initial'], p['thrusters.reconnect_max_s']),
                    maximum=p['thrusters.reconnect_max_s'],
                )
                self.thruster_link = Link(
                    'thrusters',
                    tr,
                    p['thrusters.baud'],
                    lines=False,
                    greeting=self._zero_frame,
                    backoff=Backoff(**tb),
                )
                self.links[tr] = self.thruster_link
                self.link_inputs[tr] = []
        self.guard.on_link(False, time.monotonic())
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

    # ------------------------------------------------------------------ time
    def _ros_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _stamp_ns(
        self, name: str, t_arrival: float, now_m: float, now_ns: int, device_unix=None
    ) -> int:
        arrival_ns = now_ns - int((now_m - t_arrival) * NS)
        if device_unix is not None:
            dev_ns = int(round(device_unix * NS))
            if abs(dev_ns - arrival_ns) <= self.params['max_clock_skew_s'] * NS:
                return dev_ns
            self.stats[name].skew += 1
        return arrival_ns - int(self.params[f'{name}.latency_s'] * NS)

    # ------------------------------------------------------------------ inputs
    def _on_poll(self):
        now_m = time.monotonic()
        now_ns = self._ros_ns()
        for tr, link in self.links.items():
            for kind, payload, t in link.poll():
                if kind == 'line':
                    self._on_line(tr, payload, t, now_m, now_ns)
                elif kind in ('up', 'down'):
                    self._on_link_event(link, kind, payload)
        self._drive_thrusters(now_m)

    def _on_link_event(self, link, kind, reason):
        names = self.link_inputs.get(link.transport) or [link.name]
        if kind == 'up':
            self.get_logger().info(f'link {link.transport} ({", ".join(names)}) up')
        else:
            self.get_logger().warning(
                f'link {link.transport} ({", ".join(names)}) down: {reason}; reconnecting',
                throttle_duration_sec=5.0,
            )
        if link is self.thruster_link:
            msg = self.guard.on_link(kind == 'up', time.monotonic())
            if kind == 'up':
                self.zero_writes += 1
                self._last_written = np.zeros(c.N_THRUSTERS)
                self._last_write_t = time.monotonic()
            if msg:
                self.get_logger().warning(msg)

    def _on_line(self, tr, line, t, now_m, now_ns):
        names = self.link_inputs.get(tr, [])
        if not names:
            return
        if self.recorder is not None:
            try:
                self.recorder.write(t, names[0], line)
            except (OSError, ValueError):
                pass
        for name in names:
            dec = self.decoders[name]
            if len(names) > 1 and not dec.claims(line):
                continue
            st = self.stats[name]
            st.received += 1
            st.last_rx = now_m
            try:
                self._decode_publish(name, dec, line, t, now_m, now_ns)
            except ParseError as e:
                st.parse_errors += 1
                st.last_error = str(e)
                self.get_logger().warning(
                    f'{name}: malformed line rejected: {e}', throttle_duration_sec=2.0
                )
            except Rejected as e:
                st.rejected += 1
                st.last_error = str(e)
                self.get_logger().info(f'{name}: {e}', throttle_duration_sec=5.0)
            except Exception as e:  # noqa: BLE001 - a line must never kill the node
                st.parse_errors += 1
                st.last_error = f'{type(e).__name__}: {e}'
                self.get_logger().error(
                    f'{name}: unexpected error on a line: {st.last_error}',
                    throttle_duration_sec=2.0,
                )

    def _heading_now(self, now_m):
        if self._psi is None or now_m - self._psi[0] > 2.0:
            return None
        return self._psi[1]

    def _decode_publish(self, name, dec, line, t, now_m, now_ns):
        st = self.stats[name]
        if name == 'dvl':
            m = dec.decode(line, self.yaw_rate.value(t))
            if m is None:
                return
            ns = self._stamp_ns(
                name,
                t,
                now_m,
                now_ns,
                m.device_time if self.params['dvl.stamp_source'] == 'device' else None,
            )
            msg = cv.dvl_to_msg(0.0, m.value, 0.0, cov3=m.cov)
            pub = self.pub_dvl
        elif name == 'usbl':
            m = dec.decode(line, self._heading_now(now_m))
            dev = None
            if self.params['usbl.stamp_source'] == 'device' and m.device_time is not None:
                dev = resolve_time_of_day(m.device_time, now_ns / NS)
            ns = self._stamp_ns(name, t, now_m, now_ns, dev)
            msg = cv.usbl_to_msg(0.0, m.value, m.sigma[0], m.sigma[1])
            pub = self.pub_usbl
        elif name == 'compass':
            m = dec.decode(line)
            if m is None:
                return
            ns = self._stamp_ns(name, t, now_m, now_ns)
            psi = float(m.value[0])
            self.yaw_rate.update(t, psi)
            self._psi = (now_m, psi)
            msg = cv.compass_to_msg(0.0, psi, m.sigma[0])
            pub = self.pub_compass
        else:
            m = dec.decode(line)
            ns = self._stamp_ns(name, t, now_m, now_ns)
            msg = cv.fluid_pressure_to_msg(
                0.0, m.value[0], self.depth_correction.depth_variance_to_pressure(m.sigma[0])
            )
            pub = self.pub_pressure
        msg.header.stamp = cv.ns_to_stamp(ns)
        pub.publish(msg)
        st.published += 1
        st.last_pub = now_m

    # ------------------------------------------------------------------ thrusters
    def _on_gate(self, msg):
        text = self.guard.on_gate(bool(msg.data), time.monotonic())
        if text:
            self.get_logger().warning(text)
        self._drive_thrusters(time.monotonic())

    def _on_cmd(self, msg):
        if not self.cmd_source.accept(msg.header.frame_id):
            return  # a foreign publisher: never reaches the thrusters (logged, counted)
        try:
            t, u = cv.thruster_command_from_msg(msg)
        except cv.MessageError as e:
            self.get_logger().warning(f'rejected thruster command ({e})', throttle_duration_sec=1.0)
            return
        self.guard.on_command(u, time.monotonic(), stamp=cv.stamp_to_time(msg.header.stamp))
        self._drive_thrusters(time.monotonic())

    def _drive_thrusters(self, now_m):
        u, state = self.guard.output(now_m)
        if state != self._last_state:
            if self._last_state is not None:
                if state == ARMED:
                    self.get_logger().info(f'thrusters: {state}')
                else:
                    self.get_logger().warning(f'thrusters: {state}')
            self._last_state = state
        link = self.thruster_link
        if link is None or not link.up:
            return
        zero = not np.any(u)
        changed = self._last_written is None or not np.array_equal(u, self._last_written)
        since = now_m - self._last_write_t
        if (
            changed
            and (zero or since >= 1.0 / self.params['max_output_rate_hz'])
            or since >= 1.0 / self.params['keepalive_rate_hz']
        ):
            ts = (
                self.guard.last_stamp if (state == ARMED and self.guard.last_stamp) else time.time()
            )
            if link.write(self.encoder.encode(u, ts)):
                self.writes += 1
                self.zero_writes += int(zero)
                self._last_written = u
                self._last_write_t = now_m
                # second line of the watchdog, independent of this executor: the link's own
                # thread writes zeros when the command written now gets too old
                link.set_deadline(None if zero else self.guard.last_cmd_t + self.guard.timeout_s)
            else:
                self.write_failures += 1

    # ------------------------------------------------------------------ diagnostics
    def diagnostic_statuses(self):
        now_m = time.monotonic()
        out = []
        for name in INPUTS:
            st = self.stats[name]
            s = DiagnosticStatus()
            s.name = f'bridge/{name}'
            tr = self.params[f'{name}.transport']
            s.hardware_id = tr or 'none'
            link = self.links.get(tr) if name in self.decoders else None
            age = None if st.last_pub is None else now_m - st.last_pub
            stale_s = self.params[f'{name}.stale_s']
            stale = link is not None and (age is None or age > stale_s)
            if link is None:
                level, text = DiagnosticStatus.WARN, 'not configured'
            elif link.state != 'up':
                level, text = DiagnosticStatus.ERROR, f'link {link.state}: {link.last_error}'
            elif stale:
                level = DiagnosticStatus.WARN
                text = (
                    'stale: no message yet' if age is None else f'stale: no message for {age:.1f} s'
                )
            else:
                level, text = DiagnosticStatus.OK, 'ok'
            s.level, s.message = level, text
            kv = dict(
                age_s='' if age is None else f'{age:.3f}',
                stale=str(stale),
                stale_after_s=f'{stale_s:g}',
                received=str(st.received),
                published=str(st.published),
                parse_errors=str(st.parse_errors),
                rejected=str(st.rejected),
                clock_skew=str(st.skew),
                last_error=st.last_error,
                link='none' if link is None else link.state,
                reconnects='0' if link is None else str(link.reconnects),
                bytes_in='0' if link is None else str(link.bytes_in),
            )
            s.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
            out.append(s)
        s = DiagnosticStatus()
        s.name = 'bridge/thrusters'
        link = self.thruster_link
        s.hardware_id = self.params['thrusters.transport'] or 'none'
        u, state = self.guard.output(now_m)
        if link is None:
            s.level, s.message = DiagnosticStatus.WARN, 'no thruster output configured'
        elif not link.up:
            s.level, s.message = DiagnosticStatus.ERROR, f'link {link.state}: {link.last_error}'
        else:
            s.level = (
                DiagnosticStatus.OK
                if state in (ARMED,) or not self.guard.armed
                else DiagnosticStatus.WARN
            )
            s.message = state
        src = self.cmd_source
        recent = src.last_rejected_t is not None and now_m - src.last_rejected_t < FOREIGN_WARN_S
        if recent and s.level == DiagnosticStatus.OK:
            s.level = DiagnosticStatus.WARN
        g = self.guard
        kv = dict(
            state=state,
            armed=str(g.armed),
            gate=str(g.gate),
            arm_refused=g.arm_refused_reason,
            protocol=self.encoder.protocol,
            link='none' if link is None else link.state,
            reconnects='0' if link is None else str(link.reconnects),
            writes=str(self.writes),
            zero_writes=str(self.zero_writes),
            write_failures=str(self.write_failures),
            watchdog_trips=str(g.watchdog_trips),
            deadline_writes='0' if link is None else str(link.deadline_writes),
            last_command_age_s='' if g.last_cmd_t is None else f'{now_m - g.last_cmd_t:.3f}',
            output=' '.join(f'{x:.3f}' for x in u),
            command_source=src.expected or 'any',
            foreign_commands=str(src.rejected),
            foreign_last=src.last_rejected,
            foreign_publishers=' '.join(src.foreign),
        )
        s.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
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
            frame = self.encoder.encode(np.zeros(c.N_THRUSTERS), time.time())
            ok = link.write(frame)
            ok = link.write(frame) and ok
            if ok:
                self.zero_writes += 2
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
